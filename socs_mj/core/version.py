"""The package version, written into logs and metadata."""

__version__ = "0.1.0"
