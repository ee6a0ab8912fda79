"""The command line as a test runs it: `python -m understudy.cli.main ...` from the repository."""

from __future__ import annotations

import os
import subprocess
import sys

from tests.conftest import ROOT

__all__ = ["start_understudy", "understudy"]


def understudy(
    *args: str, env: dict[str, str] | None = None, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """Run `understudy ARGS...` to the end; its exit status and output (text)."""
    return subprocess.run(
        [sys.executable, "-m", "understudy.cli.main", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        env={**os.environ, **(env or {})},
    )


def start_understudy(*args: str) -> subprocess.Popen[str]:
    """Start `understudy ARGS...` with its output on pipes, unbuffered (read it as it comes)."""
    return subprocess.Popen(
        [sys.executable, "-m", "understudy.cli.main", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
