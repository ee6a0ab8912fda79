"""Our child processes: a free local port for one, the retrieval service started as one, a
process's children, and stopping one (asked first with SIGTERM, killed if it does not go in
time); `start_bound` starts one that dies with us (its own process group, killed by the kernel
when we die, even by SIGKILL) and `stop_group` stops it with its group; `release` lets a
program started to wait on its stdin (`understudy agent --hold`) go on. The tests, the
benchmarks, the demo and the agent proxy's puppets share these."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import httpx

__all__ = [
    "child_pids",
    "cpu_seconds",
    "free_port",
    "proc_stat",
    "release",
    "rss_bytes",
    "running_server",
    "start_bound",
    "stop",
    "stop_group",
]

ROOT = Path(__file__).resolve().parents[1]


def stop(proc: subprocess.Popen[bytes] | subprocess.Popen[str], grace_s: float = 15.0) -> None:
    """SIGTERM, then SIGKILL after `grace_s` seconds; returns once the process has exited."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


_PR_SET_PDEATHSIG = 1


def _prctl() -> Callable[..., int] | None:
    with contextlib.suppress(OSError, AttributeError):
        f: Callable[..., int] = ctypes.CDLL(None, use_errno=True).prctl
        return f
    return None  # not Linux


# Looked up here, not in the child: dlopen between fork and exec can hang on the loader's lock
# when another thread of ours held it at the fork (a trainer restarts workers from a process
# with the database driver's threads).
_PRCTL = _prctl()


def _bound_to(parent: int) -> Callable[[], None]:
    def in_child() -> None:  # between fork and exec: only async-signal-safe work
        if _PRCTL is not None:
            _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:
            os._exit(1)  # the parent died before the signal was armed

    return in_child


def start_bound(
    args: list[str],
    *,
    stdout: int | IO[Any] | None,
    stderr: int | IO[Any] | None,
    env: Mapping[str, str] | None = None,
    cwd: Path | None = None,
    stdin: int | IO[Any] | None = subprocess.DEVNULL,
) -> subprocess.Popen[bytes]:
    """Start `args` (no shell) in its own process group, killed (SIGKILL) by the kernel when
    this process dies, however it dies (Linux's PR_SET_PDEATHSIG). A program that forks keeps
    its children in the group, which `stop_group` stops; only the one started is bound to us.
    The kernel binds it to the calling thread: call this from one that lives as long as the
    child (the event loop's). `env`: its environment (default: ours); `cwd`: its folder;
    `stdin`: nothing, or a pipe for `release`."""
    return subprocess.Popen(
        args,
        stdin=stdin,
        stdout=stdout,
        stderr=stderr,
        env=env,
        cwd=cwd,
        start_new_session=True,
        preexec_fn=_bound_to(os.getpid()),
    )


def stop_group(proc: subprocess.Popen[bytes], grace_s: float = 5.0) -> None:
    """SIGTERM to the process group `start_bound` made, SIGKILL to it after `grace_s`; returns
    once the process itself has exited."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            continue
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # what it left behind in its group
        return
    proc.wait()


def release(proc: subprocess.Popen[bytes]) -> None:
    """Lets a program that waits for a line on its stdin (started with `stdin=PIPE`) go on."""
    assert proc.stdin is not None
    with contextlib.suppress(BrokenPipeError):  # it has died: its caller sees it exit
        proc.stdin.write(b"go\n")
        proc.stdin.close()


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port on 127.0.0.1 that nothing listens on now (TCP, or UDP with SOCK_DGRAM)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@contextlib.contextmanager
def running_server(
    database_url: str,
    admin_token: str,
    *,
    timeout: float = 60.0,
    env: dict[str, str] | None = None,
    workers: int = 1,
    preload: bool = False,
    on_start: Callable[[int], None] = lambda _pid: None,
) -> Iterator[str]:
    """`understudy serve retrieval` on a free port; its base URL once /healthz answers
    (`on_start` gets the server's process id)."""
    port = free_port()
    # a file, not a pipe: a pipe nobody reads while the server runs would block the server
    # once its warnings filled it
    with tempfile.TemporaryFile("w+") as err:
        # bound: a benchmark killed in its midst leaves no server behind
        proc = start_bound(
            [
                sys.executable,
                "-m",
                "understudy.cli.main",
                "serve",
                "retrieval",
                "--port",
                str(port),
                "--database-url",
                database_url,
                "--workers",
                str(workers),
                *(["--preload"] if preload else []),
            ],
            cwd=ROOT,
            env={**os.environ, **(env or {}), "UNDERSTUDY_ADMIN_TOKEN": admin_token},
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
        on_start(proc.pid)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + timeout
            while True:
                if proc.poll() is not None:
                    err.seek(0)
                    raise RuntimeError(f"the server exited with {proc.returncode}: {err.read()}")
                try:
                    if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the server did not answer on {url} in {timeout} s")
                time.sleep(0.05)  # polling for a condition, bounded by the deadline
            yield url
        finally:
            stop(proc)


def proc_stat(pid: int | str) -> list[str]:
    """The fields of /proc/PID/stat after the command name (Linux); OSError when gone."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def child_pids(pid: int) -> list[int]:
    """The live children of a process (Linux /proc: uvicorn's workers are the server's)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                if int(proc_stat(entry.name)[1]) == pid:
                    out.append(int(entry.name))
    return out


def cpu_seconds(pid: int, *, children: bool = False) -> float | None:
    """User + system CPU time so far of a process (and of its live children, with `children`),
    None where unknown (Linux /proc)."""
    ticks = 0
    for p in (pid, *(child_pids(pid) if children else ())):
        try:
            fields = proc_stat(p)
        except (OSError, IndexError):
            if p == pid:
                return None
            continue  # a child gone meanwhile
        ticks += int(fields[11]) + int(fields[12])
    return ticks / os.sysconf("SC_CLK_TCK")


def rss_bytes(pid: int) -> int | None:
    """A process's resident memory now, None where unknown (Linux /proc)."""
    try:
        pages = int(proc_stat(pid)[21])
    except (OSError, IndexError, ValueError):
        return None
    return pages * os.sysconf("SC_PAGE_SIZE")
