"""Package discovery, the one thing pyproject.toml cannot say: every package under ``wgripper/`` (found,
so a new subpackage ships without editing a list) plus ``kernels/`` and ``assets/`` installed as
``wgripper.kernels`` and ``wgripper.assets`` (mapped in pyproject.toml's ``[tool.setuptools.package-dir]``).
Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["wgripper", "wgripper.*"]), "wgripper.kernels", "wgripper.assets"])
