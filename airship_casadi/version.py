"""The package's version, written once (``pyproject.toml`` reads it from here)."""

__all__ = ["__version__"]

__version__ = "0.2.0"
