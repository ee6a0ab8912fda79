"""The original's pace, learned from its logs: the cycles between its body commands."""

from __future__ import annotations

import gzip
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.conftest import LOG_SOURCES
from understudy.cases.pace import command_gaps, log_pace, pace_of
from understudy.protocol import Command


@pytest.mark.parametrize("source", list(LOG_SOURCES))
def test_a_krislet_keeps_two_cycles_between_its_commands(source: str) -> None:
    # the built-in Krislet on the project's pitch, a Java Krislet on the old server and on
    # rcssserver 19: each acts on its own 200 ms timer, whatever its timer's jitter
    for log in LOG_SOURCES[source]()[:2]:
        pace = log_pace([log])
        assert pace.every == 2 and pace.steady, (log, pace)
        assert pace.commands > 500


def test_a_player_that_answers_every_see_keeps_the_see_s_pace(tmp_path: Path) -> None:
    # a see every 1.5 cycles (rcssserver's default view), each answered at once
    lines = ["(init TeamA (version 9))", "(init l 1 before_kick_off)"]
    for cycle in range(300):
        lines.append(f"(sense_body {cycle} (view_mode high normal))")
        if cycle % 3 != 2:
            lines += [f"(see {cycle} ((b) 10 0))", "(dash 50)"]
    log = tmp_path / "TeamA_1.lsf.gz"
    with gzip.open(log, "wt") as f:
        f.write("\n".join(lines) + "\n")
    pace = log_pace([log])
    assert pace.every == 1
    assert dict(pace.gaps) == {1: 100, 2: 99}
    # a see-driven player is no timer: the imitator answers its new sees only
    assert not pace.steady
    assert pace.to_json() == {"every": 1, "steady": False, "gaps": {"1": 100, "2": 99}}


def test_the_clock_is_the_sense_body_count_and_moves_do_not_count() -> None:
    # the server's time stalls before kick-off and after a goal; the sense_bodies go on
    items = [
        "(sense_body 0)",
        Command("move", (-10.0, 0.0)),
        Command("turn", (40.0,)),
        "(sense_body 0)",
        "(sense_body 0)",
        Command("turn", (40.0,)),
        "(see 0 ((b) 5 0))",
        Command("move", (-5.0, 0.0)),
        "(sense_body 1)",
        Command("dash", (50.0,)),
    ]
    assert command_gaps(items) == Counter({2: 1, 1: 1})


def test_no_commands_is_every_see() -> None:
    assert pace_of(Counter()).every == 1
    assert command_gaps(["(sense_body 0)", "(sense_body 1)"]) == Counter()


@given(st.dictionaries(st.integers(0, 12), st.integers(1, 500), min_size=1))
def test_the_pace_is_the_gaps_lower_quartile(counts: dict[int, int]) -> None:
    gaps = Counter(counts)
    total = sum(gaps.values())
    every = pace_of(gaps).every
    below = sum(n for g, n in gaps.items() if g < every)
    at_most = sum(n for g, n in gaps.items() if g <= every)
    assert every >= 1 and 4 * at_most >= total  # at least a quarter are no longer than it
    if every > 1:
        assert 4 * below < total  # and fewer than a quarter shorter: the lower quartile
