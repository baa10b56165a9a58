"""The parser of every command and :func:`main`, which runs one (see the package's docstring)."""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import IO

from .. import __version__
from .._signals import exit_status
from ..errors import INTERNAL, USAGE, NormalkitError
from ..options import suggest
from . import batching, maps, meshes, render
from ._common import Parser, cli_message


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
    """The parser of one subcommand; built once, since argparse parsers are not changed by parsing."""
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name]
    raise KeyError(name)


def _unrecognized(parser: argparse.ArgumentParser, command: str | None, extras: list[str]) -> str:
    """'unrecognized arguments: --strenght 8 (did you mean --strength?)', from the command's own options."""
    text = f"unrecognized arguments: {' '.join(extras)}"
    if command is None:
        return text
    sub = command_parser(command)
    flags = [f for a in sub._actions for f in a.option_strings if f.startswith("--")]
    first = next((w.split("=", 1)[0] for w in extras if w.startswith("--")), None)
    return text + (suggest(first, flags) if first else "")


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


def _reported(exc: BaseException | None) -> bool:
    """Whether an interrupt (or the one it interrupted, a second Ctrl-C during the first's clean-up) was told."""
    seen = 0
    while exc is not None and seen < 8:
        if getattr(exc, "reported", False):
            return True
        exc, seen = exc.__context__, seen + 1
    return False


def main(argv: Sequence[str] | None = None, *, stdout: IO[str] | None = None,
         stderr: IO[str] | None = None) -> int:
    """Run the CLI; returns the exit status instead of exiting (``sys.exit(main())`` does that)."""
    out = stdout or sys.stdout or open(os.devnull, "w")  # noqa: SIM115 - a stream closed by the shell (2>&-)
    err = stderr or sys.stderr or open(os.devnull, "w")  # noqa: SIM115
    parser = build_parser()
    try:  # argparse prints --help and usage errors itself: to the streams given
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            args, extras = parser.parse_known_args(argv)
            if extras:
                command = getattr(args, "command", None)
                (command_parser(command) if command else parser).error(_unrecognized(parser, command, extras))
    except SystemExit as exc:  # argparse exits on --help / usage errors
        return int(exc.code or 0)
    name = f"normalkit {args.command}"
    debug = bool(args.debug or os.environ.get("NORMALKIT_DEBUG"))
    with _terminal_for_normalkit(err, debug) as err:
        try:
            return int(args.func(args, out, err))
        except NormalkitError as exc:
            print(f"{name}: error: {cli_message(str(exc))}", file=err)
            return USAGE
        except BrokenPipeError:  # `normalkit check ... | head`: the reader has what it wanted
            with contextlib.suppress(OSError):
                os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())  # no second complaint at exit
            return 141  # 128 + SIGPIPE, as a C tool killed by the closed pipe reports
        except OSError as exc:  # a file system fault: read-only folder, disk full, a folder that is a file ...
            print(f"{name}: error: {_os_message(exc)}", file=err)
            return USAGE
        except MemoryError:
            print(f"{name}: error: out of memory (lower NORMALKIT_MAX_PIXELS to refuse such inputs up front)", file=err)
            return USAGE
        except KeyboardInterrupt as exc:
            if not _reported(exc):  # a batch says itself what is done and what is not
                print(f"{name}: interrupted; nothing partial was left behind", file=err)
            return exit_status(exc)
        except Exception as exc:
            if debug:
                import traceback

                traceback.print_exc(file=err)
            print(f"{name}: internal error: {type(exc).__name__}: {exc} (a bug; --debug shows the traceback)",
                  file=err)
            return INTERNAL


__all__ = ["build_parser", "command_parser", "main"]
