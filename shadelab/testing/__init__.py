"""Holding images to each other: metrics and masks (:mod:`.compare`) and the pytest plugin (:mod:`.pytest_plugin`).

The plugin uses only :mod:`shadelab.testing.compare`'s public API.
"""
