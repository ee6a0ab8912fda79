"""`understudy experiment` and `understudy bench ga` as scripts see them: JSON and files."""

from __future__ import annotations

import json
from pathlib import Path

from tests.commands import understudy as _run
from tests.conftest import FIXTURES
from understudy.evaluate.offline import load_cases

TRAIN = FIXTURES / "pitch-match" / "TeamB_3.lsf.gz"
TEST = FIXTURES / "pitch-match" / "TeamA_3.lsf.gz"


def test_experiment_json_and_report_files(tmp_path: Path) -> None:
    p = _run(
        "experiment", "--train", str(TRAIN), str(TRAIN), "--test", str(TEST),
        "--runs", "2", "--base", "30", "--validation", "60", "--test-size", "50",
        "--population", "6", "--generations", "4", "--json", "--out", str(tmp_path),
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    for scheme in ("equal", "expert", "learned"):
        assert {"accuracy_mean", "accuracy_std", "global_f_mean", "per_action"} <= set(j[scheme])
        for scores in j[scheme]["per_action"].values():
            assert {"recall", "precision", "f1"} <= set(scores)
    assert set(j["learned"]["weights"]) == {
        "ball", "goal", "flag", "line", "teammate", "opponent", "unknown"
    }  # fmt: skip
    assert set(j["t_tests"]) == {"learned_vs_equal", "learned_vs_expert"}
    assert json.loads((tmp_path / "experiment.json").read_text()) == j
    assert (tmp_path / "report.md").read_text().startswith("# Weighting experiment")
    assert (tmp_path / "fitness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_experiment_refuses_sizes_larger_than_the_data() -> None:
    n = len(load_cases([TRAIN])[0])
    assert n < 350 + 3000  # the defaults (base and validation) want more than one log holds
    p = _run("experiment", "--train", str(TRAIN), "--test", str(TRAIN), "--runs", "1")
    assert p.returncode == 2
    assert f"more than the {n} training cases" in p.stderr


def test_bench_ga_json() -> None:
    p = _run(
        "bench", "ga", "--train", str(TRAIN), "--test", str(TRAIN), "--base", "30",
        "--validation", "50", "--test-size", "40", "--population", "6", "--generations", "5",
        "--direct-generations", "1", "--direct-cases", "10", "--json",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    assert {"full_protocol_s", "batched_s_per_generation", "direct_s_per_generation"} <= set(j)
    assert j["direct_measured"]["same_history_as_batched"] is True
    assert j["protocol"]["generations"] == 5
