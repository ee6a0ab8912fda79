"""The servers a match benchmark plays on: a real rcssserver's process and folders are its own
and go when the match does, even when it fails. Needs a built rcssserver, named by
`UNDERSTUDY_RCSSSERVER` (opt-in: a real match takes half a minute of the suite)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from services.processes import child_pids
from understudy.benchmarks.servers import RCSSSERVER_ENV, RcssServer, find_rcssserver


def rcssserver() -> Path:
    """The binary, or a skip saying how to get one."""
    binary = find_rcssserver() if RCSSSERVER_ENV in os.environ else None
    if binary is None:
        pytest.skip(
            f"needs a built rcssserver: set {RCSSSERVER_ENV} to one built as "
            "../shared/servers/README.md says (e.g. /tmp/rcss-build/rcssserver)"
        )
    return binary


def running_binary(binary: Path) -> list[int]:
    """Our children that run `binary`."""
    out = []
    for pid in child_pids(os.getpid()):
        try:
            if Path(f"/proc/{pid}/exe").resolve() == binary.resolve():
                out.append(pid)
        except OSError:
            continue  # gone meanwhile
    return out


def test_a_failing_match_leaves_no_server_behind(tmp_path: Path) -> None:
    binary = rcssserver()
    server = RcssServer(binary, tmp_path, "m", cycles=200, players=2, fast=True)
    with pytest.raises(RuntimeError, match="a failure"), server:
        assert server.pid in running_binary(binary)
        assert server.on_field(timeout=5.0) == 0  # its monitor sees an empty field
        raise RuntimeError("a failure")
    assert server.pid not in running_binary(binary)
    with pytest.raises(ProcessLookupError):
        os.kill(server.pid or 0, 0)
    # its configuration and logs are in its own folders
    assert (tmp_path / "m-conf" / "server.conf").is_file()
    assert (tmp_path / "m-server-logs").is_dir()


def test_a_half_is_whole_seconds() -> None:
    assert RcssServer.half_seconds(300) == 15
    assert RcssServer.half_seconds(3) == 1
