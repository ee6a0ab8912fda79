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


# Database fixtures (database_url: SQLite and Postgres) live in their own module.
pytest_plugins = ["tests.databases"]


@pytest.fixture(scope="session")
def small_krislet_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The first 800 lines of three real Krislet logs, gzipped (~200 cases each): quick to
    import."""
    import gzip

    d = shared_path("krislet-classic")
    out = tmp_path_factory.mktemp("small-logs")
    paths = []
    for src in sorted(d.glob("game1/*.lsf.gz"))[:3]:
        with gzip.open(src, "rt", encoding="utf-8") as f:
            lines = [next(f) for _ in range(800)]
        dst = out / src.name
        with gzip.open(dst, "wt", encoding="utf-8") as f:
            f.writelines(lines)
        paths.append(dst)
    return paths
