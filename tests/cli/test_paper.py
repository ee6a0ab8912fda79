"""`understudy paper`: agents recorded on the pitch, the paper's protocol, Tables 1-3 written."""

from __future__ import annotations

import json
from pathlib import Path

from tests.commands import understudy


def test_paper_records_trains_and_writes_the_tables(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    args = ["--matches", "2", "--cycles", "150", "--runs", "2", "--generations", "2"]
    args += ["--population", "4", "--base", "40", "--validation", "60", "--test-size", "60"]
    args += ["--dagger", "1"]
    r = understudy("paper", "--out", str(out), "--agents", "chaseball,two-role", *args, "--json")
    assert r.returncode == 0, r.stderr
    body = json.loads(r.stdout)
    assert body == json.loads((out / "paper.json").read_text())
    assert list(body["agents"]) == ["chaseball", "two-role"]
    # (ChaseBall used to say nothing until it saw: the record proxy then held the server's
    # messages back from it for good, and it recorded no case)
    for agent, team in (("chaseball", "ChaseBall"), ("two-role", "TwoRole")):
        a = body["agents"][agent]
        # every match's logs of the agent's team, recorded through the proxy
        assert sorted(p.name for p in (out / "logs" / agent / "match2").glob(f"{team}_*.lsf")) == [
            f"{team}_{u}.lsf" for u in range(1, 6)
        ]
        assert a["train_cases"] > 100 and a["test_cases"] > 60
        e = a["experiment"]
        assert {"equal", "expert", "learned", "t_tests"} <= set(e)
        assert len(e["runs"]) == 2 and 0 <= e["equal"]["accuracy_mean"] <= 1
        assert set(a["whole_base"]) == {"equal", "expert"}
        assert a["whole_base"]["equal"]["test_size"] == a["test_cases"]
        # the imitators played with the agent as puppet: its answers to their own sees scored
        live = a["live"]["live_fidelity"]
        assert live["paired"] > 0 and 0 <= live["kind_params"] <= live["kind"] <= 1
        assert set(live["by_situation"]) == {
            "ball_unseen", "far_off_centre", "far_centred", "within_reach"
        }  # fmt: skip
        assert a["live"]["teams"] == ["Understudy", "Krislets"]
        # a DAgger round after it: the live match's sees, labelled by the puppet, grew the bases
        first, second = a["live"]["dagger"]
        assert first["live_fidelity"] == live and (first["round"], second["round"]) == (1, 2)
        assert all(second["cases_after"][u] > first["cases_after"][u] for u in first["cases_after"])
        assert second["live_fidelity"]["paired"] > 0
    md = (out / "paper.md").read_text()
    for heading in ("## Table 1", "## Table 2", "## Table 3"):
        assert heading in md
    assert "| ChaseBall |" in md and "83.22%" in md  # ours beside the paper's
    assert "| NewKrislet (attacker/defender) | learned |" in md
    assert "## Live fidelity" in md and "| ChaseBall | " in md.split("## Live fidelity")[1]
    assert "| ChaseBall | 2 | " in md.split("### DAgger")[1]


def test_paper_refuses_an_unknown_agent_and_too_few_cases(tmp_path: Path) -> None:
    r = understudy("paper", "--out", str(tmp_path), "--agents", "cmunited", "--no-live")
    assert r.returncode == 2 and "cmunited" in r.stderr
    r = understudy(
        "paper", "--out", str(tmp_path), "--agents", "linerun", "--matches", "2",
        "--cycles", "100", "--runs", "1", "--generations", "1", "--no-live",
    )  # fmt: skip
    assert r.returncode == 1 and "record more" in r.stderr
