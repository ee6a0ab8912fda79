"""What hostile logs cost the retrieval service: a gzip bomb and a flood of tiny lines.

A real `understudy serve retrieval` process on a free port and an empty SQLite case base. Its
resident memory is read from /proc every few milliseconds while it receives, in turn: a log
that inflates to `inflated_mib` MiB on one line, and one of `tiny_lines` tiny lines, each a
megabyte or so of gzip. Reported: the refusal (status and message), the peak memory above the
idle service, the memory it still holds after, the service's CPU time on each, and that the
case base is untouched. The reference is a real-shaped log of the same size on disk uploaded in
the same run.
"""

from __future__ import annotations

import tempfile
import threading
import time
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from services.processes import cpu_seconds, rss_bytes, running_server

__all__ = ["gzip_of", "run_bomb"]

MiB = 1 << 20
_ADMIN = "bench-bomb-admin"


def gzip_of(path: Path, chunk: bytes, repeat: int, *, head: bytes = b"") -> Path:
    """Write a gzip of `head` then `chunk` × `repeat`, streamed: the bomb never sits in memory."""
    z = zlib.compressobj(9, zlib.DEFLATED, 31)  # 31: gzip's header and trailer
    with open(path, "wb") as f:
        f.write(z.compress(head))
        for _ in range(repeat):
            f.write(z.compress(chunk))
        f.write(z.flush())
    return path


def _real_shaped(path: Path, sees: int) -> Path:
    """A small valid player log: an init exchange, then sees each answered by a dash."""
    lines = [b"(init Bench (version 9))", b"(init l 1 before_kick_off)"]
    for t in range(sees):
        lines.append(f"(see {t} ((b) {10 + t % 7} {t % 30 - 15}) ((g r) 40 5))".encode())
        lines.append(f"(dash {50 + t % 50})".encode())
    return gzip_of(path, b"\n".join(lines) + b"\n", 1)


def _rss(pid: int) -> int:
    rss = rss_bytes(pid)
    if rss is None:
        raise RuntimeError(f"the service (process {pid}) is gone")
    return rss


class _Peak:
    """Polls a process's resident memory in a thread, keeping the highest seen."""

    def __init__(self, pid: int, every_s: float = 0.002) -> None:
        self.pid = pid
        self.every_s = every_s
        self.peak = _rss(pid)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            now = rss_bytes(self.pid)
            if now is None:
                return
            self.peak = max(self.peak, now)
            self._stop.wait(self.every_s)

    @contextmanager
    def watching(self) -> Iterator[_Peak]:
        self._thread.start()
        try:
            yield self
        finally:
            self._stop.set()
            self._thread.join()


def _upload(
    client: httpx.Client, pid: int, headers: dict[str, str], path: Path, idle: int
) -> dict[str, Any]:
    cpu0 = cpu_seconds(pid) or 0.0
    t = time.perf_counter()
    with _Peak(pid).watching() as peak, path.open("rb") as f:
        r = client.post(
            "/case-bases/k/logs",
            files=[("files", (path.name, f, "application/octet-stream"))],
            headers=headers,
        )
    body = r.json()
    return {
        "file": path.name,
        "file_bytes": path.stat().st_size,
        "status": r.status_code,
        "detail": body.get("detail") if isinstance(body, dict) else None,
        "seconds": round(time.perf_counter() - t, 3),
        "server_cpu_s": round((cpu_seconds(pid) or 0.0) - cpu0, 3),
        "peak_rss_above_idle_mib": round((peak.peak - idle) / MiB, 1),
        "rss_after_above_idle_mib": round((_rss(pid) - idle) / MiB, 1),
    }


def run_bomb(
    *, inflated_mib: int = 1024, tiny_lines: int = 5_000_000, reference_sees: int = 4000
) -> dict[str, Any]:
    """The service's cost of each hostile upload beside a real-shaped one (see the module)."""
    with tempfile.TemporaryDirectory(prefix="understudy-bomb-") as tmp:
        folder = Path(tmp)
        bomb = gzip_of(
            folder / "bomb.lsf.gz", b"(" * MiB, inflated_mib, head=b"(init Bomb (version 9))\n"
        )
        lines = gzip_of(folder / "lines.lsf.gz", b"(x)\n" * 10_000, max(1, tiny_lines // 10_000))
        reference = _real_shaped(folder / "reference.lsf.gz", reference_sees)
        pids: list[int] = []
        url = f"sqlite+aiosqlite:///{folder / 'bomb.db'}"
        with (
            running_server(url, _ADMIN, on_start=pids.append) as base,
            httpx.Client(base_url=base, timeout=600) as client,
        ):
            admin = {"Authorization": f"Bearer {_ADMIN}"}
            client.post("/admin/teams", json={"name": "bomb"}, headers=admin).raise_for_status()
            r = client.post("/admin/teams/bomb/tokens", json={}, headers=admin)
            r.raise_for_status()
            h = {"Authorization": f"Bearer {r.json()['token']}"}
            client.post("/case-bases", json={"name": "k"}, headers=h).raise_for_status()
            pid = pids[0]
            idle = _rss(pid)
            out: dict[str, Any] = {"idle_rss_mib": round(idle / MiB, 1)}
            out["bomb"] = _upload(client, pid, h, bomb, idle)
            out["bomb"]["inflated_mib"] = inflated_mib
            out["tiny_lines"] = _upload(client, pid, h, lines, idle)
            out["tiny_lines"]["lines"] = max(1, tiny_lines // 10_000) * 10_000
            after = client.get("/case-bases/k", headers=h).json()
            out["untouched"] = after["cases"] == 0 and not after["imports"]
            out["reference"] = _upload(client, pid, h, reference, idle)
        return out
