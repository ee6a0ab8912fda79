"""Shared fixtures: where the logs live.

Two sources. The project's own: a match of the built-in Krislets recorded through the record
proxy on the practice pitch, and the pitch's protocol samples, kept in `tests/fixtures/` (made by
`python -m tests.fixtures.record`), so every test that needs a real-shaped log runs on a fresh
clone. The real ones in `../shared/data` (real Krislets on a real rcssserver): the tests of
behaviour on real data use them and skip, saying why, where they are absent.
"""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
FIXTURES = ROOT / "tests" / "fixtures"


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or a skip saying it is absent."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real data not available: {p} is absent (../shared sits beside the repo)")
    return p


def pitch_match() -> list[Path]:
    """The project's recorded match: ten players' `.lsf.gz`, TeamA (left) then TeamB."""
    logs = sorted((FIXTURES / "pitch-match").glob("*.lsf.gz"))
    assert len(logs) == 10, (
        "tests/fixtures/pitch-match/ is incomplete: python -m tests.fixtures.record"
    )
    return logs


def source_of(log: Path) -> str:
    """Which source a log comes from: `pitch` for the project's own, else the shared folder."""
    if log.is_relative_to(FIXTURES):
        return "pitch"
    return log.relative_to(SHARED).parts[0]


def _krislet_classic() -> list[Path]:
    return sorted(shared_path("krislet-classic").glob("game*/*.lsf.gz"))


def _rcss19() -> list[Path]:
    return sorted(shared_path("rcss19-krislet-match2", "players").glob("*.lsf.gz"))


# every source of player logs, by the name a parametrised test shows
LOG_SOURCES: dict[str, Callable[[], list[Path]]] = {
    "pitch": pitch_match,
    "krislet-classic": _krislet_classic,
    "rcss19": _rcss19,
}


@pytest.fixture(scope="module", params=list(LOG_SOURCES))
def player_logs(request: pytest.FixtureRequest) -> list[Path]:
    """Each source's player logs in turn: the project's own, then the real ones (or a skip)."""
    return LOG_SOURCES[request.param]()


@pytest.fixture(scope="module", params=["pitch", "krislet-classic"])
def krislet_logs_anywhere(request: pytest.FixtureRequest) -> list[Path]:
    """Krislet logs of the project's match, then of the real Krislets (or a skip): for the tests
    of what a Krislet's logs show, whoever recorded them."""
    return LOG_SOURCES[request.param]()


@pytest.fixture
def pitch_logs() -> list[Path]:
    return pitch_match()


@pytest.fixture
def krislet_logs() -> list[Path]:
    return _krislet_classic()


@pytest.fixture
def rcss19_logs() -> list[Path]:
    return _rcss19()


# Database fixtures (database_url: SQLite and Postgres) live in their own module.
pytest_plugins = ["tests.databases"]


@pytest.fixture(scope="session")
def small_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The first 800 lines of three players' logs of the project's match, gzipped (~150 cases
    each): quick to import."""
    out = tmp_path_factory.mktemp("small-logs")
    paths = []
    for src in pitch_match()[:3]:
        with gzip.open(src, "rt", encoding="utf-8") as f:
            lines = [next(f) for _ in range(800)]
        dst = out / src.name
        with gzip.open(dst, "wt", encoding="utf-8") as f:
            f.writelines(lines)
        paths.append(dst)
    return paths
