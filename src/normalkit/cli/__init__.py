"""The ``normalkit`` command line: a thin adapter over :mod:`normalkit.ops` (parse -> operation -> print, exit
status). This module is kept light: :func:`entry` installs the signal handlers before anything slow is imported.

``_main`` builds the parser and runs a command; ``maps`` (generate, convert, check, blend, height, mips, encode),
``meshes`` (tangents, info, bake), ``render`` (render, demo, studio, compile) and ``batching`` (batch, and folder
batches of the others) make the parsers from the operations' option declarations; ``_common`` holds what they
share (messages in the CLI's words, printing a result, JSON).

Exit status: 0 success; 1 some files of a batch failed, or ``check --strict`` found a map not valid; 2 bad
input or usage (one line naming the file or option); 70 an internal error (a bug: one line, the traceback with
``--debug`` or ``NORMALKIT_DEBUG=1``); 128 + N ended by signal N (130 Ctrl-C, 143 SIGTERM).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from typing import IO, Any


def main(argv: Sequence[str] | None = None, *, stdout: IO[str] | None = None, stderr: IO[str] | None = None) -> int:
    """Run the CLI; returns the exit status instead of exiting (``sys.exit(main())`` does that)."""
    from ._main import main as run

    return run(argv, stdout=stdout, stderr=stderr)


def build_parser() -> Any:
    from ._main import build_parser as build

    return build()


def command_parser(name: str) -> Any:
    """The argparse parser of one subcommand (for its help and choices; nothing else parses with it)."""
    from ._main import command_parser as get

    return get(name)


def entry() -> None:  # pragma: no cover - the console script
    """``normalkit`` console script: signal handlers first, then :func:`main`, then leave without interpreter
    teardown (every output is renamed into place before ``main`` returns; what remains is llvmlite's teardown,
    ~0.25 s that does nothing for us)."""
    if sys.argv[1:] == ["--version"]:  # nothing to load for it: answered before any import
        from .. import __version__

        print(f"normalkit {__version__}")
        sys.stdout.flush()
        os._exit(0)
    from .. import _signals

    _signals.install_signal_handlers()
    try:
        code = main()
    except KeyboardInterrupt as exc:  # while the modules load: nothing was started, nothing is left
        print("normalkit: interrupted", file=sys.stderr)
        code = _signals.exit_status(exc)
    if _signals.received is not None and code < 128:  # a signal whose exception Python swallowed somewhere
        print("normalkit: interrupted", file=sys.stderr)
        code = 128 + _signals.received
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:  # None where the shell closed it
            stream.flush()
    os._exit(code)


__all__ = ["build_parser", "command_parser", "entry", "main"]
