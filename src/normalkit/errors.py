"""The one error type that normalkit raises for bad input; the CLI turns it into exit status 2."""

from __future__ import annotations


class NormalkitError(ValueError):
    """Bad input: the message names the file or parameter and what was wrong."""
