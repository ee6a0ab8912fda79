"""rcssserver's see timer: the offers, the phases they give, and the real server's logs."""

from __future__ import annotations

import gzip
import itertools
import statistics
from dataclasses import dataclass
from pathlib import Path

from tests.conftest import shared_path
from understudy.pitch.see_timer import SeeCount, SeeTimer, see_interval

TIMER = SeeTimer()


def test_offers_come_every_quarter_send_step_on_the_10ms_timer() -> None:
    assert TIMER.period == 300
    assert TIMER.period_offers() == (0, 40, 80, 120, 150, 190, 230, 270)
    assert TIMER.offers(290, 610) == [300, 340, 380, 420, 450, 490, 530, 570, 600]


def test_intervals_follow_the_view() -> None:
    assert [see_interval(w, "high", False) for w in ("narrow", "normal", "wide")] == [2, 4, 8]
    assert [see_interval(w, "low", False) for w in ("narrow", "normal", "wide")] == [1, 2, 4]
    assert [see_interval(w, "high", True) for w in ("narrow", "normal", "wide")] == [1, 2, 3]


def test_the_connection_turn_fixes_one_of_four_phases() -> None:
    phases = {}
    for arrival in range(300, 600, 10):
        sees = TIMER.schedule(TIMER.joined_real_time(arrival - 3), range(3, 40))
        offsets = {o for _, o in sees}
        phases[arrival] = tuple(sorted(offsets))
        # every 150 ms, so in 2 of every 3 cycles
        assert all(b - a == 150 for a, b in itertools.pairwise(_abs(sees)))
    assert set(phases.values()) == {(0, 50), (20, 70), (30, 80), (40, 90)}
    # the phase changes only where the connection passes an offer (at 300 and 340)
    assert phases[300] == (20, 70)  # counts 300, 340, 380, 420
    assert phases[310] == phases[320] == phases[340] == (0, 50)  # 340, 380, 420, 450
    assert phases[350] == (40, 90)  # 380, 420, 450, 490


def _abs(sees: list[tuple[int, int]]) -> list[int]:
    return [TIMER.cycle_start(n) + o for n, o in sees]


def test_an_offer_in_the_connection_turn_counts_in_real_time_but_not_in_synch_mode() -> None:
    # real time: the datagrams are read first in a turn, so the init taken at 340 counts the
    # offer at 340; synch mode reads them while waiting for (done), after that turn's offers
    assert TIMER.joined_real_time(331) == 340
    assert TIMER.schedule(340, range(3, 6))[0] == (4, 50)  # 340, 380, 420, 450
    assert TIMER.joined_synch(3) == 370
    assert TIMER.schedule(370, range(3, 6))[0] == (4, 90)  # 380, 420, 450, 490


def test_a_view_change_keeps_the_count() -> None:
    count = SeeCount(0)
    taken = [count.offer(at, 4) for at in (0, 40, 80)]
    assert taken == [False, False, False]
    assert count.offer(120, 2)  # narrowed: the 4th offer is past the new interval of 2
    assert not count.offer(150, 2)


# -- the real server's logs ------------------------------------------------------------------


@dataclass(frozen=True)
class _Timed:
    init: float  # when the init reply reached the recording proxy (unix s)
    sense_bodies: list[float]
    sees: list[tuple[int, float]]  # (index of the sense_body before it, s after that)


def _read_timed(path: Path) -> _Timed:
    init = 0.0
    sbs: list[float] = []
    sees: list[tuple[int, float]] = []
    with gzip.open(path, "rt") as f:
        for line in f:
            stamp, way, _, msg = line.split("\t", 3)
            if way != "recv":
                continue
            t = float(stamp)
            if msg.startswith("(init "):
                init = t
            elif msg.startswith("(sense_body "):
                sbs.append(t)
            elif msg.startswith("(see ") and sbs:
                sees.append((len(sbs) - 1, t - sbs[-1]))
    return _Timed(init, sbs, sees)


def test_the_rule_gives_the_real_servers_phases_from_the_connection_times() -> None:
    # rcssserver 19, real time, 10 Krislets (protocol 9, normal view); each log holds the
    # proxy's receive time of every message. The first player to connect sets the cycle grid
    # (its sense_bodies); each player's init reply says when, in its cycle, it was taken.
    logs = {
        p.name.split(".")[0]: _read_timed(p)
        for p in sorted(shared_path("rcss19-krislet-match2", "timed").glob("*.log.gz"))
    }
    assert len(logs) == 10
    first = min(logs.values(), key=lambda log: log.init)
    grid = first.sense_bodies
    cycle_s = statistics.median(b - a for a, b in itertools.pairwise(grid))
    matched: dict[int, list[str]] = {}
    # which cycles of the 300 ms period the grid starts on is the server's start time, which
    # no log holds: exactly one of the three must fit every player
    for anchor in range(3):
        for name, log in logs.items():
            cycles = len(log.sense_bodies)  # the whole match: the phase never changes
            n1 = min(range(len(grid)), key=lambda n: abs(grid[n] - log.sense_bodies[0]))
            into = (log.init - grid[n1 - 1]) if n1 > 0 else cycle_s - (grid[0] - log.init)
            arrival = TIMER.cycle_start(n1 - 1 + anchor) + into * 1000.0
            joined = TIMER.joined_real_time(arrival)
            want = TIMER.schedule(joined, range(n1 - 1 + anchor, n1 + anchor + cycles))
            # offsets in the server's 10 ms turns, which run a little long (cycle_s / 10); a
            # few sees come a turn late, while other players connect and at the half
            got = [(n1 + i, round(dt / cycle_s * 10) * 10) for i, dt in log.sees]
            cycles_want = [n - anchor for n, _ in want]
            # the rule may give one more see in the cycle its player said bye
            same = cycles_want[: len(got)] == [n for n, _ in got] and len(want) - len(got) <= 1
            exact = sum(w == g for (_, w), (_, g) in zip(want, got, strict=False))
            if same and exact >= 0.97 * len(got):
                matched.setdefault(anchor, []).append(name)
    assert len(matched) == 1 and len(next(iter(matched.values()))) == 10, matched
