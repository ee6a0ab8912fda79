"""Step 2, import: the recorded logs become the case bases."""

from __future__ import annotations

import asyncio
from typing import Any

from understudy.cases.case import Case
from understudy.cli.demo.run import DemoRun
from understudy.evaluate.offline import PAPER_ACTIONS, load_cases
from understudy.learn.expert import expert_weights
from understudy.report.demo import CASE_BASE, ORIGINALS, SPARRING, TEAM, TEST_CASE_BASE
from understudy.retrieve.weights import Weights

__all__ = ["import_logs"]


def import_logs(run: DemoRun) -> tuple[list[Case], list[Case]]:
    run.step("import")
    from understudy.store.engine import migrate
    from understudy.store.records import FileReport
    from understudy.store.repository import LogFile, Store

    logs = run.out / "logs" / "record"
    groups = {
        CASE_BASE: sorted(logs.glob(f"{ORIGINALS}_*.lsf")),
        TEST_CASE_BASE: sorted(logs.glob(f"{SPARRING}_*.lsf")),
    }
    migrate(run.db)
    bases: dict[str, Any] = {}

    async def job() -> str:
        store = Store.from_url(run.db)
        try:
            team = await store.ensure_team(TEAM)
            with run.progress() as bar:
                task = bar.add_task("importing", total=sum(len(v) for v in groups.values()))

                def tick(_: FileReport) -> None:
                    bar.advance(task)

                for name, files in groups.items():
                    cb = await store.ensure_case_base(team.id, name)
                    await store.import_logs(
                        cb.id,
                        [LogFile(p, p.name) for p in files],
                        progress=tick,
                        kinds=PAPER_ACTIONS,
                    )
            for name, files in groups.items():
                d = await store.case_base_detail(team.id, name)
                bases[name] = {"cases": d.case_base.cases, "kinds": d.kinds, "logs": len(files)}
            await store.put_weight_set(team.id, "equal", Weights.equal().values, origin="equal")
            await store.put_weight_set(team.id, "expert", expert_weights().values, origin="expert")
            return await store.issue_token(TEAM, "understudy demo")
        finally:
            await store.close()

    run.token = asyncio.run(job())
    run.figures["case_bases"] = bases
    for name, b in bases.items():
        mix = ", ".join(f"{k} {v}" for k, v in sorted(b["kinds"].items(), key=lambda kv: -kv[1]))
        run.say(f"{name}: {b['cases']:,} cases from {b['logs']} logs ({mix})")
    run.say(f"database {run.out / 'understudy.db'}; team {TEAM!r} and its token")
    train, _ = load_cases(groups[CASE_BASE])
    test, _ = load_cases(groups[TEST_CASE_BASE])
    return train, test
