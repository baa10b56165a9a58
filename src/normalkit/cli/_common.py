"""What every command shares: the parser that errs in one line, options added from their declarations, messages
in the CLI's words, printing an operation's result, JSON that stays JSON.

Every check raises :class:`~normalkit.errors.NormalkitError` (exit status 2) or ``argparse.ArgumentTypeError``
(argparse turns it into one line naming the option, also exit 2).
"""

from __future__ import annotations

import argparse
import functools
import json
import re
from typing import IO, Any

from ..options import Options, add_arguments


# ---------------------------------------------------------------- parser that errs in one line
class Parser(argparse.ArgumentParser):
    """argparse with defaults in ``--help`` and usage errors as one line (exit status 2)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Examples kept as written (epilogs); each option's default after its help, where the declaration did not
    already say it (options declared in :mod:`normalkit.options` do)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.default not in (None, False, argparse.SUPPRESS) and "default" not in text and \
                action.option_strings:
            text += " (default: %(default)s)"
        return text


def add_options(parser: argparse.ArgumentParser, cls: type[Options], *, skip: tuple[str, ...] = ()) -> None:
    """The options of an operation, from their one declaration."""
    add_arguments(parser, cls, skip=skip)


def force_option(parser: argparse.ArgumentParser, what: str = "replace existing output files") -> None:
    parser.add_argument("--force", action="store_true", help=what)


# ---------------------------------------------------------------- messages in the CLI's words
#: Inputs and outputs of the operations, as the command line spells them (options come from declarations).
_ROLES = {"output": "-o", "report": "--report", "normal_map": "--normal-map", "albedo": "--albedo",
          "high": "--high", "low": "--low", "cage": "--cage", "scheduler": "--scheduler", "ledger": "--ledger"}
_PHRASES = {"overwrite=True": "--force", "max_pixels= or NORMALKIT_MAX_PIXELS": "NORMALKIT_MAX_PIXELS"}


@functools.cache
def option_flags() -> dict[str, str]:
    """API name -> command-line spelling, for every declared option of every operation."""
    from ..ops import OPERATIONS

    flags = dict(_ROLES)
    for op in OPERATIONS.values():
        for o in op.options.declarations():
            if o.spec.exclusive and o.name in ("detail", "scales"):
                flags[o.name] = "--scales/--detail" if o.name == "scales" else o.flag
            else:
                flags.setdefault(o.name, o.flag)
    return flags


def cli_message(message: str) -> str:
    """A library message with API names replaced by the options a user of the CLI types: messages start with
    the option's name ("min_z: expected ..."), the CLI says ``--min-z``."""
    flags = option_flags()
    parts = message.split(": ")
    for i, part in enumerate(parts[:3]):  # "min_z: ...", or after the file it concerns: "a.png: blur: ..."
        if re.fullmatch(r"row \d+", part):
            break  # a manifest's row: what follows names its columns, as the manifest spells them
        word = part.split(" ", 1)[0]
        if word in flags:
            parts[i] = flags[word] + part[len(word):]
            break
    message = ": ".join(parts)
    for api, cli in _PHRASES.items():
        message = message.replace(api, cli)
    return re.sub(r"\bnot allowed with (\w+)\b", lambda m: f"not allowed with {flags.get(m.group(1), m.group(1))}",
                  message)


# ---------------------------------------------------------------- results
def show(result: Any, out: IO[str], err: IO[str], *, as_json: bool = False) -> int:
    """Print an operation's result: notes and warnings on standard error, what it wrote (or its report as one
    JSON object) on standard output. The exit status: 1 when the result counts as failed, else 0."""
    for note in result.notes:
        print(f"note: {note}", file=err)
    for warning in result.warnings:
        print(f"warning: {warning}", file=err)
    if as_json:
        dump_json(result.report, out)
    elif result.summary:
        print(result.summary, file=out)
    if result.failed:
        print(f"{result.failed}", file=err)
        return 1
    return 0


# ---------------------------------------------------------------- JSON
def dump_json(obj, out: IO[str]) -> None:
    """One JSON object on one line; NaN and infinities (not JSON) become null."""
    from ..ops._result import finite

    print(json.dumps(finite(obj), allow_nan=False), file=out)
