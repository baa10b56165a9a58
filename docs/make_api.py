"""Write docs/api.md from the docstrings and the option declarations (run: .venv/bin/python docs/make_api.py).

tests/test_api_docs.py checks that the page is what this script writes now, and runs every example in it."""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

OUT = Path(__file__).parent / "api.md"


def _doc(obj) -> str:
    return inspect.cleandoc(obj.__doc__ or "(no docstring)")


def _signature(name: str, obj) -> str:
    try:
        return f"{name}{inspect.signature(obj)}"
    except (TypeError, ValueError):
        return name


def _entry(name: str, obj) -> list[str]:
    kind = "class" if inspect.isclass(obj) else "function"
    return [f"### `{name}`", "", f"```python\n{kind} {_signature(name, obj)}\n```", "", "```text", _doc(obj), "```", ""]


def _options_table(cls) -> list[str]:
    from normalkit.options import declarations, help_text

    rows = ["| option | flag | kind | default | range / choices | help |", "|---|---|---|---|---|---|"]
    for o in declarations(cls):
        span = o.range_text() or (", ".join(map(str, o.choices)) if o.choices else "")
        default = "" if o.default is None else o.text(o.default) if o.kind != "switch" else str(o.default).lower()
        text = help_text(o).replace("|", "\\|")
        rows.append(f"| `{o.name}` | `{o.flag}` | {o.kind} | {default} | {span} | {text} |")
    return rows + [""]


def render() -> str:
    import normalkit
    from normalkit.ops import OPERATIONS

    lines = ["# API", "", "Written by `docs/make_api.py` from the docstrings and the option declarations; "
             "`tests/test_api_docs.py` checks it is current and runs its examples.", "",
             "## `normalkit`: arrays in, arrays out", "",
             "```text", _doc(normalkit), "```", ""]
    for name in normalkit.__all__:
        if name.startswith("__") or name in ("ops", "options"):
            continue
        lines += _entry(name, getattr(normalkit, name))
    lines += ["## `normalkit.ops`: the operations (files in, files out)", "", "```text", _doc(normalkit.ops), "```", ""]
    for op in OPERATIONS.values():
        lines += _entry(f"normalkit.ops.{op.name}", op.function)
        lines += [f"Inputs: {', '.join(op.inputs)}; options: `{op.options.__name__}`"
                  + ("" if op.batch else " (not in batch manifests)") + ".", ""]
        lines += _options_table(op.options)
    lines += ["## `normalkit.options`: how an option is declared", "", "```text", _doc(normalkit.options), "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    OUT.write_text(render(), encoding="utf-8")
    print(f"wrote {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
