"""The trainer from the command line: `serve trainer` with a worker, `jobs ...` against it, and
`train` locally."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from services.processes import free_port, stop
from tests.commands import understudy as _cli
from tests.conftest import FIXTURES, ROOT
from understudy.evaluate.offline import load_cases


@pytest.mark.slow  # a server, a worker process and several CLI processes
def test_serve_trainer_and_jobs_commands(tmp_path: Path, small_logs: list[Path]) -> None:
    db = f"sqlite+aiosqlite:///{tmp_path / 'u.db'}"
    p = _cli("import", "--case-base", "k", "--team", "alpha", "--database-url", db,
             *map(str, small_logs[:2]))  # fmt: skip
    assert p.returncode == 0, p.stderr
    p = _cli("team", "token", "alpha", "--database-url", db)
    assert p.returncode == 0, p.stderr
    token = p.stdout.strip().split()[-1]
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    server = subprocess.Popen(
        [sys.executable, "-m", "understudy.cli.main", "serve", "trainer", "--port", str(port),
         "--workers", "1", "--database-url", db],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    env = {"UNDERSTUDY_TRAINER_URL": url, "UNDERSTUDY_TOKEN": token}
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline and server.poll() is None, "server did not start"
            time.sleep(0.1)
        p = _cli("jobs", "submit", "k", "--weight-set", "cli", "--base", "40", "--validation",
                 "60", "--test-size", "50", "--ga", '{"population": 6, "generations": 4}',
                 env=env)  # fmt: skip
        assert p.returncode == 0, p.stderr
        job_id = p.stdout.strip()
        deadline = time.monotonic() + 120
        auth = {"Authorization": f"Bearer {token}"}
        while httpx.get(f"{url}/jobs/{job_id}", headers=auth).json()["status"] in (
            "queued",
            "running",
        ):
            assert time.monotonic() < deadline
            time.sleep(0.2)
        p = _cli("jobs", "show", job_id, env=env)
        assert p.returncode == 0, p.stderr
        job = json.loads(p.stdout)
        assert job["status"] == "succeeded", job
        p = _cli("jobs", "list", "--json", env=env)
        assert [j["id"] for j in json.loads(p.stdout)] == [job_id]
        p = _cli("jobs", "cancel", job_id, env=env)
        assert p.returncode == 1 and "already succeeded" in p.stderr
        p = _cli("jobs", "submit", "nope", "--weight-set", "x", env=env)
        assert p.returncode == 1 and "no case base" in p.stderr
    finally:
        stop(server)
        if server.stderr is not None:
            server.stderr.close()


def test_train_locally() -> None:
    log = FIXTURES / "pitch-match" / "TeamB_3.lsf.gz"
    n = len(load_cases([log])[0])
    p = _cli("train", "--train", str(log), "--base", "40", "--validation", "60", "--test-size",
             "50", "--population", "6", "--generations", "3", "--json")  # fmt: skip
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    assert j["generations"] == 3 and set(j["test_metrics"]) == {"equal", "learned"}
    p = _cli("train", "--train", str(log), "--base", "300", "--population", "6")
    assert p.returncode == 2 and f"more than the {n} training cases" in p.stderr
