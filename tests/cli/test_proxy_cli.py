"""`proxy play --puppet/--aggregate` refuse what cannot work, before anything starts."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

PLAY = ["proxy", "play", "--team", "T", "--case-base", "x", "--server", "127.0.0.1:9"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "understudy.cli.main", *PLAY, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_a_puppet_command_must_name_its_port() -> None:
    r = _run("--puppet", "understudy agent krislet --server {host}:6000")
    assert r.returncode != 0 and "{port}" in r.stderr
    r = _run("--puppet", "agent --server {host}:{port} --name {nickname}")
    assert r.returncode != 0 and "{port}" in r.stderr


def test_aggregate_needs_a_puppet() -> None:
    r = _run("--aggregate", "agg/")
    assert r.returncode != 0 and "--puppet" in r.stderr
