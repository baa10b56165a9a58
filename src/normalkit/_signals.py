"""Signals as exceptions, below every front end: SIGTERM and SIGHUP raise :class:`Terminated` where the program
is, so ``finally`` blocks remove temporary files (SIGINT already raises KeyboardInterrupt). The CLI installs the
handlers first thing; batch workers install them when they start."""

from __future__ import annotations

import signal
import sys


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


#: the last SIGTERM/SIGHUP received: kept even where Python swallows the exception (a finaliser, a callback
#: that ignores exceptions), so that the program still ends as terminated, never as a success
received: int | None = None


def _raise_terminated(signum, frame):  # noqa: ANN001 - the signal module's signature
    global received
    received = signum
    raise Terminated(signum)


def _unraisable(info) -> None:  # noqa: ANN001 - sys.UnraisableHookArgs
    """An interrupt raised where Python cannot raise it (a finaliser, a callback) is not an error to print: the
    signal is recorded in ``received`` and the program ends as interrupted. Anything else goes to the default."""
    if isinstance(info.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(info)


def install_signal_handlers() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated`."""
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, _raise_terminated)
    sys.unraisablehook = _unraisable


def exit_status(exc: KeyboardInterrupt) -> int:
    """128 + the signal's number, as shells report a process ended by a signal."""
    return 128 + int(exc.signum if isinstance(exc, Terminated) else signal.SIGINT)
