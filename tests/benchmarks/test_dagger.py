"""`bench dagger`: two short rounds on the pitch, from the project's own Krislet logs: the
labelled sees of round 1 grow the case bases round 2 plays from; each round's fidelity."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.agent_proxy.puppet import builtin
from tests.conftest import pitch_match
from understudy.benchmarks.dagger import run_rounds
from understudy.cases.lsf import LogReader
from understudy.cases.pairing import Pairing
from understudy.protocol import Command


@pytest.mark.slow
def test_two_rounds_grow_the_case_bases_and_report_fidelity() -> None:
    logs = {int(p.name.split("_")[1].split(".")[0]): p for p in pitch_match()[:2]}
    assert sorted(logs) == [1, 2] and all(p.name.startswith("TeamA_") for p in logs.values())
    moves = logs[1].parent / "TeamA_{unum}.lsf.gz"
    r = run_rounds(
        rounds=2, players=2, cycles=200, sources=lambda u: [logs[u]], moves=[moves], log=print
    )
    first, second = r["rounds"]
    for unum in (1, 2):
        assert first["cases_added"][unum] > 0
        assert first["cases_after"][unum] == r["initial_cases"][unum] + first["cases_added"][unum]
        assert second["cases_after"][unum] > first["cases_after"][unum]
    for rnd in r["rounds"]:
        f = rnd["live_fidelity"]
        assert not rnd["puppet_errors"]
        assert f["paired"] > 0 and 0 <= f["kind_params"] <= f["kind"] <= 1


@pytest.mark.slow
def test_a_team_base_takes_every_imitators_labelled_sees() -> None:
    logs = [p for p in pitch_match() if p.name.startswith("TeamA_")]
    moves = logs[0].parent / "TeamA_{unum}.lsf.gz"
    r = run_rounds(
        rounds=1, players=2, cycles=150, sources=lambda u: [logs[u - 1]], moves=[moves],
        case_base="Pitch", log=print,
    )  # fmt: skip
    (only,) = r["rounds"]
    assert r["initial_cases"][1] == r["initial_cases"][2]  # one base of both players' logs
    added = only["cases_added"]
    assert added[1] > 0 and added[2] > 0
    assert only["cases_after"] == {1: r["initial_cases"][1] + added[1] + added[2]} | {
        2: r["initial_cases"][2] + added[1] + added[2]
    }


@pytest.mark.slow
def test_another_program_can_be_the_original_under_another_pairing(tmp_path: Path) -> None:
    # Pyrus2D's rounds run so (`bench dagger --puppet ... --pairing answer`); here ChaseBall,
    # started as an outside program, labels the imitators' sees: its dashes are all 100, where
    # the Krislet of the logs they start from dashes 10 × the ball's distance
    logs = {int(p.name.split("_")[1].split(".")[0]): p for p in pitch_match()[:2]}
    moves = logs[1].parent / "TeamA_{unum}.lsf.gz"
    program = builtin("chaseball")
    r = run_rounds(
        rounds=1, players=2, cycles=150, sources=lambda u: [logs[u]], moves=[moves],
        puppet=program, pairing=Pairing.ANSWER, proxy_args=["--version", "9"],
        think_timeout=0.5, folder=tmp_path, log=print,
    )  # fmt: skip
    assert (r["puppet"], r["pairing"]) == (program, "answer")
    (only,) = r["rounds"]
    assert not only["puppet_errors"] and only["live_fidelity"]["paired"] > 0
    dashes = []
    for unum in (1, 2):
        assert only["cases_added"][unum] > 0
        assert only["cases_after"][unum] == r["initial_cases"][unum] + only["cases_added"][unum]
        labelled = LogReader(tmp_path / "aggregate" / f"Understudy_{unum}.round1.lsf")
        dashes += [
            e.item for e in labelled if isinstance(e.item, Command) and e.item.kind == "dash"
        ]
    assert dashes and all(d.numbers == (100.0,) for d in dashes)
