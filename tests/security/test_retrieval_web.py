"""Issue 16, item 7 ("smaller") for the retrieval service, each reproduction as a test: NUL in a
name or path parameter, weight-set metrics the pages could not draw, a 500 that reset the
connection, the token in the URL, login CSRF, the missing security headers, server temporary
paths in upload errors, and tokens that could neither expire nor be revoked."""

from __future__ import annotations

import asyncio
import gzip
import json
import re
import tempfile
from collections.abc import AsyncIterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from fastapi import FastAPI
from hypothesis import HealthCheck, given
from hypothesis import settings as hsettings
from hypothesis import strategies as st
from sqlalchemy import text
from typer.testing import CliRunner

from services.processes import free_port
from services.retrieval import Settings, create_app, ui
from services.retrieval.ui import COOKIE
from tests.services.retrieval import conftest as retrieval
from tests.services.retrieval.conftest import ADMIN, Headers, MakeTeam, upload
from tests.waiting import until
from understudy.cli.main import app as cli
from understudy.store.engine import make_engine
from understudy.store.records import WeightSetInfo
from understudy.store.repository import Store

NUL = "x\x00y"
SCENE = {"objects": [{"type": "ball", "name": "b", "distance": 3, "direction": 10}]}
ADMIN_HEADERS = {"Authorization": f"Bearer {ADMIN}"}
TEMPLATES = Path(ui.__file__).with_name("templates")
CSRF_COOKIE = "understudy_csrf"

# the retrieval service's fixtures (an app on SQLite, then Postgres; clients; teams)
settings, app, client = retrieval.settings, retrieval.app, retrieval.client
make_team, loaded = retrieval.make_team, retrieval.loaded


@pytest.fixture
async def lenient(app: FastAPI) -> AsyncIterator[httpx.AsyncClient]:
    """A client that gets the 500 an unhandled error becomes, instead of the error itself."""
    transport = httpx.ASGITransport(app=app, raise_app_exceptions=False)
    async with httpx.AsyncClient(transport=transport, base_url="http://test") as c:
        yield c


def _token(h: Headers) -> str:
    return h["Authorization"].removeprefix("Bearer ")


def _routes(app: FastAPI) -> list[tuple[str, str]]:
    """(method, path template) of every route: the OpenAPI document's and the pages'."""
    found = [
        (method.upper(), path)
        for path, operations in app.openapi()["paths"].items()
        for method in operations
    ]
    found += [(m, r.path) for r in ui.router.routes for m in getattr(r, "methods", ()) - {"HEAD"}]
    return found


# -- a. NUL in a name or a path parameter ----------------------------------------------------


async def test_a_nul_in_any_name_or_path_parameter_is_a_4xx(
    lenient: httpx.AsyncClient,
    loaded: Headers,
    small_logs: list[Path],
    app: FastAPI,
) -> None:
    """Postgres refuses NUL in text: every name reached the database, which answered 500."""
    bodies: dict[tuple[str, str], dict[str, Any]] = {
        ("PUT", "/weight-sets/{name}"): {"json": {"weights": [1] * 7}},
        ("POST", "/admin/teams/{team}/tokens"): {"json": {}},
        ("POST", "/case-bases/{name}/logs"): {
            "files": [("files", (small_logs[2].name, small_logs[2].read_bytes()))]
        },
    }
    lenient.cookies.set(COOKIE, _token(loaded))
    answers = {}
    for method, template in _routes(app):
        params = re.findall(r"{(\w+)}", template)
        if not params:
            continue
        path = template
        for p in params:
            path = path.replace(f"{{{p}}}", NUL.replace("\x00", "%00"))
        headers = ADMIN_HEADERS if template.startswith("/admin") else loaded
        r = await lenient.request(
            method, path, headers=headers, **bodies.get((method, template), {})
        )
        answers[method, template] = r.status_code
        if r.status_code == 422:  # refused for its path, not for a body the loop left out
            assert all(e["loc"][0] == "path" for e in r.json()["detail"]), (template, r.text)
    assert len(answers) >= 13  # every route with a path parameter was tried (13 as written)
    # names and free text in bodies and queries reach the database too
    more: list[tuple[str, str, dict[str, Any]]] = [
        ("POST", "/retrieve", {"json": {"case_base": NUL, "scene": SCENE}}),
        ("POST", "/retrieve", {"json": {"case_base": "k", "weights": NUL, "scene": SCENE}}),
        ("POST", "/retrieve/batch", {"json": {"case_base": NUL, "queries": [{"scene": SCENE}]}}),
        ("POST", "/case-bases", {"json": {"name": NUL}}),
        ("PUT", "/weight-sets/w", {"json": {"weights": [1] * 7, "job_id": NUL}}),
        ("GET", "/ui/case-bases/k", {"params": {"weights": NUL}}),
        ("POST", "/admin/teams", {"json": {"name": NUL}}),
        ("POST", "/admin/teams/alpha/tokens", {"json": {"label": NUL}}),
        # and names longer than their column, numbers beyond theirs
        ("POST", "/admin/teams", {"json": {"name": "t" * 100}}),
        ("DELETE", f"/admin/teams/alpha/tokens/{10**20}", {}),
    ]
    for method, path, kw in more:
        headers = ADMIN_HEADERS if path.startswith("/admin") else loaded
        r = await lenient.request(method, path, headers=headers, **kw)
        answers[method, f"{path} {kw}"] = r.status_code
    # an uploaded file's name is stored: NUL in it (sent raw: httpx would escape it), or one
    # longer than its column
    log = small_logs[2].read_bytes()
    for name in (b"a\x00b.lsf.gz", b"a" * 600 + b".lsf.gz"):
        body = (
            b'--B\r\nContent-Disposition: form-data; name="files"; filename="%s"\r\n'
            b"Content-Type: application/octet-stream\r\n\r\n%s\r\n--B--\r\n" % (name, log)
        )
        r = await lenient.post(
            "/case-bases/k/logs",
            headers={**loaded, "Content-Type": "multipart/form-data; boundary=B"},
            content=body,
        )
        answers["POST", f"/case-bases/k/logs {name[:12]!r}"] = r.status_code
    # a log's own names: a team name longer than the column that keeps it
    long_team = gzip.decompress(log).replace(b"(init TeamA", b"(init " + b"T" * 100)
    r = await lenient.post(
        "/case-bases/k/logs", headers=loaded, files=[("files", ("long.lsf", long_team))]
    )
    answers["POST", "/case-bases/k/logs with a 100-character team"] = r.status_code
    failed = {k: v for k, v in answers.items() if not 400 <= v < 500}
    assert not failed, "\n".join(f"{m} {p}: {s}" for (m, p), s in sorted(failed.items()))


# -- b. weight sets the pages must draw ------------------------------------------------------

# schema-valid PUT bodies that broke the pages: metrics whose keys the pages read, weights that
# overflow their sum
_PUT_BODIES: list[dict[str, Any]] = [
    {"weights": [1] * 7, "metrics": {"test": 0.5}},
    {"weights": [1] * 7, "metrics": {"provenance": 1.0}},
    {"weights": [1] * 7, "metrics": {"validation_fitness": 1e308, "test": -1e308}},
    {"weights": [1e308] * 7},
    {"weights": {"ball": 1.7e308, "goal": 1.7e308}},
    {"weights": [5e-324, 0, 0, 0, 0, 0, 0]},
    {"weights": [1] * 7, "metrics": {"<script>alert(1)</script>": 1.0}},
]

# what the store may hold however it got there (the trainer writes nested metrics)
_STORED: list[Any] = [
    {"test": {"accuracy": "<script>alert(1)</script>", "global_f": None}},
    {"test": {"accuracy": 0.5, "global_f": 0.5, "per_action": {"dash": 1}}},
    {"test": {"accuracy": 0.5, "global_f": 0.5, "per_action": [1, 2], "confusion": [[1]]}},
    {"test": {"accuracy": 1e308, "global_f": -1e308, "confusion": {"dash": {"turn": "x"}}}},
    {"test": [1, {"a": [2]}], "provenance": {"job_id": 7, "case_base": {"x": 1}}},
    {"provenance": {"job_id": "<b>x</b>", "case_base": "<i>y</i>"}},
    {"provenance": "abc", "validation_fitness": "high"},
    {"test": {"per_action": {"<script>": {"precision": 2, "recall": -1, "f1": 1e308}}}},
    [1, 2, 3],
]


async def test_b_any_schema_valid_weight_set_leaves_the_pages_working(
    lenient: httpx.AsyncClient,
    loaded: Headers,
    app: FastAPI,
) -> None:
    lenient.cookies.set(COOKIE, _token(loaded))
    for i, body in enumerate(_PUT_BODIES):
        r = await lenient.put(f"/weight-sets/p{i}", headers=loaded, json=body)
        assert r.status_code == 200, (body, r.text)
        assert (await lenient.get(f"/weight-sets/p{i}", headers=loaded)).status_code == 200
        page = await lenient.get(f"/ui/weight-sets/p{i}")
        assert page.status_code == 200, (body, page.text[:300])
        assert "<script>" not in page.text
    store: Store = app.state.store
    team = await store.team("alpha")
    for i, metrics in enumerate(_STORED):
        await store.put_weight_set(team.id, f"s{i}", (1, 0, 0, 0, 0, 0, 0), metrics=metrics)
        page = await lenient.get(f"/ui/weight-sets/s{i}")
        assert page.status_code == 200, (metrics, page.text[:300])
        assert "<script>" not in page.text and "<b>x</b>" not in page.text
    overview = await lenient.get("/ui/")
    assert overview.status_code == 200, overview.text[:300]
    assert "<script>" not in overview.text
    r = await lenient.post(
        "/retrieve", headers=loaded, json={"case_base": "k", "weights": "p3", "scene": SCENE}
    )
    assert r.status_code == 200, r.text  # weights that overflowed their sum still weigh


_KEYS = [
    "test",
    "provenance",
    "validation_fitness",
    "accuracy",
    "global_f",
    "per_action",
    "confusion",
    "precision",
    "recall",
    "f1",
    "support",
    "job_id",
    "case_base",
    "test_case_base",
    "dash",
    "turn",
    "<script>",
]
_json = st.recursive(
    st.none()
    | st.booleans()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.integers()
    | st.text(max_size=12)
    | st.just("<script>x</script>"),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(_KEYS) | st.text(max_size=6),
            inner,
            max_size=6,
        )
    ),
    max_leaves=30,
)


@hsettings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(metrics=_json)
def test_b_the_weight_set_pages_render_any_stored_metrics(metrics: Any) -> None:
    ws = WeightSetInfo("w", (1.0, 0, 0, 0, 0, 0, 0), "trainer", None, metrics, datetime.now(UTC))
    team = {"name": "alpha"}
    page = ui.TEMPLATES.get_template("weight_set.html").render(team=team, **ui.weight_set_page(ws))
    card = ui.TEMPLATES.get_template("overview.html").render(
        team=team, case_bases=[], jobs=[], weight_sets=[ui.weight_set_card(ws)]
    )
    for html in (page, card):
        assert "<script>" not in html


# -- c. a 500 is a proper response and the connection stays ----------------------------------


async def test_c_a_500_is_problem_json_and_the_connection_stays_usable(
    settings: Settings,
) -> None:
    """A real fault (the weight sets' table gone from under the service) on a real uvicorn
    server: Starlette re-raises after its 500, and uvicorn then dropped the connection."""
    app = create_app(settings)
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(app, host="127.0.0.1", port=port, log_level="critical", lifespan="on")
    )
    serving = asyncio.create_task(server.serve())
    engine = make_engine(settings.database_url)
    try:
        await until(lambda: server.started or serving.done(), message="uvicorn did not start")
        assert not serving.done()
        store: Store = app.state.store
        await store.create_team("alpha")
        token = await store.issue_token("alpha")
        headers = {"Authorization": f"Bearer {token}"}

        def local_port(r: httpx.Response) -> int | None:
            """The response's connection (its local port), None once the connection is closed."""
            sock = r.extensions["network_stream"].get_extra_info("socket")
            return None if sock.fileno() < 0 else int(sock.getsockname()[1])

        async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}", headers=headers) as http:
            before = await http.get("/healthz")
            assert before.status_code == 200
            ports = [local_port(before)]
            async with engine.begin() as conn:
                await conn.execute(text("ALTER TABLE weight_sets RENAME TO weight_sets_away"))
            try:
                failed = await http.get("/weight-sets")
                ports.append(local_port(failed))
            finally:
                async with engine.begin() as conn:
                    await conn.execute(text("ALTER TABLE weight_sets_away RENAME TO weight_sets"))
            assert failed.status_code == 500
            after = await http.get("/weight-sets")
            assert after.status_code == 200 and after.json() == []
            ports.append(local_port(after))
            assert ports == ports[:1] * 3  # one connection for the three
            assert failed.headers["content-type"] == "application/json"
            assert "weight_sets" not in failed.text  # the database's words stay in the log
            assert failed.json()["detail"]
            assert failed.headers["X-Content-Type-Options"] == "nosniff"
    finally:
        server.should_exit = True
        await serving
        await engine.dispose()


# -- d. the token out of the URL, login CSRF, security headers and CSP -----------------------


async def test_d_a_token_in_the_url_becomes_a_cookie_and_leaves_the_url(
    client: httpx.AsyncClient,
    loaded: Headers,
    app: FastAPI,
) -> None:
    token = _token(loaded)
    r = await client.get("/ui/case-bases/k", params={"case": 3, "token": token, "k": 1})
    assert r.status_code == 303
    assert r.headers["location"] == "/ui/case-bases/k?case=3&k=1"
    cookie = r.headers["set-cookie"]
    assert cookie.startswith(f"{COOKIE}={token};")
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie and "Path=/ui" in cookie
    assert "Secure" not in cookie  # plain http: a Secure cookie would never come back
    assert (await client.get(r.headers["location"])).status_code == 200  # the cookie does
    # over TLS the cookie is Secure
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="https://test") as tls:
        r = await tls.get("/ui/", params={"token": token})
        assert r.status_code == 303 and r.headers["location"] == "/ui/"
        assert "Secure" in r.headers["set-cookie"]
        r = await tls.get("/ui/login")
        assert "Secure" in r.headers["set-cookie"]  # the login form's CSRF cookie too
    # a link on another site cannot sign a browser in (login CSRF by link)
    client.cookies.clear()
    r = await client.get("/ui/", params={"token": token}, headers={"Sec-Fetch-Site": "cross-site"})
    assert r.status_code == 303 and "set-cookie" not in r.headers
    assert r.headers["location"] == "/ui/"


async def test_d_the_login_form_refuses_cross_site_posts(
    client: httpx.AsyncClient,
    loaded: Headers,
) -> None:
    token = _token(loaded)
    # what another site can send: the form's fields, never our SameSite cookie
    r = await client.post("/ui/login", data={"token": token, "next": "/ui/"})
    assert r.status_code == 403 and COOKIE not in r.headers.get("set-cookie", "")
    r = await client.post(
        "/ui/login",
        data={"token": token, "csrf": "guessed"},
        headers={"Origin": "https://evil.example"},
    )
    assert r.status_code == 403 and COOKIE not in r.headers.get("set-cookie", "")
    # our own form: its CSRF field matches its cookie
    form = await client.get("/ui/login")
    csrf = re.search(r'name="csrf" value="([^"]+)"', form.text)
    assert csrf is not None and client.cookies.get(CSRF_COOKIE) == csrf.group(1)
    r = await client.post(
        "/ui/login",
        data={"token": token, "next": "/ui/", "csrf": csrf.group(1)},
        headers={"Origin": "https://evil.example"},
    )
    assert r.status_code == 403  # the right field, from the wrong origin
    for origin in ({}, {"Origin": "http://test"}, {"Origin": "null"}):  # null: no-referrer
        r = await client.post(
            "/ui/login",
            data={"token": token, "next": "/ui/", "csrf": csrf.group(1)},
            headers=origin,
        )
        assert r.status_code == 303 and r.headers["location"] == "/ui/", (origin, r.text)
        assert "SameSite=strict" in r.headers["set-cookie"]


_HEADERS = {
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "X-Content-Type-Options": "nosniff",
}


async def test_d_every_response_has_the_security_headers_and_pages_a_strict_csp(
    client: httpx.AsyncClient,
    loaded: Headers,
) -> None:
    client.cookies.set(COOKIE, _token(loaded))
    answers = [
        await client.get("/ui/"),
        await client.get("/ui/case-bases/k"),
        await client.get("/ui/login"),
        await client.get("/ui/static/ui.css"),
        await client.get("/case-bases", headers=loaded),
        await client.get("/case-bases"),  # 401
        await client.get("/nowhere"),  # 404
        await client.post("/retrieve", headers=loaded, content=b"x" * 100_000),  # 413
        await client.get("/healthz"),
        await client.get("/docs"),
    ]
    for r in answers:
        for name, value in _HEADERS.items():
            assert r.headers.get(name) == value, (r.url, name)
        csp = r.headers["Content-Security-Policy"]
        assert "frame-ancestors 'none'" in csp, r.url
        if r.url.path.startswith("/ui"):
            assert "unsafe-inline" not in csp and "script-src 'self'" in csp
    # the pages keep to it: no inline script, style element or style attribute
    for template in TEMPLATES.glob("*.html"):
        html = template.read_text()
        assert not re.search(r"<script(?![^>]*\bsrc=)", html), template.name
        assert "<style" not in html and "style=" not in html, template.name


# -- e. upload errors name the uploaded file -------------------------------------------------


async def test_e_upload_errors_name_the_uploaded_file_not_a_server_path(
    client: httpx.AsyncClient,
    loaded: Headers,
    small_logs: list[Path],
    tmp_path: Path,
) -> None:
    junk = tmp_path / "junk.lsf"
    junk.write_bytes(b"(garbage\n(see 1 ((b) 1 2)\n")
    not_gzip = tmp_path / "plain.lsf.gz"
    not_gzip.write_bytes(b"hello")
    for bad in (junk, not_gzip):
        r = await upload(client, loaded, "k", [bad])
        assert r.status_code == 422
        assert bad.name in r.text
        assert tempfile.gettempdir() not in r.text and "understudy-upload" not in r.text
    # an importable log with a malformed line: its errors are kept with the import
    lines = small_logs[2].read_bytes()
    body = gzip.decompress(lines) + b"(see 99 ((b) 1\n"
    part = tmp_path / "part.lsf"
    part.write_bytes(body)
    r = await upload(client, loaded, "k", [part])
    assert r.status_code == 200, r.text
    assert r.json()["files"][0]["errors"], r.text
    shown = (await client.get("/case-bases/k", headers=loaded)).text
    for text_ in (r.text, shown):
        assert "part.lsf, line" in text_
        assert tempfile.gettempdir() not in text_ and "understudy-upload" not in text_


# -- f. tokens expire and can be revoked -----------------------------------------------------


async def test_f_revoked_and_expired_tokens_are_refused_by_api_and_pages(
    client: httpx.AsyncClient,
    make_team: MakeTeam,
    app: FastAPI,
) -> None:
    await make_team("alpha")
    later = datetime.now(UTC) + timedelta(days=1)
    r = await client.post(
        "/admin/teams/alpha/tokens",
        headers=ADMIN_HEADERS,
        json={"label": "ci", "expires_at": later.isoformat()},
    )
    assert r.status_code == 201, r.text
    issued = r.json()
    assert datetime.fromisoformat(issued["expires_at"]) == later
    h = {"Authorization": f"Bearer {issued['token']}"}
    assert (await client.get("/case-bases", headers=h)).status_code == 200
    client.cookies.set(COOKIE, issued["token"])
    assert (await client.get("/ui/")).status_code == 200
    listed = (await client.get("/admin/teams/alpha/tokens", headers=ADMIN_HEADERS)).json()
    mine = next(t for t in listed if t["id"] == issued["id"])
    assert mine["label"] == "ci" and mine["revoked_at"] is None and "token" not in mine
    r = await client.delete(f"/admin/teams/alpha/tokens/{issued['id']}", headers=ADMIN_HEADERS)
    assert r.status_code == 204
    r = await client.get("/case-bases", headers=h)
    assert r.status_code == 401 and "revoked or expired" in r.text
    r = await client.get("/ui/")
    assert r.status_code == 401 and "Sign in" in r.text  # the cookie alone no longer signs in
    r = await client.delete("/admin/teams/alpha/tokens/999999", headers=ADMIN_HEADERS)
    assert r.status_code == 404
    await make_team("beta")  # a token is revoked through its own team only
    other = (await client.post("/admin/teams/beta/tokens", headers=ADMIN_HEADERS, json={})).json()
    r = await client.delete(f"/admin/teams/alpha/tokens/{other['id']}", headers=ADMIN_HEADERS)
    assert r.status_code == 404
    # an expiry in the past is refused; a token past its expiry is refused
    past = datetime.now(UTC) - timedelta(seconds=1)
    r = await client.post(
        "/admin/teams/alpha/tokens", headers=ADMIN_HEADERS, json={"expires_at": past.isoformat()}
    )
    assert r.status_code == 422 and "future" in r.text
    store: Store = app.state.store
    expired = await store.new_token("alpha", "old", expires_at=past)
    assert await store.team_for_token(expired.token) is None  # the trainer asks this too
    r = await client.get("/case-bases", headers={"Authorization": f"Bearer {expired.token}"})
    assert r.status_code == 401
    client.cookies.set(COOKIE, expired.token)
    assert (await client.get("/ui/")).status_code == 401


def test_f_the_cli_issues_expiring_tokens_lists_and_revokes_them(database_url: str) -> None:
    runner = CliRunner()
    db = ["--database-url", database_url]
    assert runner.invoke(cli, ["team", "create", "red", *db]).exit_code == 0
    r = runner.invoke(cli, ["team", "token", "red", "--expires-in", "2h", "--label", "ci", *db])
    assert r.exit_code == 0, r.output
    token = r.stdout.strip()
    assert token.startswith("us_")
    r = runner.invoke(cli, ["team", "tokens", "red", "--json", *db])
    assert r.exit_code == 0, r.output
    (row,) = json.loads(r.stdout)
    expires = datetime.fromisoformat(row["expires_at"])
    assert timedelta(hours=1.9) < expires - datetime.now(UTC) < timedelta(hours=2.1)
    assert row["label"] == "ci" and row["revoked_at"] is None
    r = runner.invoke(cli, ["team", "token", "red", "--expires-in", "soon", *db])
    assert r.exit_code != 0 and "--expires-in" in r.output
    r = runner.invoke(cli, ["team", "revoke", "red", str(row["id"]), *db])
    assert r.exit_code == 0, r.output

    async def owner() -> object:
        store = Store.from_url(database_url)
        try:
            return await store.team_for_token(token)
        finally:
            await store.close()

    assert asyncio.run(owner()) is None
    r = runner.invoke(cli, ["team", "revoke", "red", "999999", *db])
    assert r.exit_code == 1 and "999999" in r.output
