"""The package's version, in a module of its own: the stages name it in summary.json without
importing the package's ``__init__`` (which exports the Python API, `radiosity.api`, from the
top of the layers)."""

__version__ = "0.1.0"
