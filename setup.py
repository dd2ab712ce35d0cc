"""The firmware's core, compiled for the host at install (cffi); everything else is in
pyproject.toml."""

from setuptools import setup

setup(cffi_modules=["firmware/build_core.py:ffibuilder"])
