"""`understudy match` records through the record proxy: the logs are the wire's."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from understudy.cases.lsf import LogReader
from understudy.cases.pairing import read_cases

ROOT = Path(__file__).resolve().parents[2]


def test_match_logs_come_from_the_proxy(tmp_path: Path) -> None:
    out = tmp_path / "match"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "match",
            "--fast",
            "--cycles",
            "200",
            "--left",
            "krislet:2",
            "--right",
            "krislet:2",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=120,
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["finished"]
    for p in summary["players"]:
        log = Path(p["log"])
        assert log.name == f"{p['team']}_{p['unum']}.lsf"
        reader = LogReader(log)
        entries = list(reader)
        assert not reader.errors
        assert reader.player is not None and reader.player.unum == p["unum"]
        # the synch handshake is on the wire, so the proxy has it; a client-side log has not
        assert any(e.text == "(think)" for e in entries)
        cases, s = read_cases(log)
        assert sum(s.commands[k] for k in ("dash", "turn", "kick")) == sum(
            p["commands"].get(k, 0) for k in ("dash", "turn", "kick")
        )
        assert cases
