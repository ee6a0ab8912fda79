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
