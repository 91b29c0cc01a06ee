"""Where a backend runs: ``cpu`` (the default) or ``cuda``.

ONNX graphs run on ONNX Runtime's CUDA execution provider (TensorRT's first where the installed
onnxruntime has it, the CPU provider last for the nodes CUDA does not take); TorchScript and
eager PyTorch move the module and every input to the GPU and bring the outputs back. A device
that is not there is an error that says what is missing, never a silent fall back to the CPU.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

DEVICES = ("cpu", "cuda")  # torch is imported only when a device is resolved: the CLIs read this


class DeviceUnavailable(RuntimeError):
    """The device asked for is not usable here (the message says why)."""


def check_device(device: str) -> None:
    if device not in DEVICES:
        raise ValueError(f"device must be one of {DEVICES}, got {device!r}")


def torch_device(device: str) -> torch.device:
    """The torch device for ``device``.

    Raises:
        DeviceUnavailable: ``cuda`` without a CUDA build of torch or without a visible GPU.
    """
    import torch

    check_device(device)
    if device == "cuda" and not torch.cuda.is_available():
        build = torch.version.cuda or "none (a CPU-only build)"
        raise DeviceUnavailable(f"device cuda: torch {torch.__version__} sees no GPU (its CUDA: {build})")
    return torch.device(device)


def onnx_providers(device: str, available: list[str] | None = None) -> list[str]:
    """ONNX Runtime's execution providers for ``device``, in priority order.

    Raises:
        DeviceUnavailable: ``cuda`` with an onnxruntime that has no CUDA provider (the CPU
            package; ``onnxruntime-gpu`` has it).
    """
    check_device(device)
    if available is None:
        import onnxruntime as ort

        available = ort.get_available_providers()
    if device == "cpu":
        return ["CPUExecutionProvider"]
    if "CUDAExecutionProvider" not in available:
        raise DeviceUnavailable(f"device cuda: this onnxruntime has no CUDAExecutionProvider (it has "
                                f"{', '.join(available)}); install onnxruntime-gpu in its place")
    first = ["TensorrtExecutionProvider"] if "TensorrtExecutionProvider" in available else []
    return [*first, "CUDAExecutionProvider", "CPUExecutionProvider"]
