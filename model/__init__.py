"""SAML: data, model, training and export. Never imports ``service``."""

__version__ = "0.1.0"
