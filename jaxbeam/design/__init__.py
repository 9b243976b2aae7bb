"""The design layer of the model: DESIGN.toml files (any wing, per-wall lay-ups, ``[piezo]``/``[control]``/
``[analysis]`` tables) and the named parameters of a design."""

from jaxbeam.design.file import Design, example_design, example_raw, load_design, parse_design, parse_laminate

__all__ = ["Design", "load_design", "parse_design", "example_design", "example_raw", "parse_laminate"]
