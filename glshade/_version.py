"""The package's version, read by the build (hatch) and by every module that reports it."""

__version__ = "0.1.0"
