"""The online prediction service (REST and gRPC over one data plane). Imports ``model``, never
the other way round."""
