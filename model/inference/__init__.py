"""Inference runtime: checkpoint and export loading (``checkpoint``, ``manifest``) and the
``Predictor`` over eager PyTorch, TorchScript and ONNX Runtime (``predictor``). The service
depends on this package only; it imports nothing from ``model.training``."""
