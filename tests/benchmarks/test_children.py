"""A benchmark killed in its midst leaves no process behind: the retrieval service and the
pitch it started die with it (the kernel's parent-death signal, `start_bound`)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from services.processes import child_pids, stop
from tests.services.agent_proxy.test_puppet import alive
from tests.waiting import until_sync

BENCH = """
import sys, time
from pathlib import Path
from services.processes import running_server
from understudy.benchmarks.servers import PitchServer

folder = Path(sys.argv[1])
with running_server(f"sqlite+aiosqlite:///{folder}/bench.db", "admin"), PitchServer(
    folder, "match", cycles=100, players=2
):
    print("up", flush=True)
    time.sleep(3600)
"""


def test_no_server_outlives_a_killed_bench(tmp_path: Path) -> None:
    script = tmp_path / "bench.py"
    script.write_text(BENCH)
    with subprocess.Popen(
        [sys.executable, str(script), str(tmp_path)],
        cwd=Path(__file__).resolve().parents[2],
        stdout=subprocess.PIPE,
        text=True,
    ) as bench:
        try:
            assert bench.stdout is not None and bench.stdout.readline() == "up\n"
            servers = child_pids(bench.pid)
            assert len(servers) == 2 and all(alive(p) for p in servers)  # service and pitch
            bench.send_signal(signal.SIGTERM)  # Python's default: no finally runs
            bench.wait(30)
            until_sync(lambda: not any(alive(p) for p in servers), timeout=30)
        finally:
            stop(bench)
