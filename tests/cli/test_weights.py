"""Naming a weight set on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from understudy.cli.weights import resolve_weights
from understudy.retrieve.weights import Weights


def test_resolve_every_form(tmp_path: Path) -> None:
    assert resolve_weights("equal") == Weights.equal()
    assert resolve_weights("expert").to_mapping()["ball"] > 0
    assert resolve_weights("1,0,0,0,0,0,0").values[0] == 1.0
    f = tmp_path / "w.json"
    f.write_text(json.dumps({"weights": {"ball": 1, "goal": 1}}))
    assert resolve_weights(str(f)).values[:2] == (0.5, 0.5)
    f.write_text("[1, 1, 0, 0, 0, 0, 0]")
    assert resolve_weights(str(f)).values[1] == 0.5
    for bad in ("nonsense", "1,2", str(tmp_path / "missing.json")):
        with pytest.raises(ValueError):
            resolve_weights(bad)
    f.write_text("{")
    with pytest.raises(ValueError):
        resolve_weights(str(f))
