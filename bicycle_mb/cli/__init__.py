"""The ``bicycle-mb`` command line (the top layer): :func:`main` is the entry point."""

from .main import build_parser, main
from .registry import SUBCOMMANDS, Subcommand, parse_speeds

__all__ = ["main", "build_parser", "SUBCOMMANDS", "Subcommand", "parse_speeds"]
