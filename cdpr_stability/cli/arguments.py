"""Argument parsing shared by every ``cdpr-stability`` command: one-line errors, number types.

Bad input exits :data:`EXIT_BAD_INPUT` (2) with one line on stderr and a pointer to ``--help``.
"""

from __future__ import annotations

import argparse
import math

EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """An argument error is one line and a pointer to --help, not the whole usage block.

    Sub-command parsers inherit the class (``add_subparsers`` uses the parent's type)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def finite(text: str) -> float:
    """A finite float, else an argument error naming the text."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite float > 0."""
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def nonnegative(text: str) -> float:
    """A finite float >= 0."""
    value = finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value
