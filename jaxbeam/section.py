"""Deprecated: moved to :mod:`jaxbeam.structure.section` in 0.2.0 (this alias goes in 0.3.0; see CHANGELOG.md)."""

from jaxbeam._moved import forward

__getattr__ = forward(__name__, "jaxbeam.structure.section")
