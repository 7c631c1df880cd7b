"""The package's version, the one source of truth: pyproject.toml reads it ([tool.setuptools.dynamic]),
tisph.__version__, `tisph --version` and every run's config.json report it. A module of its own, importing
nothing, so that any layer can import it without importing the package's top (tisph/__init__.py, whose lazy
Simulation reaches tisph/api.py)."""
__version__ = "0.1.0"
