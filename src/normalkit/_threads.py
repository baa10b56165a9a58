"""How many threads the compiled kernels (native/) called from this thread use: a batch worker's share of its
cores, a studio request's share of the machine."""

from __future__ import annotations


def use_threads(n: int) -> None:
    """The kernels called from this thread use ``n`` threads (at least 1)."""
    from ._native import set_threads

    set_threads(max(1, int(n)))
