"""solonav: socially-aware local planning in crowds (SoLo T-DIRL) and a CrowdNav-compatible crowd simulator."""

__version__ = "0.1.0"

__all__ = ["__version__"]
