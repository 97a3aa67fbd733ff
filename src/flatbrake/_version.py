"""The package version (a leaf module: the report reads it without loading the public API)."""

__version__ = "0.1.0"
