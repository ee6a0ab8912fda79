"""`understudy import --jobs 2` killed in the middle of its transaction leaves nothing behind:
no parse worker lives on (they once survived with ppid 1, holding the import's Postgres
connection "idle in transaction"), so the case base's lock goes with the import and the next
import runs at once."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from services.processes import child_pids
from tests.commands import start_understudy
from tests.processes import running, until_gone
from tests.waiting import until_sync


def _import(url: str, logs: list[Path]) -> subprocess.Popen[str]:
    args = ["import", *map(str, logs), "--case-base", "k", "--jobs", "2"]
    return start_understudy(*args, "--database-url", url)


def test_a_killed_import_leaves_no_worker_and_no_lock(
    database_url: str, tmp_path: Path, small_logs: list[Path]
) -> None:
    # a FIFO that nobody writes: its parse blocks, so the import is caught inside its
    # transaction, after the files before it were inserted, however fast the machine
    stuck = tmp_path / "stuck.lsf"
    os.mkfifo(stuck)
    logs = [shutil.copy(p, tmp_path / p.name) for p in small_logs]
    proc = _import(database_url, [*map(Path, logs), stuck])
    workers: list[int] = []
    try:
        assert proc.stdout is not None
        imported = [proc.stdout.readline() for _ in small_logs]
        assert all(line.startswith("imported ") for line in imported), imported
        until_sync(lambda: len(child_pids(proc.pid)) >= 2, message="no parse workers")
        workers += [p for p in child_pids(proc.pid) if running(p)]
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        until_gone(workers, f"parse workers {workers} outlived the killed import", timeout=10)
    finally:
        proc.kill()
        proc.wait()
        # not communicate(): a surviving worker would hold the pipes open
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
        for pid in workers:  # on failure, what survived goes now
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    again = _import(database_url, [Path(p) for p in logs])
    try:
        out, err = again.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        again.kill()
        again.communicate()
        pytest.fail("the next import is blocked: the killed import's lock is still held")
    assert again.returncode == 0, err
    assert f"from {len(logs)} files" in out, out
