"""Tests of the Python package `coreg` (a package, so that its conftest does not
shadow tests/python/conftest.py, which the interop tests import by name)."""
