"""Signals as exceptions, below every front end: SIGTERM and SIGHUP raise :class:`Terminated` where the program
is, so ``finally`` blocks remove temporary files (SIGINT already raises KeyboardInterrupt). The CLI installs the
handlers first thing; batch workers install them when they start."""

from __future__ import annotations

import signal


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):  # noqa: ANN001 - the signal module's signature
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated`."""
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, _raise_terminated)


def exit_status(exc: KeyboardInterrupt) -> int:
    """128 + the signal's number, as shells report a process ended by a signal."""
    return 128 + int(exc.signum if isinstance(exc, Terminated) else signal.SIGINT)
