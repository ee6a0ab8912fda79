"""Issue 16's check: schemathesis over both services with all its checks finds nothing.

Each service runs as it is deployed (`understudy serve ...` on a free port, one per module,
sharing one SQLite database) with a team whose case base holds real-shaped logs. Every
operation of each OpenAPI document gets the document's examples, requests at the edges of each
schema (and past them, and methods the path lacks), a few random ones, then chains of calls
along the documents' links; every response is checked with every check schemathesis has (5xx,
status codes, headers, content types, response schemas, schema-valid requests accepted and
invalid ones refused, Allow on 405, auth that is not ignored, resources that exist once
created ...). What schemathesis is told beyond the documents, and why, is in
`schemathesis.toml` beside this file; the CLI runs with it too (its header says how).

Beside them, each defect those runs found, reproduced in process: times from SQLite served
without their offset, a 405 naming only some of its path's methods, a 400 no operation
documented, and lax validation that let `0` pass for a boolean and `false` for a number.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
import schemathesis
from pydantic import ValidationError
from schemathesis.config import SchemathesisConfig
from schemathesis.engine import events, from_schema

from services.processes import running_server
from services.trainer import Settings as TrainerSettings
from services.trainer import create_app as create_trainer
from services.trainer.app import JobRequest
from tests.security.test_trainer import served as served_trainer
from tests.services.asgi import asgi_client, started
from tests.services.retrieval import conftest as retrieval_conftest
from tests.services.retrieval import test_served
from tests.services.retrieval.conftest import Headers

CONFIG = Path(__file__).with_name("schemathesis.toml")
CASE_BASE = "krislet"  # the name the documents' examples use, so that they reach real data


@dataclass(frozen=True)
class Served:
    retrieval: str
    trainer: str
    token: str


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory, small_logs: list[Path]) -> Iterator[Served]:
    """Both services on one new SQLite database: team `alpha` (its token), case base
    `krislet` holding three small real logs, its index built, and weight set `paper`."""
    database = f"sqlite+aiosqlite:///{tmp_path_factory.mktemp('schemathesis') / 'st.db'}"
    # refusals (413, 429) answered at once: schemathesis sends many, each would wait a second
    fast = {"UNDERSTUDY_REFUSAL_DELAY_S": "0"}
    with running_server(database, test_served.ADMIN, env=fast) as retrieval:
        token = test_served._team_with_case_base(retrieval, "alpha", CASE_BASE, *small_logs)
        team = {"Authorization": f"Bearer {token}"}
        weights = {"weights": [0.4, 0.18, 0.0, 0.05, 0.37, 0.0, 0.0]}
        r = httpx.put(retrieval + "/weight-sets/paper", json=weights, headers=team)
        assert r.status_code == 200, r.text
        see = {"case_base": CASE_BASE, "see": "(see 1 ((b) 5 3))"}
        r = httpx.post(retrieval + "/retrieve", json=see, headers=team, timeout=120)
        assert r.status_code == 200, r.text  # the index is built before schemathesis asks
        # no workers: a job schemathesis submits waits, it does not take a core
        with served_trainer(database, workers=0) as (trainer, _):
            yield Served(retrieval, trainer, token)


def _failures(url: str, served: Served) -> tuple[int, list[str]]:
    """`schemathesis run URL/openapi.json` with our config (every check, as by default), a
    fixed seed and few random examples per operation (the coverage phase, each schema's edges,
    is not bounded by them and is the bulk), run by schemathesis' own engine, the CLI's: how
    many requests it sent, and a line for each failure or error. (Its pytest plugin cannot load
    a schema from a fixture under pytest 9, and would leave out the calls along the links.)"""
    with pytest.MonkeyPatch.context() as env:  # the config file's ${...}, read as it loads
        env.setenv("UNDERSTUDY_TEAM_TOKEN", served.token)
        env.setenv("UNDERSTUDY_ADMIN_TOKEN", test_served.ADMIN)
        config = SchemathesisConfig.from_path(CONFIG)
    config.update(seed=16, max_failures=None)
    project = config.projects.override
    project.generation.update(max_examples=4, database="none")
    schema = schemathesis.openapi.from_url(url + "/openapi.json", config=config)
    sent, found = 0, []
    for event in from_schema(schema).execute():
        if isinstance(event, events.ScenarioFinished):
            sent += len(event.recorder.interactions)
            for checks in event.recorder.checks.values():
                for check in checks:
                    if check.failure_info is not None:
                        failure = check.failure_info.failure
                        found.append(
                            f"{failure.code} {failure.title} ({check.name}): {failure.operation}"
                            f"\n{failure.message}\n{check.failure_info.code_sample}"
                        )
        elif isinstance(event, events.NonFatalError):
            found.append(f"error in {event.label}: {event.info.message}")
        elif isinstance(event, events.FatalError):
            raise event.exception
        elif isinstance(event, events.EngineFinished):
            found += [f"{f.code} {f.title}: {f.operation}\n{f.message}" for f in event.failures]
    return sent, found


@pytest.mark.slow  # both services served; a thousand or so requests
@pytest.mark.parametrize("service", ["retrieval", "trainer"])
def test_schemathesis_finds_nothing(served: Served, service: str) -> None:
    sent, failures = _failures(getattr(served, service), served)
    assert sent > 200  # it reached the service (~1,800 requests to the retrieval, ~370 trainer)
    assert not failures, "\n\n".join(sorted(set(failures)))


# --- each defect the runs found, in process, on SQLite and Postgres ---------------------------

loaded = retrieval_conftest.loaded  # the retrieval tests' fixture: team alpha, case base k


@pytest.fixture
async def trainer_client(database_url: str) -> AsyncIterator[httpx.AsyncClient]:
    app = create_trainer(TrainerSettings(database_url=database_url))
    async with started(app), asgi_client(app) as c:
        yield c


def _times(value: object) -> list[str]:
    """Every `..._at` string in a JSON answer."""
    if isinstance(value, list):
        return [t for v in value for t in _times(v)]
    if isinstance(value, dict):
        return [
            t
            for k, v in value.items()
            for t in ([v] if k.endswith("_at") and isinstance(v, str) else _times(v))
        ]
    return []


async def test_times_are_served_with_their_offset(
    client: httpx.AsyncClient, loaded: Headers
) -> None:
    """SQLite hands back the UTC it stored without an offset: every time was served as a naive
    `2026-12-18T16:38:42.688036`, which is no `format: date-time` (RFC 3339 needs the offset)."""
    admin = {"Authorization": f"Bearer {retrieval_conftest.ADMIN}"}
    r = await client.put("/weight-sets/w", json={"weights": [1] * 7}, headers=loaded)
    assert r.status_code == 200, r.text
    answers = [
        r.json(),
        (await client.get("/case-bases", headers=loaded)).json(),
        (await client.get("/case-bases/k", headers=loaded)).json(),
        (await client.get("/weight-sets", headers=loaded)).json(),
        (await client.get("/admin/teams/alpha/tokens", headers=admin)).json(),
    ]
    times = _times(answers)
    assert len(times) >= 7
    for t in times:
        assert datetime.fromisoformat(t).utcoffset() == timedelta(0), t


async def test_a_405_names_every_method_of_its_path(
    client: httpx.AsyncClient, trainer_client: httpx.AsyncClient
) -> None:
    """Starlette's 405 named the methods of the first route whose path matched: `Allow: POST`
    for /case-bases, which has a GET too."""
    for c, path, allow in [
        (client, "/case-bases", "GET, POST"),
        (client, "/case-bases/k", "DELETE, GET"),
        (client, "/weight-sets/w", "DELETE, GET, PUT"),
        (client, "/admin/teams", "GET, POST"),
        (trainer_client, "/jobs", "GET, POST"),
        (trainer_client, "/jobs/" + "0" * 32, "DELETE, GET"),
    ]:
        r = await c.request("PATCH", path)
        assert r.status_code == 405 and r.headers["allow"] == allow, (path, r.headers)


async def test_an_unreadable_body_is_a_documented_400(
    client: httpx.AsyncClient, loaded: Headers, trainer_client: httpx.AsyncClient
) -> None:
    """Bytes that are no JSON text (not UTF-8, -16 or -32) are FastAPI's 400, which no
    operation documented."""
    unreadable = {"Content-Type": "application/json"}
    r = await client.post("/case-bases", content=b"\xa1A", headers={**loaded, **unreadable})
    assert r.status_code == 400, r.text
    for c in (client, trainer_client):
        paths = (await c.get("/openapi.json")).json()["paths"]
        with_body = [op for ops in paths.values() for op in ops.values() if "requestBody" in op]
        assert with_body and all("400" in op["responses"] for op in with_body)


SCENE_BALL = {"type": "ball", "name": "b", "distance": 3, "direction": 10}


@pytest.mark.parametrize(
    ("path", "body", "where"),
    [
        ("/retrieve", {"scene": {"objects": [{**SCENE_BALL, "close": 0}]}}, "close"),
        ("/retrieve", {"scene": {"objects": [SCENE_BALL], "time": True}}, "time"),
        ("/retrieve", {"scene": {"objects": [SCENE_BALL]}, "k": "5"}, "k"),
        ("/retrieve", {"scene": {"objects": [SCENE_BALL]}, "weights": [True] * 7}, "weights"),
        ("/weight-sets/w", {"weights": [1] * 7, "metrics": {"x": False}}, "metrics"),
    ],
)
async def test_values_of_another_type_are_refused(
    client: httpx.AsyncClient, loaded: Headers, path: str, body: dict[str, Any], where: str
) -> None:
    """pydantic's lax mode, in which FastAPI reads a body, took `0` for a boolean, `false` for
    a number and `"5"` for an integer: values the schema refuses."""
    if path == "/retrieve":
        body = {"case_base": "k", **body}
    method = client.post if path == "/retrieve" else client.put
    r = await method(path, json=body, headers=loaded)
    assert r.status_code == 422 and where in r.text, r.text


async def test_integral_numbers_are_integers(client: httpx.AsyncClient, loaded: Headers) -> None:
    """...while an integer written `9.0` is one, for JSON Schema as for these services."""
    scene = {"objects": [{**SCENE_BALL, "type": "teammate", "name": "p", "unum": 9.0}]}
    r = await client.post(
        "/retrieve", json={"case_base": "k", "scene": scene, "k": 2.0}, headers=loaded
    )
    assert r.status_code == 200 and len(r.json()["neighbours"]) == 2, r.text
    job = {"case_base": "k", "weight_set": "w"}
    assert JobRequest.model_validate({**job, "seed": 3.0, "ga": {"k": 5.0}}).seed == 3
    for wrong in ({"seed": 1.5}, {"seed": True}, {"split": {"base": "40"}}, {"ga": {"k": False}}):
        with pytest.raises(ValidationError):
            JobRequest.model_validate({**job, **wrong})
