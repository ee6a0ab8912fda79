"""An import killed half-way leaves the case base exactly as it was; the CLI end to end."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.commands import start_understudy as _cli
from tests.conftest import ROOT
from understudy.cli.main import app
from understudy.store.repository import Store


async def _state(url: str) -> tuple[int, int, int]:
    store = Store.from_url(url)
    try:
        team = await store.team("local")
        d = await store.case_base_detail(team.id, "k")
        return d.case_base.version, d.case_base.cases, len(d.imports)
    finally:
        await store.close()


@pytest.mark.slow  # two CLI processes per database
def test_killed_import_changes_nothing(
    database_url: str, small_logs: list[Path], pitch_logs: list[Path]
) -> None:
    first = subprocess.run(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "import",
            str(small_logs[0]),
            "--case-base",
            "k",
            "--database-url",
            database_url,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert first.returncode == 0, first.stderr
    before = asyncio.run(_state(database_url))
    assert before[0] == 1 and before[1] > 0
    # a small file first (its line comes quickly), then whole logs that take a while to parse
    logs = [small_logs[1], *pitch_logs[3:]]
    proc = _cli(
        "import", *map(str, logs), "--case-base", "k", "--jobs", "1", "--database-url", database_url
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()  # the first file is in the open transaction, not committed
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    proc.stdout.close()
    assert proc.stderr is not None
    err = proc.stderr.read()
    proc.stderr.close()
    assert line.startswith("imported "), line + err
    assert asyncio.run(_state(database_url)) == before


def test_cli_team_and_case_base_commands(database_url: str, small_logs: list[Path]) -> None:
    runner = CliRunner()
    db = ["--database-url", database_url]
    assert runner.invoke(app, ["team", "create", "red", *db]).exit_code == 0
    r = runner.invoke(app, ["team", "create", "red", *db])
    assert r.exit_code == 1 and "already exists" in r.output
    r = runner.invoke(app, ["team", "token", "red", *db])
    assert r.exit_code == 0 and r.output.startswith("us_")
    r = runner.invoke(
        app, ["import", *map(str, small_logs[:2]), "--case-base", "k", "--team", "red", *db]
    )
    assert r.exit_code == 0, r.output
    assert "committed" in r.output
    r = runner.invoke(app, ["import", str(small_logs[0]), "--case-base", "k", "--team", "red", *db])
    assert "skipped" in r.output
    r = runner.invoke(app, ["casebase", "list", "--team", "red", "--json", *db])
    [row] = json.loads(r.output)
    assert row["name"] == "k" and row["version"] == 1
    shown = json.loads(runner.invoke(app, ["casebase", "show", "k", "--team", "red", *db]).output)
    assert sum(shown["kinds"].values()) == shown["cases"] == row["cases"]
    assert runner.invoke(app, ["casebase", "delete", "k", "--team", "red", *db]).exit_code == 0
    r = runner.invoke(app, ["casebase", "show", "k", "--team", "red", *db])
    assert r.exit_code == 1 and "no case base" in r.output
