"""One declaration per option: the command line, the API's OpenAPI document, the studio's page schema and the
batch manifest's validator expose the same names, defaults, ranges and choices, because they are all made from
the operations' options dataclasses. Each surface is read back as its users meet it (argparse's actions, the
OpenAPI JSON, /api/state, a manifest row), not through the declaration itself."""

from __future__ import annotations

import argparse
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from normalkit.errors import NormalkitError
from normalkit.ops import OPERATIONS, GenerateOptions
from normalkit.options import declarations

from .test_cli import run


def _actions(command: str) -> dict[str, argparse.Action]:
    from normalkit.cli import command_parser

    return {a.dest: a for a in command_parser(command)._actions}


def _accepts(action: argparse.Action, text: str) -> bool:
    try:
        action.type(text)  # type: ignore[misc]
    except argparse.ArgumentTypeError:
        return False
    return action.choices is None or action.type(text) in action.choices  # type: ignore[misc]


def _probes(o) -> list[tuple[str, bool]]:
    """Values at and just beyond the declared ends, with whether the declaration allows them."""
    s = o.spec
    out = []
    for end, is_open, outward in ((s.lo, s.lo_open, -1), (s.hi, s.hi_open, 1)):
        if end is None:
            continue
        step = 1 if o.kind == "whole" else max(abs(end), 1) * 1e-6
        out += [(repr(end) if o.kind == "number" else str(int(end)), not is_open),
                (repr(end + outward * step) if o.kind == "number" else str(int(end + outward * step)), False)]
    return out


@pytest.mark.parametrize("name", [n for n, op in OPERATIONS.items()])
def test_the_command_line_is_the_declaration(name):
    """Every declared option is a flag of its command with the declared default, choices and range."""
    actions = _actions(name)
    for o in declarations(OPERATIONS[name].options):
        a = actions[o.name]
        assert o.flag in a.option_strings
        if o.kind == "switch":
            assert a.nargs == 0 and a.default is False
            continue
        assert a.default == (None if o.kind == "texts" else o.default), o.name
        if o.kind == "choice":
            assert tuple(a.choices) == o.choices
        for text, allowed in _probes(o):
            assert _accepts(a, text) == allowed, (o.name, text)
        help_ = a.help or ""
        if o.default not in (None, False):
            assert "default" in help_, o.name  # --help shows every default ...
        if o.range_text():
            assert o.range_text() in help_, o.name  # ... and every range


def test_openapi_and_the_page_schema_are_the_declaration():
    from fastapi.testclient import TestClient

    from normalkit.web.app import create_app
    from normalkit.web.session import Session

    session = Session(builtins=False)
    try:
        with TestClient(create_app(session), base_url="http://127.0.0.1:8765",
                        headers={"X-Normalkit-Token": session.token}) as client:
            spec = client.get("/openapi.json").json()
            page = {o["name"]: o for o in client.get("/api/state").json()["options"]}
    finally:
        session.close()
    params = {p["name"]: p for p in spec["paths"]["/api/map.png"]["get"]["parameters"]}
    for o in declarations(GenerateOptions):
        p = params[o.name]["schema"]
        shown = p.get("anyOf", [p])[0]  # an optional option: [its type, null]
        want = list(o.default) if isinstance(o.default, tuple) else o.default
        if o.kind == "numbers" and o.default is not None:
            want = o.text(o.default)
        assert p.get("default") == want, o.name
        if o.kind == "choice":
            assert shown.get("enum", [shown.get("const")]) == list(o.choices), o.name
        s = o.spec
        if s.lo is not None:
            assert shown["exclusiveMinimum" if s.lo_open else "minimum"] == s.lo, o.name
        if s.hi is not None:
            assert shown["exclusiveMaximum" if s.hi_open else "maximum"] == s.hi, o.name
        assert o.spec.help in params[o.name].get("description", ""), o.name
        # the page's controls are built from this schema (app.js lists no option)
        q = page[o.name]
        assert (q["default"], q["min"], q["max"], q["kind"]) == (want if o.kind != "numbers" else
                                                                 o.json_value(o.default), s.lo, s.hi, o.kind)
        assert q["choices"] == (list(o.choices) if o.choices else None)


def test_the_page_lists_no_option_of_its_own():
    from importlib import resources

    static = resources.files("normalkit.web").joinpath("static")
    text = static.joinpath("app.js").read_text() + static.joinpath("index.html").read_text()
    for o in declarations(GenerateOptions):
        if o.spec.control and o.name not in ("bits", "y"):  # bits: the Export panel's select; y: the 3D view reads it
            assert f'"{o.name}"' not in text and f'id="{o.name}"' not in text, o.name


@pytest.mark.parametrize("name", [n for n, op in OPERATIONS.items() if op.batch])
def test_the_manifest_validator_is_the_declaration(tmp_path, name):
    """A manifest row takes every option by its name, refuses what the declaration refuses (naming the option)
    and what no declaration has (with the closest name)."""
    from normalkit.batch.manifest import job_from_row

    op = OPERATIONS[name]
    row = {"command": name, "output": str(tmp_path / "o.png")}
    row.update({r: "x" for r in op.inputs})
    for o in declarations(op.options):
        job = job_from_row(2, {**row, o.name: "" if o.default is None else o.text(o.default)}, where="m.csv")
        assert job.option_values == {}, o.name  # the default is no option at all
        for text, allowed in _probes(o):
            if allowed:
                job_from_row(2, {**row, o.name: text}, where="m.csv")
            else:
                with pytest.raises(NormalkitError, match=rf"m.csv: row 2: {o.name}: ") as e:
                    job_from_row(2, {**row, o.name: text}, where="m.csv")
                assert e.value.option == o.name
    first = declarations(op.options)[0].name if declarations(op.options) else None
    if first:
        with pytest.raises(NormalkitError, match="did you mean"):
            job_from_row(2, {**row, first[:-1] + "q" + first[-1]: "1"}, where="m.csv")


@settings(max_examples=200, deadline=None)
@given(name=st.sampled_from([o.name for o in declarations(GenerateOptions) if o.kind in ("number", "whole")]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                       st.text(max_size=8).filter(lambda t: t.strip() != "")))  # empty: the default
def test_every_surface_refuses_the_same_values(name, value):
    """For any value, argparse, the manifest (from_mapping), the API's model and the dataclass agree."""
    from pydantic import ValidationError

    from normalkit.options import query_model

    text = repr(value) if isinstance(value, float) else str(value)
    o = next(x for x in declarations(GenerateOptions) if x.name == name)
    cli = _accepts(_actions("generate")[name], text)
    try:
        GenerateOptions.from_mapping({name: text})
        manifest = True
    except NormalkitError:
        manifest = False
    model = query_model(GenerateOptions)
    try:
        api = GenerateOptions.from_mapping({name: model(**{name: text}).model_dump()[name]}) is not None
    except (ValidationError, NormalkitError):
        api = False
    assert cli == manifest == api, (name, text, cli, manifest, api)
    if isinstance(value, float) and math.isfinite(value) and cli:
        assert GenerateOptions(**{name: value}).replace().__dict__[name] == o.check(value)


def test_a_mistyped_option_gets_the_closest_one_and_the_commands_help():
    code, _, err = run("generate", "x.png", "-o", "y.png", "--strenght", "8")
    assert code == 2 and "--strenght 8 (did you mean --strength?)" in err and "normalkit generate --help" in err


def test_messages_name_the_option_as_each_surface_spells_it():
    with pytest.raises(NormalkitError) as e:
        GenerateOptions(min_z=1.0)
    assert str(e.value).startswith("min_z: ") and e.value.option == "min_z"
    code, _, err = run("generate", "x.png", "-o", "y.png", "--detail", "fine", "--scales", "1,2")
    assert code == 2 and "--scales" in err and "--detail" in err
