"""Generated gRPC code (python -m service.codegen). Do not edit."""
