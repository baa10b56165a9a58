"""The ``normalkit`` command line: thin shells over the public API, one module per group of commands.

``maps`` (generate, convert, check, blend, height, mips), ``meshes`` (tangents, info, bake), ``render``
(render, demo, studio, compile) and ``batching`` (batch, and the batch options of the others); ``_common`` holds
what they share (checked option types, output checks, messages in the CLI's words, JSON).

Exit status: 0 success; 1 some files of a batch failed (the others are written, the failures listed);
2 bad input or usage (one line naming the file or option); 70 an internal error (a bug: one line, the
traceback with ``--debug`` or ``NORMALKIT_DEBUG=1``); 130 / 143 interrupted by Ctrl-C / SIGTERM.
Heavy imports happen inside the subcommand that needs them, so ``normalkit --help`` is instant.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import signal
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import IO

from .. import __version__
from ..batch.driver import INTERNAL
from ..errors import NormalkitError
from . import batching, maps, meshes, render
from ._common import Parser, cli_message

USAGE_ERROR = 2


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, so that ``finally`` blocks remove temporary files."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` (SIGINT already raises KeyboardInterrupt)."""
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, _raise_terminated)


def build_parser() -> Parser:
    parser = Parser(prog="normalkit", description="Tangent-space normal mapping: generate, inspect, convert, "
                    "bake and render normal maps.\n`normalkit COMMAND --help` shows a command's options and "
                    "examples.")
    parser.add_argument("--version", action="version", version=f"normalkit {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    maps.add_parsers(sub)
    meshes.add_parsers(sub)
    render.add_parsers(sub)
    batching.add_parsers(sub)
    return parser


@functools.cache
def command_parser(name: str) -> argparse.ArgumentParser:
    """The parser of one subcommand (batches validate manifest rows with it, the studio its options); built once,
    since argparse parsers are not changed by parsing."""
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name]
    raise KeyError(name)


def _os_message(exc: OSError) -> str:
    where = exc.filename or "output"
    return f"{where}: {exc.strerror or exc}"


@contextlib.contextmanager
def _terminal_for_normalkit(err: IO[str], debug: bool) -> Iterator[IO[str]]:
    """While a command runs from a terminal, what reaches standard error is normalkit's own lines.

    C and C++ libraries write straight to file descriptor 2 when they meet a damaged file (libpng's "IDAT:
    incorrect data check", OpenEXR's chunk errors, OpenCV's log) before handing back a failure that the reader
    turns into one NormalkitError naming the file. So descriptor 2 points at /dev/null for the command, and
    normalkit writes to a duplicate of the real one; Pillow's warnings about damaged metadata are dropped for the
    same reason. ``--debug`` or NORMALKIT_DEBUG lets all of it through. Streams passed in by a caller (tests,
    the studio) are left alone."""
    if debug or err is not sys.__stderr__:
        yield err
        return
    try:
        fd = err.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file
        yield err
        return
    err.flush()
    ours = os.fdopen(os.dup(fd), "w", buffering=1, encoding=err.encoding, errors=err.errors)
    sink = os.open(os.devnull, os.O_WRONLY)
    os.dup2(sink, fd)
    os.close(sink)
    saved, sys.stderr = sys.stderr, ours
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=UserWarning, module=r"PIL(\.|$)")
            yield ours
    finally:
        ours.flush()
        os.dup2(ours.fileno(), fd)
        sys.stderr = saved
        ours.close()


def main(argv: Sequence[str] | None = None, *, stdout: IO[str] | None = None,
         stderr: IO[str] | None = None) -> int:
    """Run the CLI; returns the exit status instead of exiting (``sys.exit(main())`` does that)."""
    out = stdout or sys.stdout or open(os.devnull, "w")  # noqa: SIM115 - a stream closed by the shell (2>&-)
    err = stderr or sys.stderr or open(os.devnull, "w")  # noqa: SIM115
    parser = build_parser()
    try:  # argparse prints --help and usage errors itself: to the streams given
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help / usage errors
        return int(exc.code or 0)
    name = f"normalkit {args.command}"
    debug = bool(args.debug or os.environ.get("NORMALKIT_DEBUG"))
    with _terminal_for_normalkit(err, debug) as err:
        try:
            return int(args.func(args, out, err))
        except NormalkitError as exc:
            print(f"{name}: error: {cli_message(str(exc))}", file=err)
            return USAGE_ERROR
        except OSError as exc:  # a file system fault: read-only folder, disk full, a folder that is a file ...
            print(f"{name}: error: {_os_message(exc)}", file=err)
            return USAGE_ERROR
        except MemoryError:
            print(f"{name}: error: out of memory (lower NORMALKIT_MAX_PIXELS to refuse such inputs up front)", file=err)
            return USAGE_ERROR
        except KeyboardInterrupt as exc:
            signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
            print(f"{name}: interrupted; nothing partial was left behind", file=err)
            return 128 + int(signum)
        except Exception as exc:
            if debug:
                import traceback

                traceback.print_exc(file=err)
            print(f"{name}: internal error: {type(exc).__name__}: {exc} (a bug; --debug shows the traceback)",
                  file=err)
            return INTERNAL


def entry() -> None:  # pragma: no cover - the console script
    """``normalkit`` console script: run :func:`main`, then leave without interpreter teardown.

    Every output is closed and renamed into place before ``main`` returns; what remains at exit is the
    teardown of llvmlite (numba's LLVM), which takes ~0.25 s and does nothing for us. So flush the
    streams and ``os._exit``.
    """
    install_signal_handlers()
    code = main()
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:  # None where the shell closed it
            stream.flush()
    os._exit(code)


__all__ = ["build_parser", "command_parser", "entry", "install_signal_handlers", "main"]

if __name__ == "__main__":  # pragma: no cover
    entry()
