"""Logs that cost more to read than they weigh: gzip bombs, endless lines, millions of tiny
lines. Each is refused at its cap while it streams, naming the file and the cap, in every path a
log comes in by (the service's upload, `understudy import`, `understudy logs from-game`), and
nothing of it is kept."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import httpx
import pytest

from tests.commands import understudy as _cli
from tests.services.retrieval.conftest import MakeTeam, upload
from understudy.benchmarks.bomb import gzip_of
from understudy.cases.limits import DEFAULT_LIMITS, LogLimits, LogTooLarge, MiB, read_lines
from understudy.cases.rcl import CommandLog
from understudy.store.logfiles import parse_log


@pytest.fixture(scope="module")
def one_line_bomb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """96 MiB of one line in ~100 KB: past every cap at once."""
    out = tmp_path_factory.mktemp("bombs") / "bomb.lsf.gz"
    return gzip_of(out, b"(" * MiB, 96, head=b"(init Bomb (version 9))\n")


@pytest.fixture(scope="module")
def many_lines(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """300,000 tiny lines in a few KB."""
    out = tmp_path_factory.mktemp("bombs") / "lines.lsf.gz"
    return gzip_of(out, b"(x)\n" * 1000, 300)


def test_a_one_line_bomb_is_refused_at_the_line_cap_in_bounded_memory(one_line_bomb: Path) -> None:
    assert one_line_bomb.stat().st_size < 200_000
    tracemalloc.start()
    try:
        parsed = parse_log(one_line_bomb, name="bomb.lsf.gz")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "max_line" in parsed.failure and "line 2" in parsed.failure, parsed.failure
    assert parsed.rows == []
    # the 96 MiB line is never built: reading holds about one capped line at a time
    assert peak < 4 * DEFAULT_LIMITS.max_line + 2 * MiB, f"peak {peak / MiB:.1f} MiB"


def test_millions_of_tiny_lines_stop_at_the_line_count_cap(many_lines: Path) -> None:
    parsed = parse_log(many_lines, name="lines.lsf.gz")
    assert f"more than {DEFAULT_LIMITS.max_lines:,} lines" in parsed.failure, parsed.failure
    assert "max_lines" in parsed.failure


def test_decompressed_bytes_and_malformed_lines_have_caps(tmp_path: Path) -> None:
    log = gzip_of(tmp_path / "noise.lsf.gz", b"(see 0 ((b) 1 2))\n" * 100, 100)
    with pytest.raises(LogTooLarge, match=r"noise: line 3: more than 40 bytes .*max_bytes"):
        list(read_lines(log, LogLimits(max_bytes=40), source="noise"))
    junk = gzip_of(tmp_path / "junk.lsf.gz", b")(\n", 50)
    with pytest.raises(LogTooLarge, match=r"junk.lsf.gz: line 11: more than 10 malformed lines"):
        list(CommandLog(junk, limits=LogLimits(max_malformed=10)))


async def test_an_uploaded_bomb_is_refused_naming_the_file_and_nothing_is_written(
    client: httpx.AsyncClient, make_team: MakeTeam, one_line_bomb: Path, small_logs: list[Path]
) -> None:
    h = await make_team("bombers")
    assert (await client.post("/case-bases", json={"name": "k"}, headers=h)).status_code == 201
    r = await upload(client, h, "k", [small_logs[0], one_line_bomb])
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail.startswith("bomb.lsf.gz: refused at line 2"), detail
    assert "max_line" in detail and "/tmp" not in r.text
    after = (await client.get("/case-bases/k", headers=h)).json()
    assert (after["version"], after["cases"], after["imports"]) == (0, 0, [])


def test_understudy_import_refuses_a_bomb_and_imports_nothing(
    tmp_path: Path, one_line_bomb: Path, small_logs: list[Path]
) -> None:
    db = f"sqlite+aiosqlite:///{tmp_path / 'k.db'}"
    r = _cli(
        "import", str(small_logs[0]), str(one_line_bomb), "--case-base", "k", "--database-url", db
    )
    assert r.returncode == 1, r.stdout + r.stderr
    assert "bomb.lsf.gz: refused at line 2: more than 65,536 bytes in one line" in r.stderr
    assert "nothing was imported" in r.stderr
    r = _cli("import", str(small_logs[0]), "--case-base", "k", "--database-url", db)
    assert r.returncode == 0, r.stderr
    assert "committed" in r.stdout


def test_logs_from_game_refuses_an_oversized_command_log_and_leaves_no_logs(
    tmp_path: Path,
) -> None:
    rcg = tmp_path / "game.rcg"
    rcg.write_text("ULG5\n")
    rcl = gzip_of(tmp_path / "game.rcl.gz", b"0\t" + b"x" * MiB, 2)
    out = tmp_path / "out"
    r = _cli("logs", "from-game", str(rcg), str(rcl), "--out", str(out))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "game.rcl.gz: line 1: more than 65,536 bytes in one line (the max_line cap)" in r.stderr
    assert not list(out.glob("*.lsf"))
