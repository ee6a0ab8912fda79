"""The weighting experiment: splits, runs, summary and report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from understudy.cases.case import Case
from understudy.cases.pairing import read_cases
from understudy.evaluate.offline import PAPER_ACTIONS
from understudy.learn.experiment import (
    ExperimentSettings,
    expert_weights,
    markdown_report,
    run_experiment,
)
from understudy.learn.ga import GASettings
from understudy.learn.tensor import BatchedKnn, DistanceTensor
from understudy.learn.training import sample_split
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import Weights


@pytest.fixture(scope="module")
def logs(krislet_logs_anywhere: list[Path]) -> tuple[list[Case], list[Case]]:
    """One player's cases to train on, another's (of another game, for the real) to test on."""
    by_name = {"/".join(p.parts[-2:]): p for p in krislet_logs_anywhere}
    pairs = [("game2/University_3.lsf.gz", "game3/University_3.lsf.gz"),
             ("pitch-match/TeamB_3.lsf.gz", "pitch-match/TeamA_3.lsf.gz")]  # fmt: skip
    train_log, test_log = next((a, b) for a, b in pairs if a in by_name)
    train, _ = read_cases(by_name[train_log], kinds=PAPER_ACTIONS)
    test, _ = read_cases(by_name[test_log], kinds=PAPER_ACTIONS)
    return train, test[:400]


def test_split_is_disjoint_reproducible_and_checked() -> None:
    a = sample_split(100, 50, 20, 30, 10, np.random.default_rng(1))
    assert a == sample_split(100, 50, 20, 30, 10, np.random.default_rng(1))
    assert not set(a.base) & set(a.validation)
    assert (len(a.base), len(a.validation), len(a.test)) == (20, 30, 10)
    assert list(a.test) == sorted(a.test) and max(a.test) < 50
    with pytest.raises(ValueError, match="more than the 100 training cases"):
        sample_split(100, 50, 60, 41, 10, np.random.default_rng(1))
    with pytest.raises(ValueError, match="more than the 50 test cases"):
        sample_split(100, 50, 10, 10, 51, np.random.default_rng(1))


def test_expert_weights() -> None:
    w = expert_weights("Krislet").to_mapping()
    assert w["ball"] > w["goal"] and w["teammate"] == 0
    with pytest.raises(ValueError, match="no expert weights"):
        expert_weights("nobody")


def test_experiment_runs_and_summarises(logs: tuple[list[Case], list[Case]]) -> None:
    train, test = logs
    ga = GASettings(population=8, generations=6)
    s = ExperimentSettings(base=40, validation=80, test=120, runs=3, seed=5, ga=ga)
    r = run_experiment(train, test, s)
    assert [run.seed for run in r.runs] == [5, 6, 7]
    j = r.to_json()
    for scheme in ("equal", "expert", "learned"):
        e = j[scheme]
        assert isinstance(e, dict)
        assert 0 <= e["accuracy_mean"] <= 1 and e["accuracy_std"] >= 0
        assert set(e["per_action"]) <= {"dash", "turn", "kick"}
        assert {"recall", "precision", "f1"} <= set(e["per_action"]["dash"])
    learned = j["learned"]
    assert isinstance(learned, dict)
    assert sum(learned["weights"].values()) == pytest.approx(1.0)
    assert set(j["t_tests"]) == {"learned_vs_equal", "learned_vs_expert"}  # type: ignore[arg-type]
    # equal weights start every GA and the elite survives: learned is no worse on validation
    for run in r.runs:
        assert run.ga.fitness >= run.ga.best_per_generation[0]
    # the reported test figures are the held-out test cases' (recomputed independently)
    run = r.runs[0]
    split = sample_split(len(train), len(test), 40, 80, 120, np.random.default_rng(5))
    base = [train[i] for i in split.base]
    index = CaseIndex.build([c.scene for c in base], [c.action for c in base])
    tst = [test[i] for i in split.test]
    tt = DistanceTensor.build(index, [c.scene for c in tst], [c.action.kind for c in tst])
    assert BatchedKnn(tt).metrics(run.weights["learned"].as_array()) == run.metrics["learned"]
    assert BatchedKnn(tt).metrics(Weights.equal().as_array()) == run.metrics["equal"]
    md = markdown_report(r)
    assert "| learned |" in md and "Table 2" in md and "| equal |" in md


def test_one_run_has_no_t_test(logs: tuple[list[Case], list[Case]]) -> None:
    train, test = logs
    s = ExperimentSettings(
        base=20, validation=30, test=30, runs=1, ga=GASettings(population=4, generations=2)
    )
    r = run_experiment(train, test, s)
    assert r.t_tests()["learned_vs_equal"]["accuracy"] is None
    assert "n/a" in markdown_report(r)


def test_cancel_stops_the_experiment(logs: tuple[list[Case], list[Case]]) -> None:
    train, test = logs
    s = ExperimentSettings(
        base=20, validation=30, test=30, runs=4, ga=GASettings(population=4, generations=50)
    )
    r = run_experiment(train, test, s, progress=lambda run, p: not (run == 1 and p.generation == 3))
    assert len(r.runs) == 2 and r.runs[1].ga.stop_reason == "cancelled"
