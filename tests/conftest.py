"""Shared fixtures: where the real data lives."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or a skip saying it is absent."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real data not available: {p} is absent (../shared sits beside the repo)")
    return p


@pytest.fixture
def krislet_logs() -> list[Path]:
    d = shared_path("krislet-classic")
    return sorted(d.glob("game*/*.lsf.gz"))


@pytest.fixture
def rcss19_logs() -> list[Path]:
    d = shared_path("rcss19-krislet-match2", "players")
    return sorted(d.glob("*.lsf.gz"))
