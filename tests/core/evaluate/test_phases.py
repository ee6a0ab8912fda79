"""See phases read off a real match's records: the phase chosen is the recorded log's."""

from __future__ import annotations

from tests.conftest import shared_path
from understudy.cases.from_game import SeeClock, connections, fit_arrivals, schedules
from understudy.evaluate.phases import infer_arrivals

MATCH = "rcss19-krislet-match2"


def test_schedules_partition_the_arrival_slots() -> None:
    for connect in range(6):
        groups = schedules(connect)
        assert sorted(a for g in groups for a in g) == list(range(10, 101, 10))
        assert 2 <= len(groups) <= 4
        assert any(SeeClock.likely_arrival(connect) in g for g in groups)


def test_the_inferred_phase_is_the_one_the_recorded_log_shows() -> None:
    # TeamA_1's init came in a slot whose schedule is not the likeliest one: the default
    # rebuild gets a twin for only half its sees (README: with the inferred one, every see)
    base = shared_path(MATCH)
    rcg, rcl, real = base / "match.rcg.gz", base / "match.rcl.gz", base / "players/TeamA_1.lsf.gz"
    (sim, send), joined = connections(rcg, rcl, player="TeamA_1")
    assert (sim, send) == (100, 150) and set(joined) == {"TeamA_1"}
    connect, _version = joined["TeamA_1"]
    choice = infer_arrivals(rcg, rcl, player="TeamA_1")["TeamA_1"]
    assert len(choice.trials) == len(schedules(connect))
    best = max(choice.trials, key=lambda t: t.explained)
    assert choice.arrival_ms in best.slots
    assert SeeClock.likely_arrival(connect) not in best.slots  # the default would miss it
    assert all(t.cases > 1500 for t in choice.trials)
    # the slot fitted to the recorded log (what `--fit-to` does) gives the same schedule
    fitted = fit_arrivals(rcg, rcl, {"TeamA_1": real})["TeamA_1"]
    assert fitted in best.slots
