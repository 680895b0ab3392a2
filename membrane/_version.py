"""The package's version, in one place.

Pyproject.toml reads it from here (setuptools' dynamic version), and so do tables' metadata and
--version.
"""
__version__ = "0.1.0"
