"""impgen's version: in generated files, the manifest and ``impgen --version``."""

__version__ = "0.1.0"
