"""The studio's query models, made from the options' declarations (:func:`normalkit.options.query_model`), so
``/openapi.json`` lists every option with its range and default; and the 422 message in the declaration's words."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Query
from fastapi.exceptions import RequestValidationError
from pydantic import Field

from ..errors import NormalkitError
from ..generate.options import GenerateOptions
from ..ops.maps import CheckOptions, ConvertOptions
from ..options import declarations, query_model
from .session import FORMATS, MAPS

PREVIEW_SIZES = (256, 512, 1024, 2048, 4096, 8192, 16384)
_SHORT: dict[str, Any] = {"max_length": 200, "pattern": r"^[\x20-\x7e]*$"}
#: The query of every map route: the generate options and the page's own fields.
MapQuery: Any = query_model(GenerateOptions, name="MapQuery", extra={
    "image": (str, Field("", description="image id (from /api/state or an upload)", **_SHORT)),
    "view": (str | None, Field(None, description="the page's view id: previews of one view supersede each other",
                               **_SHORT)),
    "seq": (int | None, Field(None, ge=0, description="the preview's sequence number in its view")),
    "max": (int | None, Field(None, description=f"reduced preview: longest side, one of {PREVIEW_SIZES}")),
    "format": (str, Field("png", description=f"download format: {', '.join(FORMATS)}", **_SHORT)),
    "map": (str, Field("normal", description=f"which map a download holds: {', '.join(MAPS)}", **_SHORT)),
})
ConvertQuery: Any = query_model(ConvertOptions, name="ConvertQuery", extra={
    "name": (str, Field("map.png", description="the uploaded file's name", **_SHORT))})
CheckQuery: Any = query_model(CheckOptions, name="CheckQuery", extra={
    "name": (str, Field("map.png", description="the uploaded file's name", **_SHORT))})
if TYPE_CHECKING:  # models made at run time: to a type checker they are Any
    Q = Any
    CheckQ = Any
    ConvertQ = Any
else:  # a route's parameters, as FastAPI reads them from the query string
    Q = Annotated[MapQuery, Query()]
    CheckQ = Annotated[CheckQuery, Query()]
    ConvertQ = Annotated[ConvertQuery, Query()]
_DECLARED = {o.name: o for cls in (GenerateOptions, ConvertOptions, CheckOptions) for o in declarations(cls)}


def validation_message(exc: RequestValidationError) -> str:
    """The first problem of a request, in the words of the option's declaration where it is one
    ("min_z: expected a number in [0, 1), got '1'"), else Pydantic's, with the field's name."""
    for problem in exc.errors():
        field = str(problem.get("loc", ("", "?"))[-1])
        o = _DECLARED.get(field)
        if o is not None and "input" in problem:
            try:
                o.parse(str(problem["input"]))
            except NormalkitError as ours:
                return str(ours)
        return f"{field}: {problem.get('msg', 'invalid')}"
    return "invalid request"


def preview_size(q: Any) -> int | None:
    if q.max is None:
        return None
    if q.max not in PREVIEW_SIZES:
        raise NormalkitError(f"max: expected one of {', '.join(map(str, PREVIEW_SIZES))}", option="max")
    return int(q.max)
