"""The hostile-upload benchmark's figures at a small size: their shape and sense (never their
timings). It starts a real retrieval process."""

from __future__ import annotations

import pytest

from understudy.benchmarks.bomb import run_bomb


@pytest.mark.slow  # starts a uvicorn process
def test_run_bomb_reports_each_refusal_beside_the_reference_upload() -> None:
    r = run_bomb(inflated_mib=2, tiny_lines=260_000, reference_sees=50)
    assert r["untouched"] and r["idle_rss_mib"] > 0
    assert r["bomb"]["status"] == 422 and "max_line" in r["bomb"]["detail"], r["bomb"]
    assert r["tiny_lines"]["status"] == 422 and "max_lines" in r["tiny_lines"]["detail"]
    assert r["reference"]["status"] == 200 and r["reference"]["detail"] is None
    for name in ("bomb", "tiny_lines", "reference"):
        f = r[name]
        assert f["file_bytes"] > 0 and f["seconds"] > 0
        assert isinstance(f["peak_rss_above_idle_mib"], float)
