"""The store on both databases: teams and tokens, case bases, imports, weight sets, loading."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import pytest

from tests.answers import PYRUS_LIKE
from understudy.cases.pace import log_pace
from understudy.cases.pairing import Pairing, read_cases
from understudy.store.loader import load_cases
from understudy.store.records import Conflict, ImportFailed, NotFound
from understudy.store.repository import LogFile, Store


@pytest.fixture
async def store(database_url: str) -> Store:
    s = Store.from_url(database_url)
    yield s  # type: ignore[misc]
    await s.close()


def _log(path: Path) -> LogFile:
    return LogFile(path, path.name)


async def test_tokens_reach_their_own_team_only(store: Store) -> None:
    a = await store.create_team("alpha")
    b = await store.create_team("beta")
    ta = await store.issue_token("alpha")
    tb = await store.issue_token("beta")
    assert await store.team_for_token(ta) == a
    assert await store.team_for_token(tb) == b
    assert await store.team_for_token(ta + "x") is None
    assert await store.team_for_token("") is None
    with pytest.raises(Conflict):
        await store.create_team("alpha")
    with pytest.raises(NotFound):
        await store.issue_token("gamma")


async def test_case_bases_are_per_team(store: Store) -> None:
    a = await store.create_team("alpha")
    b = await store.create_team("beta")
    cb = await store.create_case_base(a.id, "krislet")
    assert cb.version == 0 and cb.cases == 0
    await store.create_case_base(b.id, "krislet")  # the same name in another team is fine
    with pytest.raises(Conflict):
        await store.create_case_base(a.id, "krislet")
    assert [c.name for c in await store.case_bases(a.id)] == ["krislet"]
    await store.delete_case_base(a.id, "krislet")
    with pytest.raises(NotFound):
        await store.case_base(a.id, "krislet")
    assert (await store.case_base(b.id, "krislet")).name == "krislet"
    with pytest.raises(NotFound):
        await store.delete_case_base(a.id, "krislet")


async def test_import_round_trips_the_cases(store: Store, small_logs: list[Path]) -> None:
    log = small_logs[0]
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    [report] = await store.import_logs(cb.id, [_log(log)])
    expected, summary = read_cases(log)
    assert report.status == "imported"
    assert report.cases == len(expected) == summary.cases
    assert report.player == str(summary.player)
    detail = await store.case_base_detail(team.id, "k")
    assert detail.case_base.version == 1
    assert detail.case_base.cases == len(expected)
    assert sum(detail.kinds.values()) == len(expected)
    assert detail.kinds["dash"] == sum(c.action.kind == "dash" for c in expected)
    assert [i.file_name for i in detail.imports] == [log.name]
    loaded = await load_cases(store, cb.id)
    assert loaded.version == 1
    assert loaded.scenes == [c.scene for c in expected]
    assert loaded.actions == [c.action for c in expected]
    assert loaded.contexts == [c.context for c in expected]
    assert all(c is not None for c in loaded.contexts)
    assert list(loaded.ids) == sorted(loaded.ids)


async def test_a_case_base_keeps_its_original_s_pace(store: Store, small_logs: list[Path]) -> None:
    # the built-in Krislet's logs: a command every second cycle, on its 200 ms timer
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    assert (await store.case_base_detail(team.id, "k")).pace.every == 1  # nothing known yet
    await store.import_logs(cb.id, [_log(small_logs[0])])
    await store.import_logs(cb.id, [_log(small_logs[1])])
    pace = (await store.case_base_detail(team.id, "k")).pace
    assert pace == log_pace(small_logs[:2])  # the two imports' gaps pooled
    assert pace.every == 2 and pace.commands > 100
    # a skipped duplicate adds nothing; a refused import keeps nothing either
    await store.import_logs(cb.id, [_log(small_logs[0])])
    assert (await store.case_base_detail(team.id, "k")).pace == pace


async def test_answers_keep_their_extras(store: Store, tmp_path: Path) -> None:
    log = tmp_path / "Pyrus_2.lsf"
    log.write_text(PYRUS_LIKE)
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "answers")
    await store.import_logs(cb.id, [_log(log)], pairing=Pairing.ANSWER)
    expected, _ = read_cases(log, pairing=Pairing.ANSWER)
    loaded = await load_cases(store, cb.id)
    assert loaded.actions == [c.action for c in expected]
    assert loaded.extras == [c.extras for c in expected]
    assert [[e.kind for e in x] for x in loaded.extras] == [
        ["change_view", "turn_neck", "attentionto"],
        ["say"],
        [],
    ]
    # the default pairing: a case per command and none with extras, as before
    plain = await store.create_case_base(team.id, "plain")
    await store.import_logs(plain.id, [_log(log)])
    loaded = await load_cases(store, plain.id)
    assert loaded.actions == [c.action for c in read_cases(log)[0]]
    assert set(loaded.extras) == {()}


async def test_reimport_is_skipped_unless_forced(store: Store, small_logs: list[Path]) -> None:
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    first = await store.import_logs(cb.id, [_log(small_logs[0])])
    again = await store.import_logs(cb.id, [_log(small_logs[0])])
    assert again[0].status == "skipped" and "already imported" in again[0].message
    info = await store.case_base(team.id, "k")
    assert (info.version, info.cases) == (1, first[0].cases)
    forced = await store.import_logs(cb.id, [_log(small_logs[0])], force=True)
    assert forced[0].status == "imported"
    info = await store.case_base(team.id, "k")
    assert (info.version, info.cases) == (2, 2 * first[0].cases)


async def test_a_bad_file_refuses_the_whole_import(
    store: Store, small_logs: list[Path], tmp_path: Path
) -> None:
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    await store.import_logs(cb.id, [_log(small_logs[0])])
    before = await store.case_base_detail(team.id, "k")
    truncated = tmp_path / "truncated.lsf.gz"
    data = small_logs[1].read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    garbage = tmp_path / "garbage.lsf"
    garbage.write_bytes(bytes(range(256)) * 40)
    for bad in (truncated, garbage):
        with pytest.raises(ImportFailed) as err:
            await store.import_logs(cb.id, [_log(small_logs[2]), _log(bad)])
        assert [f.status for f in err.value.files] == ["imported", "failed"]
        assert bad.name in str(err.value)
    after = await store.case_base_detail(team.id, "k")
    assert after == before


async def test_gzip_detected_by_content(
    store: Store, small_logs: list[Path], tmp_path: Path
) -> None:
    plain = tmp_path / "plain.lsf"
    with gzip.open(small_logs[0], "rb") as src, open(plain, "wb") as dst:
        shutil.copyfileobj(src, dst)
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    a, b = await store.import_logs(cb.id, [_log(plain), _log(small_logs[0])])
    assert a.cases == b.cases > 0
    assert a.sha256 != b.sha256


async def test_weight_sets(store: Store) -> None:
    a = await store.create_team("alpha")
    b = await store.create_team("beta")
    w = await store.put_weight_set(a.id, "paper", [0.4, 0.18, 0, 0.05, 0.37, 0, 0], origin="expert")
    assert (await store.weight_set(a.id, "paper")).values == w.values
    await store.put_weight_set(
        a.id,
        "paper",
        [1, 0, 0, 0, 0, 0, 0],
        origin="trainer",
        job_id="job-1",
        metrics={"accuracy": 0.8},
    )
    got = await store.weight_set(a.id, "paper")
    assert got.values == (1, 0, 0, 0, 0, 0, 0)
    assert (got.origin, got.job_id, got.metrics) == ("trainer", "job-1", {"accuracy": 0.8})
    assert [x.name for x in await store.weight_sets(a.id)] == ["paper"]
    with pytest.raises(NotFound):
        await store.weight_set(b.id, "paper")
    with pytest.raises(ValueError, match="has 7 values"):
        await store.put_weight_set(a.id, "short", [1, 2])
    # the context features' weights after the seven; all 0, the weight set of the seven alone
    twelve = [0.4, 0.1, 0, 0, 0.2, 0, 0, 0, 0.1, 0, 0, 0.2]
    assert (await store.put_weight_set(a.id, "ctx", twelve)).values == tuple(twelve)
    assert (await store.weight_set(a.id, "ctx")).values == tuple(twelve)
    await store.put_weight_set(a.id, "ctx", [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    assert (await store.weight_set(a.id, "ctx")).values == (1, 0, 0, 0, 0, 0, 0)
    await store.delete_weight_set(a.id, "ctx")
    await store.delete_weight_set(a.id, "paper")
    assert await store.weight_sets(a.id) == []
