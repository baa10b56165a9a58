"""The layers of docs/architecture.md, read from the source: every import (module level or inside a function)
points down. The front ends (cli, web, batch) sit on ops; nothing below ops imports them or ops."""

from __future__ import annotations

import ast
from pathlib import Path

import normalkit

ROOT = Path(normalkit.__file__).parent
FRONT = {"cli", "web", "batch"}


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def imports() -> dict[str, set[str]]:
    """normalkit module -> the normalkit modules it imports."""
    out: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        package = name if rel.name == "__init__" else name.rsplit(".", 1)[0]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.startswith("normalkit"):
                    found.add(target)
                    found.update(f"{target}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("normalkit"))
        out[name] = found
    return out


def test_the_library_does_not_import_its_front_ends_or_ops():
    for module, targets in imports().items():
        here = _package(module)
        for target in targets:
            there = _package(target)
            if there in FRONT and there != here:
                assert here in ("cli", "__main__"), f"{module} imports {target}"  # the CLI starts the others
            if there == "ops":
                assert here in FRONT | {"ops"}, f"{module} imports {target}"


def test_the_front_ends_do_not_parse_argv():
    for module in imports():
        if _package(module) in ("web", "batch", "ops"):
            text = (ROOT.parent / (module.replace(".", "/") + ".py")).read_text() if \
                (ROOT.parent / (module.replace(".", "/") + ".py")).exists() else ""
            assert "argparse" not in text and "parse_args" not in text, module


def test_no_circle_between_packages():
    graph: dict[str, set[str]] = {}
    for module, targets in imports().items():
        here = _package(module)
        graph.setdefault(here, set()).update(_package(t) for t in targets if _package(t) not in ("", here))

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for nxt in graph.get(todo.pop(), ()):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen

    circles = sorted(p for p in graph if p in reach(p))
    assert circles == [], circles


def test_building_the_command_line_loads_no_kernels():
    """The parser (every command's options and help, the bake's map list included) is built without numba,
    Embree or OpenGL: `normalkit --help` and a refused option answer in interpreter start-up time."""
    import subprocess
    import sys

    code = ("import sys; from normalkit.cli._main import build_parser; build_parser(); "
            "print(sorted(m for m in ('numba', 'embreex', 'moderngl', 'pxr', 'ufbx') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
