"""The retrieval service: the app factory, its lifespan, error mapping and request guard."""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.conformance import conform
from services.retrieval import ui
from services.retrieval.fairness import FairPool
from services.retrieval.indexes import IndexCache
from services.retrieval.lookups import Lookups
from services.retrieval.metrics import Metrics
from services.retrieval.routes import admin, case_bases, health, matches, retrieve, weight_sets
from services.retrieval.schemas import Problem
from services.retrieval.settings import Settings
from understudy.retrieve.similarity import Similarity
from understudy.store.records import Conflict, ImportFailed, NotFound
from understudy.store.repository import Store

__all__ = ["create_app"]

log = logging.getLogger(__name__)

DESCRIPTION = """
k-NN action queries over case bases of observed RoboCup players, for many teams at once.

Every route but health and metrics needs a token: `Authorization: Bearer <token>`. The admin
token (`UNDERSTUDY_ADMIN_TOKEN`) creates teams and issues their tokens; a team's token reaches
that team's case bases, weight sets and matches only.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A retrieval app on the database `settings.database_url` names (already migrated)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store.from_url(settings.database_url)
        app.state.store = store
        app.state.lookups = Lookups(store, settings.lookup_ttl_s)
        app.state.indexes = IndexCache(
            store,
            int(settings.index_memory_mb * (1 << 20)),
            Similarity(
                form=settings.similarity_form,
                pair=settings.similarity_pair,
                presence=settings.similarity_presence,
            ),
            metrics,
        )
        app.state.pool = FairPool(settings.work_threads, settings.team_concurrency)
        try:
            if settings.preload:
                await app.state.indexes.preload()
            yield
        finally:
            app.state.pool.close()
            await app.state.indexes.wait_built()
            await app.state.lookups.close()
            await store.close()

    metrics = Metrics()
    app = FastAPI(
        title="Understudy retrieval", version="1", description=DESCRIPTION, lifespan=lifespan
    )
    app.state.settings = settings
    app.state.metrics = metrics
    # the hot route first: the router tries each route in turn, ~10 µs apiece
    routers = (retrieve, health, admin, case_bases, weight_sets, matches)
    for r in routers:
        app.include_router(r.router)
    app.include_router(ui.router)
    app.mount("/ui/static", StaticFiles(directory=ui.STATIC), name="ui-static")

    async def not_found(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(e)})

    async def conflict(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(e)})

    async def import_failed(_: Request, e: Exception) -> JSONResponse:
        assert isinstance(e, ImportFailed)
        return JSONResponse(
            status_code=422, content={"detail": e.message, "files": [f.to_json() for f in e.files]}
        )

    async def bad_value(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": str(e)})

    app.add_exception_handler(NotFound, not_found)
    app.add_exception_handler(Conflict, conflict)
    app.add_exception_handler(ImportFailed, import_failed)
    app.add_exception_handler(ValueError, bad_value)
    app.add_exception_handler(ui.Answered, ui.answered)
    app.add_middleware(Guard, settings=settings, metrics=metrics)
    conform(app, Problem)
    return app


# The pages' own script and style only, nothing framed, no Referer: every response gets these.
_CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; form-action 'self'; frame-ancestors 'none'; base-uri 'none'"
)
# FastAPI's /docs and /redoc load Swagger UI and ReDoc from their CDN, start them with an inline
# script and style themselves inline; they show nothing but our own OpenAPI document.
_DOCS_CSP = (
    "default-src 'none'; script-src 'unsafe-inline' https://cdn.jsdelivr.net; "
    "style-src 'unsafe-inline' https://cdn.jsdelivr.net https://fonts.googleapis.com; "
    "font-src https://fonts.gstatic.com; img-src 'self' data: https://fastapi.tiangolo.com "
    "https://cdn.redoc.ly; connect-src 'self'; worker-src blob:; frame-ancestors 'none'; "
    "base-uri 'none'"
)
_SECURITY = [
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"x-content-type-options", b"nosniff"),
]
_HEADERS = [*_SECURITY, (b"content-security-policy", _CSP.encode())]
_DOCS_HEADERS = [*_SECURITY, (b"content-security-policy", _DOCS_CSP.encode())]
_DOCS = ("/docs", "/redoc")


class Guard:
    """Refuses oversized bodies (413, by header or as they stream), answers an unhandled error
    with a 500 of problem JSON (a proper response: Starlette's own re-raises it after answering,
    and uvicorn then drops the keep-alive connection), puts the security headers on every
    response, and times every request."""

    def __init__(self, app: ASGIApp, settings: Settings, metrics: Metrics) -> None:
        self.app = app
        self.settings = settings
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        path: str = scope["path"]
        limit = (
            self.settings.max_upload_bytes
            if path.endswith("/logs") or path == "/matches"
            else self.settings.max_body_bytes
        )
        status = 500
        started = False
        security = _DOCS_HEADERS if path.startswith(_DOCS) else _HEADERS

        async def send_timed(message: Message) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                status, started = message["status"], True
                message["headers"] = [*message.get("headers", ()), *security]
            await send(message)

        received = 0

        async def receive_limited() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise HTTPException(413, f"the body is larger than {limit} bytes")
            return message

        try:
            length = _content_length(scope)
            if length is not None and length > limit:
                await _send_json(
                    send_timed,
                    413,
                    {"detail": f"the body ({length} bytes) is larger than {limit} bytes"},
                )
                return
            await self.app(scope, receive_limited, send_timed)
        except HTTPException as e:  # raised while a body streamed, outside any route
            if started:
                raise
            await _send_json(send_timed, e.status_code, {"detail": e.detail})
        except Exception:
            if started:  # half a response went out: only closing the connection ends it
                raise
            log.exception("%s %s failed", scope["method"], path)
            await _send_json(
                send_timed,
                500,
                {"detail": "the service failed on this request (the error is in its log)"},
            )
        finally:
            route = scope.get("route")
            label = getattr(route, "path", "unmatched")
            self.metrics.latency.labels(scope["method"], label, str(status)).observe(
                time.perf_counter() - start
            )


def _content_length(scope: Scope) -> int | None:
    for k, v in scope["headers"]:
        if k == b"content-length":
            try:
                return int(v)
            except ValueError:
                return None
    return None


async def _send_json(send: Send, status: int, body: dict[str, Any]) -> None:
    response = JSONResponse(status_code=status, content=body)
    await send({"type": "http.response.start", "status": status, "headers": response.raw_headers})
    await send({"type": "http.response.body", "body": response.body})
