"""Options, declared once: a frozen dataclass per operation, each field one option.

A field's type (``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]``, each optionally ``| None``) and
its :func:`option` metadata (help, range or choices, unit, command-line spelling, the studio's slider) are the
only declaration of that option. Everything else is derived from it:

- the values are checked when the dataclass is made (:meth:`Options.__post_init__`), so the Python API, a batch
  manifest and the studio refuse the same values with the same message, naming the option;
- :func:`add_arguments` makes the argparse options (help with default and range, types that check where they
  parse), :meth:`Options.from_namespace` reads them back;
- :meth:`Options.from_mapping` reads text or JSON values by option name (manifest rows, query strings);
- :func:`query_model` makes the Pydantic model that FastAPI validates and documents in ``/openapi.json``;
- :func:`schema` is the JSON the studio's page builds its controls from.

A new option is one field in one dataclass. docs/architecture.md says where each operation's options live.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from .errors import NormalkitError

T = TypeVar("T", bound="Options")
_KEY = "normalkit"
TRUE, FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off", "")


@dataclass(frozen=True)
class Spec:
    """What a field's type does not say: the option's help, range or choices, unit and spellings."""

    help: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    unit: str = ""
    flag: str | None = None  #: the command-line spelling, when it is not ``--name-with-dashes``
    metavar: str | None = None
    exclusive: str | None = None  #: options with the same group name exclude each other
    max_items: int | None = None  #: for a list of numbers
    control: Mapping[str, Any] | None = None  #: the studio's control: {"max": 64, "step": 0.1}; None: none
    cli: bool = True  #: False: not a command-line option (set by the adapter itself)
    #: for text: a function that checks a value (and may raise NormalkitError naming the option); its return
    #: value is not kept, so the option stays text (a size "960x540", a light "dir:0,1,0")
    validate: Any = None
    #: the stage of its operation that reads it, where a front end caches a stage's result ("height": generate's
    #: height from the image, which the studio keeps while the sliders after it move; its cache key)
    stage: str | None = None


def option(default: Any, help: str, **spec: Any) -> Any:  # noqa: A002 - the word every option declaration uses
    """A dataclass field that is an option: ``strength: float = option(8.0, "k: ...", lo=0)``."""
    return dataclasses.field(default=default, metadata={_KEY: Spec(help=help, **spec)})


@dataclass(frozen=True)
class Option:
    """One option as its declaration resolves: name, kind, default, and the checks of its kind."""

    name: str
    kind: str  #: "number", "whole", "switch", "choice", "text", "numbers" or "texts" (a repeatable text)
    default: Any
    optional: bool  #: None is a value (meaning "not given")
    spec: Spec

    @property
    def flag(self) -> str:
        return self.spec.flag or "--" + self.name.replace("_", "-")

    @property
    def choices(self) -> tuple | None:
        return self.spec.choices

    def range_text(self) -> str:
        return _range_text(self.spec)

    def _expected(self) -> str:
        if self.kind == "whole":
            s = self.spec
            return f"a whole number from {s.lo:g} to {s.hi:g}" if self.range_text() else "a whole number"
        if self.kind == "number":
            return f"a number in {self.range_text()}" if self.range_text() else "a finite number"
        if self.kind == "choice":
            return "one of " + ", ".join(map(str, self.choices or ()))
        if self.kind == "switch":
            return "true or false"
        if self.kind == "numbers":
            return "comma-separated non-negative numbers"
        return "text"

    def fail(self, value: Any) -> NormalkitError:
        shown = repr(value if not isinstance(value, str) else value[:40])
        return NormalkitError(f"{self.name}: expected {self._expected()}, got {shown}", option=self.name)

    def _in_range(self, v: float) -> bool:
        s = self.spec
        below = s.lo is not None and (v <= s.lo if s.lo_open else v < s.lo)
        above = s.hi is not None and (v >= s.hi if s.hi_open else v > s.hi)
        return not (below or above)

    def check(self, value: Any) -> Any:
        """The value in its canonical type (int for a whole number, a tuple for numbers), or the error."""
        if value is None and self.optional:
            return None
        k = self.kind
        if k == "switch":
            if not isinstance(value, (bool, int)) or value not in (0, 1):
                raise self.fail(value)
            return bool(value)
        if k in ("number", "whole") or (k == "choice" and isinstance(self.default, int)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise self.fail(value)
            if k != "number" and value != int(value):
                raise self.fail(value)
            v: Any = float(value) if k == "number" else int(value)
            if k == "choice":
                if v not in (self.choices or ()):
                    raise self.fail(value)
            elif not self._in_range(v):
                raise self.fail(value)
            return v
        if k == "choice":
            if value not in (self.choices or ()):
                raise self.fail(value)
            return value
        if k == "numbers":
            try:
                items = tuple(float(x) for x in value)
            except (TypeError, ValueError):
                raise self.fail(value) from None
            n = self.spec.max_items
            if not items or any(not math.isfinite(x) or x < 0 for x in items) or (n is not None and len(items) > n):
                if n is not None and len(items) > n:
                    raise NormalkitError(f"{self.name}: at most {n} values, got {len(items)}", option=self.name)
                raise self.fail(value)
            return items
        if k == "texts":
            if isinstance(value, str) or not all(isinstance(x, str) for x in value):
                raise self.fail(value)
            items = tuple(value)
            for x in items if self.spec.validate else ():
                self.spec.validate(x)
            return items
        if not isinstance(value, str):
            raise self.fail(value)
        if self.spec.validate is not None:
            self.spec.validate(value)
        return value

    def parse(self, text: str) -> Any:
        """A value from text (a command-line word, a manifest cell, a query parameter), checked."""
        if any(not c.isprintable() and c not in " \t\n\r\x0b\x0c" for c in str(text)):
            raise self.fail(text)  # a control character is never part of a value (and never reaches a message)
        t = str(text).strip(" \t\n\r\x0b\x0c")
        if self.optional and t == "":
            return None
        k = self.kind
        try:
            if k == "switch":
                if t.lower() not in TRUE + FALSE:
                    raise ValueError
                return self.check(t.lower() in TRUE)
            if k == "number":
                return self.check(float(t))
            if k == "whole" or (k == "choice" and isinstance(self.default, int)):
                return self.check(int(t))
            if k == "numbers":
                return self.check([float(x) for x in t.split(",") if x.strip()])
            if k == "texts":
                return self.check(tuple(x for x in t.split(";") if x.strip()))
        except ValueError:
            raise self.fail(text) from None
        return self.check(t)

    def text(self, value: Any) -> str:
        """The value as a command-line word (the inverse of :meth:`parse`)."""
        if self.kind == "numbers":
            return ",".join(f"{x:g}" for x in value)
        if self.kind == "texts":
            return ";".join(value)
        if self.kind == "number":
            return repr(float(value)) if float(value) != int(value) else str(int(value))
        return str(value)

    def json_value(self, value: Any) -> Any:
        return list(value) if isinstance(value, tuple) else value


def _kind(tp: Any, spec: Spec) -> tuple[str, bool]:
    optional = False
    args = typing.get_args(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in args:
        optional = True
        tp = next(a for a in args if a is not type(None))
    if spec.choices is not None:
        return "choice", optional
    if tp is bool:
        return "switch", optional
    if tp is int:
        return "whole", optional
    if tp is float:
        return "number", optional
    if tp is str:
        return "text", optional
    if typing.get_origin(tp) is tuple:
        return ("texts" if typing.get_args(tp)[0] is str else "numbers"), optional
    raise TypeError(f"option type {tp!r} is not one normalkit declares")


_CACHE: dict[type, tuple[Option, ...]] = {}


def declarations(cls: type) -> tuple[Option, ...]:
    """The options of an options dataclass, in declaration order."""
    if cls not in _CACHE:
        hints = typing.get_type_hints(cls)
        out = []
        for f in dataclasses.fields(cls):
            spec = f.metadata.get(_KEY)
            if spec is None:
                continue
            kind, optional = _kind(hints[f.name], spec)
            out.append(Option(f.name, kind, f.default, optional, spec))
        _CACHE[cls] = tuple(out)
    return _CACHE[cls]


def suggest(word: str, names: list[str]) -> str:
    """' (did you mean X?)' for the closest of ``names``, or ''."""
    close = difflib.get_close_matches(word, names, n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


@dataclass(frozen=True)
class Options:
    """Base of every operation's options: checked when made, read from text, namespaces and mappings."""

    #: the operation these options belong to (its messages and the command line's name)
    operation: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Each options class's docstring gains its options (``help(GenerateOptions)``), from the declarations."""
        super().__init_subclass__(**kwargs)
        lines = [_doc_line(name, f) for name, f in vars(cls).items()
                 if isinstance(f, dataclasses.Field) and _KEY in f.metadata]
        if lines:
            head = (cls.__doc__ or f"The options of ``{cls.operation or cls.__name__}``.").rstrip()
            cls.__doc__ = head + "\n\n    Options (name: meaning; default; range):\n\n" + "\n".join(lines) + "\n"

    def __post_init__(self) -> None:
        groups: dict[str, str] = {}
        for o in declarations(type(self)):
            value = o.check(getattr(self, o.name))
            object.__setattr__(self, o.name, value)
            if o.spec.exclusive and value != o.default:
                other = groups.setdefault(o.spec.exclusive, o.name)
                if other != o.name:
                    raise NormalkitError(f"{o.name}: not allowed with {other} (give one of them)", option=o.name)

    @classmethod
    def declarations(cls) -> tuple[Option, ...]:
        return declarations(cls)

    @classmethod
    def of(cls: type[T], value: Any) -> T:
        """``value`` as these options: the options themselves, a mapping of them by name (read as a manifest
        row is: ``{"strength": 3}``), or None for the defaults; anything else is refused naming ``options``."""
        if isinstance(value, cls):
            return value
        if value is None:
            return cls()
        if isinstance(value, Mapping):
            return cls.from_mapping(value)
        raise NormalkitError(f"options: expected {cls.__name__} or a mapping of its options by name, got "
                             f"{type(value).__name__}", option="options")

    @classmethod
    def checked(cls, **arguments: Any) -> tuple:
        """A function's arguments that are these options, each checked by its declaration (the canonical
        values, in the order given; NormalkitError naming the option for a bad one)."""
        known = {o.name: o for o in declarations(cls)}
        return tuple(known[name].check(value) for name, value in arguments.items())

    @classmethod
    def names(cls) -> list[str]:
        return [o.name for o in declarations(cls)]

    @classmethod
    def from_mapping(cls: type[T], values: Mapping[str, Any], *, where: str = "") -> T:
        """Options by name (``min_z`` or ``min-z``) from text or JSON values; an empty value is the default.
        An unknown name is refused with the closest option's name."""
        known = {o.name: o for o in declarations(cls)}
        kwargs: dict[str, Any] = {}
        prefix = f"{where}: " if where else ""
        for raw, value in values.items():
            name = str(raw).strip().replace("-", "_")
            o = known.get(name)
            if o is None:
                raise NormalkitError(f"{prefix}{raw!s}: no option of {cls.operation or cls.__name__}"
                                     f"{suggest(name, list(known))} (its options: {', '.join(known)})",
                                     option=str(raw))
            if value is None or (isinstance(value, str) and value.strip() == ""):
                continue
            try:
                kwargs[name] = o.parse(value) if isinstance(value, str) else o.check(
                    tuple(value) if isinstance(value, list) else value)
            except NormalkitError as exc:
                raise NormalkitError(f"{prefix}{exc}", option=name) from None
        try:
            return cls(**kwargs)
        except NormalkitError as exc:
            raise NormalkitError(f"{prefix}{exc}", option=exc.option) from None

    @classmethod
    def from_namespace(cls: type[T], ns: Any) -> T:
        """From an argparse namespace made by :func:`add_arguments` (same names)."""
        values = {o.name: getattr(ns, o.name) for o in declarations(cls) if hasattr(ns, o.name)}
        for o in declarations(cls):  # a repeatable option given no time is its default
            if o.kind == "texts" and values.get(o.name) is None:
                values[o.name] = o.default
        return cls(**values)

    def stage_values(self, stage: str) -> tuple:
        """The values of the options that ``stage`` reads (declared with ``stage=``): a cache key for its result."""
        return tuple((o.name, getattr(self, o.name)) for o in declarations(type(self)) if o.spec.stage == stage)

    def changed(self) -> dict[str, Any]:
        """The options that differ from their defaults, as JSON values (a batch job's options)."""
        return {o.name: o.json_value(getattr(self, o.name)) for o in declarations(type(self))
                if getattr(self, o.name) != o.default}

    def command_words(self) -> list[str]:
        """The command-line words that set the options that differ from their defaults."""
        words: list[str] = []
        for o in declarations(type(self)):
            v = getattr(self, o.name)
            if v == o.default or not o.spec.cli:
                continue
            if o.kind == "texts":
                words += [w for x in v for w in (o.flag, x)]
            else:
                words += [o.flag] if o.kind == "switch" else [o.flag, o.text(v)]
        return words

    def replace(self: T, **changes: Any) -> T:
        return dataclasses.replace(self, **changes)


def _range_text(s: Spec) -> str:
    """``[0, 1)``, ``(-inf, 4]``...; empty without bounds."""
    if s.lo is None and s.hi is None:
        return ""
    left = "(-inf" if s.lo is None else ("(" if s.lo_open else "[") + f"{s.lo:g}"
    right = "inf)" if s.hi is None else f"{s.hi:g}" + (")" if s.hi_open else "]")
    return f"{left}, {right}"


def _doc_line(name: str, f: dataclasses.Field) -> str:
    """One option in its class's docstring: ``name: help; default X; range``."""
    spec: Spec = f.metadata[_KEY]
    default = f.default
    words = [f"    {name}: {spec.help}", f"default {default!r}"]
    if spec.choices is not None:
        words.append("one of " + ", ".join(map(str, spec.choices)))
    elif _range_text(spec):
        words.append(f"range {_range_text(spec)}")
    if spec.unit:
        words.append(spec.unit)
    return "; ".join(words)


# ---------------------------------------------------------------- adapters derived from the declaration
def help_text(o: Option) -> str:
    """The option's help with its unit, range and default (as ``--help`` and the page show it)."""
    text = o.spec.help
    extra = []
    if o.spec.unit:
        extra.append(o.spec.unit)
    if o.range_text():
        extra.append(f"range {o.range_text()}")
    if o.default is not None and o.default is not False and o.kind != "choice":
        extra.append(f"default {o.text(o.default)}")
    elif o.kind == "choice" and o.default is not None:
        extra.append(f"default {o.default}")
    return text + (f" ({'; '.join(extra)})" if extra else "")


def add_arguments(parser: Any, cls: type[Options], *, skip: tuple[str, ...] = ()) -> None:
    """The argparse options of ``cls``: each checked where it is parsed, its help with default and range."""
    import argparse

    groups: dict[str, Any] = {}
    for o in declarations(cls):
        if not o.spec.cli or o.name in skip:
            continue
        target = parser
        if o.spec.exclusive:
            if o.spec.exclusive not in groups:
                groups[o.spec.exclusive] = parser.add_mutually_exclusive_group()
            target = groups[o.spec.exclusive]
        help_ = help_text(o).replace("%", "%%")
        if o.kind == "switch":
            target.add_argument(o.flag, dest=o.name, action="store_true", help=help_)
            continue

        def parse(text: str, o: Option = o) -> Any:
            if not str(text).strip():  # a manifest's empty cell means the default; an empty word typed does not
                raise argparse.ArgumentTypeError(f"expected {o._expected()}, got an empty value")
            try:
                return o.parse(text)
            except NormalkitError as exc:
                raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[-1]) from None

        parse.__name__ = o.name  # argparse names the type in "invalid <name> value"
        kwargs: dict[str, Any] = {"dest": o.name, "default": o.default, "type": parse, "help": help_}
        if o.kind == "texts":  # repeated: --light A --light B; each word checked alone
            kwargs.update(action="append", default=None, type=lambda t, o=o: _one_text(o, t))
        if o.choices is not None:
            kwargs["choices"] = o.choices
        elif o.spec.metavar:
            kwargs["metavar"] = o.spec.metavar
        target.add_argument(o.flag, **kwargs)


def _one_text(o: Option, text: str) -> str:
    import argparse

    try:
        if o.spec.validate is not None:
            o.spec.validate(text)
    except NormalkitError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[-1]) from None
    return text


def option_of(flag_or_name: str, classes: list[type[Options]]) -> Option | None:
    for cls in classes:
        for o in declarations(cls):
            if flag_or_name in (o.name, o.flag):
                return o
    return None


def query_model(cls: type[Options], *, name: str | None = None, extra: Mapping[str, Any] | None = None) -> Any:
    """A Pydantic model of ``cls``'s options for FastAPI (query or body): types, defaults, ranges, choices and
    help, so ``/openapi.json`` documents every option. Its values go on to :meth:`Options.from_mapping`, which
    applies the same checks again (one rule). ``extra`` adds fields of the route's own (name -> (type, Field))."""
    from typing import Annotated, Literal

    from pydantic import BeforeValidator, ConfigDict, Field, create_model

    fields: dict[str, Any] = {}
    for o in declarations(cls):
        s = o.spec
        kw: dict[str, Any] = {"description": help_text(o)}
        if o.kind == "choice":
            tp: Any = Literal[tuple(s.choices or ())]
            if isinstance(o.default, int):  # whole-number choices (bits 8 or 16) arrive as text in a query
                tp = Annotated[tp, BeforeValidator(_whole_text)]
        elif o.kind == "switch":
            tp = bool
        elif o.kind in ("number", "whole"):
            tp = float if o.kind == "number" else Annotated[int, BeforeValidator(_whole_text)]
            if o.kind == "whole":
                kw["strict"] = True  # "0.0" is no whole number on the command line either
            if s.lo is not None:
                kw["gt" if s.lo_open else "ge"] = s.lo
            if s.hi is not None:
                kw["lt" if s.hi_open else "le"] = s.hi
            if o.kind == "number":
                kw["allow_inf_nan"] = False
        else:  # text, and numbers as "w1,w2,..." in a query
            tp = str
            if o.kind == "numbers":
                kw["pattern"] = r"^[0-9eE.+, -]*$"
                kw["max_length"] = 200
        default = o.text(o.default) if o.kind == "numbers" and o.default is not None else o.default
        fields[o.name] = (tp | None if o.optional else tp, Field(default, **kw))
    fields.update(extra or {})
    model = create_model(name or f"{cls.__name__}Query", __config__=ConfigDict(extra="forbid"), **fields)
    return model


def _whole_text(value: Any) -> Any:
    if isinstance(value, str) and value.strip().lstrip("+-").isdigit():
        return int(value)
    return value


def from_model(cls: type[T], model: Any) -> T:
    """The options of ``cls`` from a model made by :func:`query_model` (its other fields are ignored)."""
    names = set(cls.names())
    return cls.from_mapping({k: v for k, v in model.model_dump().items() if k in names})


def schema(cls: type[Options]) -> list[dict[str, Any]]:
    """Every option of ``cls`` as JSON: what the studio's page builds its controls from."""
    out = []
    for o in declarations(cls):
        s = o.spec
        out.append({"name": o.name, "kind": o.kind, "default": o.json_value(o.default), "optional": o.optional,
                    "choices": list(s.choices) if s.choices is not None else None, "min": s.lo, "max": s.hi,
                    "min_open": s.lo_open, "max_open": s.hi_open, "unit": s.unit, "help": s.help,
                    "flag": o.flag, "exclusive": s.exclusive, "control": dict(s.control) if s.control else None})
    return out
