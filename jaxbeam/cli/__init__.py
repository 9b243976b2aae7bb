"""The ``jaxbeam`` command line: the top of the stack, no numerics (:mod:`jaxbeam.cli.main` holds the one
command table; the ``optimize`` commands are loaded from it lazily, by name)."""

from jaxbeam.cli.main import build_parser, discretisation_from_args, load_design_from_args, main

__all__ = ["main", "build_parser", "load_design_from_args", "discretisation_from_args"]
