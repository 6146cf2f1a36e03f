"""The package's version, in the bottom layer of radiosity (scene), so that every stage may name it
(summary.json's ``tool``) without importing the package's ``__init__``, which exports the Python
API (`radiosity.api`) from the top of the layers."""

__version__ = "0.1.0"
