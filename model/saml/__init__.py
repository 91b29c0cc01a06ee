"""The SAML network: tail metrics, Bayesian Tail Perceiver, Interaction-Aware Encoder,
Meta-Memory Adaptation, multimodal decoder, losses, and their composition ``SAML``.

``SAML``, ``SAMLOutput`` and ``SAMLConfig`` are re-exported lazily (PEP 562), so importing one
submodule (``model.saml.tail_perceiver``) does not import the whole network.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["SAML", "SAMLOutput", "SAMLConfig"]

if TYPE_CHECKING:  # pragma: no cover
    from model.config import SAMLConfig
    from model.saml.saml import SAML, SAMLOutput


def __getattr__(name: str) -> Any:
    if name == "SAMLConfig":
        from model.config import SAMLConfig

        return SAMLConfig
    if name in ("SAML", "SAMLOutput"):
        from model.saml import saml

        return getattr(saml, name)
    raise AttributeError(f"module 'model.saml' has no attribute {name!r}")
