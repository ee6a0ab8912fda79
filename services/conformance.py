"""What both FastAPI services share so that they answer as their OpenAPI documents say.

- A 405 lists in `Allow` every method its path has. Starlette answers with the methods of the
  first route whose path matched: `/case-bases` said `Allow: POST` though it has a GET too.
- A request body is read as its schema says (`RequestBody`, `Integer`): FastAPI validates the
  parsed JSON in pydantic's lax mode, where `0` passed for a boolean, `false` for a number and
  `"5"` for an integer, all of which the schema refuses.
- A presence rule (`PresenceRule`) is also read from the booleans it once was: stored trainer
  jobs and older clients still send `true` or `false`.
- Every operation with a body documents the 400 FastAPI answers when the body cannot be read
  at all (bytes that are no JSON text, a broken multipart form); a body that is read but is
  not valid JSON, or not what the schema asks, is the 422 FastAPI documents itself.

Both work on the OpenAPI document, not on the router's routes, whose layout FastAPI changes
between versions (0.16x includes routers lazily).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import FastAPI, Request, Response
from fastapi.responses import JSONResponse
from pydantic import BaseModel, BeforeValidator, ConfigDict, Strict
from starlette.exceptions import HTTPException
from starlette.routing import compile_path

from understudy.retrieve.similarity import Presence

__all__ = ["UNREADABLE_BODY", "Integer", "PresenceRule", "RequestBody", "conform"]

UNREADABLE_BODY = "the body could not be read: bytes that are no JSON text, or a broken form"
_METHODS = frozenset({"get", "put", "post", "delete", "options", "head", "patch", "trace"})


class RequestBody(BaseModel):
    """A request body (or a part of one): unknown fields refused, nothing coerced. Enum and
    date-time fields, which JSON carries as strings, say `Field(strict=False)`."""

    model_config = ConfigDict(extra="forbid", strict=True)


def _integral(v: Any) -> Any:
    return int(v) if isinstance(v, float) and v.is_integer() else v


# JSON Schema's integer includes 59.0, which pydantic's strict int refuses
Integer = Annotated[int, BeforeValidator(_integral)]
"""An integer field of a `RequestBody`: ints and integral floats; no booleans or strings."""


def _presence_rule(v: Any) -> Any:
    if isinstance(v, bool):
        return Presence.ALL if v else Presence.NONE
    return v


# presence was a boolean before it became a rule: true is `all`, false `none`
PresenceRule = Annotated[
    Presence,
    Strict(False),  # an enum, which JSON carries as a string
    BeforeValidator(_presence_rule, json_schema_input_type=Presence | bool),
]
"""A `similarity.Presence` field of a `RequestBody`: its values, or the booleans it once was."""


def conform(app: FastAPI, problem: type[BaseModel]) -> None:
    """Make `app`'s 405s name every method of their path, and document on each operation with
    a body the 400 of an unreadable one (its body shaped as `problem`)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        doc = generate()  # FastAPI's, cached: what is added here is added once
        schemas = doc.setdefault("components", {}).setdefault("schemas", {})
        schemas.setdefault(problem.__name__, problem.model_json_schema())
        ref = {"$ref": f"#/components/schemas/{problem.__name__}"}
        for operations in doc.get("paths", {}).values():
            for method, operation in operations.items():
                if method in _METHODS and "requestBody" in operation:
                    operation["responses"].setdefault(
                        "400",
                        {
                            "description": UNREADABLE_BODY,
                            "content": {"application/json": {"schema": ref}},
                        },
                    )
        return doc

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way to extend it
    app.add_exception_handler(405, _method_not_allowed)


async def _method_not_allowed(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    allow = (exc.headers or {}).get("Allow", "")
    path = request.url.path
    documented: set[str] = set()
    paths: dict[str, dict[str, Any]] = request.app.openapi().get("paths", {})
    for template, operations in paths.items():
        if compile_path(template)[0].match(path):
            documented |= {m.upper() for m in operations if m in _METHODS}
    if documented:  # else a path the document leaves out (the pages): Starlette's answer
        allow = ", ".join(sorted(documented))
    return JSONResponse({"detail": exc.detail}, 405, headers={"Allow": allow})
