"""CDPR stability domain (layer above ``model`` and ``continuation``)."""
