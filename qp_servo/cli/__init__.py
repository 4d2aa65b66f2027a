"""The ``qp-servo`` command line: one module per command, over the public API."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
