"""The command line over the core: logs summary and evaluate, as scripts call them."""

from __future__ import annotations

import json
from pathlib import Path

from tests.commands import understudy as _run


def test_logs_summary_json(pitch_logs: list[Path]) -> None:
    r = _run("logs", "summary", str(pitch_logs[0]), str(pitch_logs[1]), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out) == 2
    keys = {
        "path",
        "player",
        "messages",
        "sees",
        "commands",
        "cases",
        "sees_without_command",
        "malformed",
        "malformed_lines",
    }
    assert keys <= set(out[0])
    assert out[0]["player"]["team"] in ("TeamA", "TeamB")


def test_evaluate_json_with_multi_value_options(pitch_logs: list[Path]) -> None:
    r = _run(
        "evaluate",
        "--train",
        str(pitch_logs[0]),
        str(pitch_logs[1]),
        "--test",
        str(pitch_logs[2]),
        "--base-size",
        "200",
        "--test-size",
        "100",
        "--weights",
        "expert",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["base_size"] == 200 and out["test_size"] == 100
    assert out["vote"] == "ranked"
    assert set(out) >= {"accuracy", "global_f", "per_action", "confusion"}


def test_evaluate_refuses_bad_weights_clearly(pitch_logs: list[Path]) -> None:
    r = _run(
        "evaluate",
        "--train",
        str(pitch_logs[0]),
        "--test",
        str(pitch_logs[1]),
        "--weights",
        "1,2",
    )
    assert r.returncode != 0
    assert "weight" in r.stderr.lower()


def test_bench_parse_prints_both_rates(pitch_logs: list[Path]) -> None:
    r = _run("bench", "parse", str(pitch_logs[0]), "--limit", "300", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["sees"] == 300
    assert out["sees_per_s"] > 0 and out["reference_sees_per_s"] > 0


def test_logs_conflicts_judge_the_body_command_of_each_answer(tmp_path: Path) -> None:
    # a player that answers each see with one datagram (body command and neck turn, as Pyrus2D
    # does): paired by each command, a see gives a dash and a turn_neck, which conflict; paired
    # by answer, a see gives its dash alone
    log = tmp_path / "answers.lsf"
    log.write_text(
        "(init Pyrus (version 18))\n(init l 2 before_kick_off)\n"
        + "".join(f"(see {t} ((b) 5 0))\n(dash 50)(turn_neck 10)\n" for t in range(4))
    )
    each = _run("logs", "conflicts", str(log), "--json")
    assert each.returncode == 0, each.stderr
    got = json.loads(each.stdout)
    assert got["pairing"] == "each-command"
    assert (got["cases"], got["conflicting"]) == (8, 8)
    answer = _run("logs", "conflicts", str(log), "--pairing", "answer", "--json")
    assert answer.returncode == 0, answer.stderr
    got = json.loads(answer.stdout)
    assert got["pairing"] == "answer"
    assert (got["cases"], got["conflicting"]) == (4, 0)
    assert set(got["by_action"]) == {"dash"}


def test_train_pairs_by_answer_when_asked(pitch_logs: list[Path]) -> None:
    p = _run("train", "--train", str(pitch_logs[0]), "--base", "40", "--validation", "60",
             "--test-size", "50", "--population", "6", "--generations", "2",
             "--pairing", "answer", "--actions", "dash,turn", "--json")  # fmt: skip
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    assert j["pairing"] == "answer" and j["actions"] == ["dash", "turn"]
    assert j["generations"] == 2
    # only the kinds asked for are learned and scored
    assert set(j["test_metrics"]["learned"]["per_action"]) <= {"dash", "turn"}


def test_bench_play_refuses_a_bad_pace_before_it_starts_anything() -> None:
    r = _run("bench", "play", "--pace", "0", "--cycles", "10")
    assert r.returncode == 2
    assert "--pace" in r.stderr and "1 to 99" in r.stderr


def test_sweep_writes_a_weight_set_that_evaluate_takes(
    pitch_logs: list[Path], tmp_path: Path
) -> None:
    out = tmp_path / "swept.json"
    r = _run("sweep", "--train", *map(str, pitch_logs[:4]), "--feature", "last_action",
             "--out", str(out), "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    assert printed == json.loads(out.read_text())
    (s,) = printed["sweeps"]
    assert s["feature"] == "last_action" and s["curve"][0]["from"] == 0.0
    assert printed["weights"].get("last_action", 0.0) == s["weight"]
    r = _run("evaluate", "--train", str(pitch_logs[0]), "--test", str(pitch_logs[1]),
             "--weights", str(out), "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["weights"].get("last_action", 0.0) == s["weight"]


def test_sweep_refuses_a_feature_it_cannot_sweep(pitch_logs: list[Path]) -> None:
    r = _run("sweep", "--train", str(pitch_logs[0]), "--feature", "body")
    assert r.returncode == 2
    assert "--feature 'body'" in r.stderr and "last_action" in r.stderr


def test_bench_play_refuses_a_bad_vote_before_it_starts_anything() -> None:
    r = _run("bench", "play", "--vote", "loudest", "--cycles", "10")
    assert r.returncode == 2
    assert "--vote" in r.stderr
