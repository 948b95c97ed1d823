"""The package version, declared once (``maglev-sym --version``, the generated headers'
``MAGLEV_VERSION_*``, the manifest and the sweep tables read it here)."""

__version__ = "0.1.0"
