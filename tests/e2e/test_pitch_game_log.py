"""`understudy match --game-log`: the pitch's game logs rebuild the sees it sent (issue 18).

A noise-free fast match, its players' logs recorded on the wire by the record proxy; `logs
from-game` on the pitch's .rcg and .rcl, each player's see phase fitted to its recorded log (the
phase is not in the server's logs), must give back the very sees the pitch sent.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from tests.conftest import ROOT
from understudy.cases.compare_sees import compare_sees, labelled_sees
from understudy.cases.from_game import fit_arrivals, from_game
from understudy.cases.rcg import GameLog, ShowRecord
from understudy.cases.rcl import CommandLog

pytestmark = pytest.mark.slow  # a 1,000-cycle match and its rebuild: ~30 s


def _identical(real: Path, rebuilt: Path) -> tuple[int, int]:
    """(real sees, of them those whose twin has the same text)."""
    twins: dict[tuple[int, int], list[str]] = defaultdict(list)
    for label, _, text in labelled_sees(rebuilt):
        twins[label].append(text)
    seen: dict[tuple[int, int], int] = defaultdict(int)
    total = same = 0
    for label, _, text in labelled_sees(real):
        candidates = twins.get(label, [])
        k = seen[label]
        seen[label] += 1
        total += 1
        same += k < len(candidates) and candidates[k] == text
    return total, same


def test_from_game_rebuilds_the_sees_the_pitch_sent(tmp_path: Path) -> None:
    out, games = tmp_path / "match", tmp_path / "games"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "match",
            "--fast",
            "--no-noise",
            "--cycles",
            "1000",
            "--left",
            "krislet:3",
            "--right",
            "krislet:3",
            "--out",
            str(out),
            "--game-log",
            str(games),
            "--json",
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    summary = json.loads(run.stdout)
    rcg, rcl = Path(summary["game_logs"]["rcg"]), Path(summary["game_logs"]["rcl"])
    assert rcg.parent == rcl.parent == games and rcg.exists() and rcl.exists()
    game, commands = GameLog(rcg), CommandLog(rcl)
    frames = [r for r in game if isinstance(r, ShowRecord)]
    assert not game.errors and frames[-1].time == summary["time"]
    assert sum(1 for _ in commands) > 0 and not commands.errors
    recorded = {p.stem: p for p in sorted(out.glob("*.lsf"))}
    assert len(recorded) == 6
    arrivals = fit_arrivals(rcg, rcl, recorded)
    logs = from_game(rcg, rcl, tmp_path / "rebuilt", arrivals=arrivals)
    assert len(logs) == 6
    total = same = 0
    for log in logs:
        real = recorded[f"{log.team}_{log.unum}"]
        c = compare_sees(real, log.path)
        # (the rebuild may hold one see more at the very end: due after the last step, the pitch
        # no longer sends it)
        assert c.real_sees > 500 and c.twins == c.real_sees >= c.synthesised_sees - 1
        assert c.same_objects_fraction >= 0.999, c.first_differences[:3]
        assert c.values_equal_fraction >= 0.999, c.by_value
        n, k = _identical(real, log.path)
        total, same = total + n, same + k
    assert same / total >= 0.999  # the very text, sign of every zero included
