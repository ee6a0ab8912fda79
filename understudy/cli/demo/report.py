"""Step 7, report: `report.html`, `figures.json` and the plots."""

from __future__ import annotations

import json
import random
import time
from pathlib import Path

from understudy.cases.case import Case
from understudy.cli.demo.play import aggregate_folder, games_folder
from understudy.cli.demo.run import DemoRun
from understudy.evaluate.offline import sample
from understudy.report import drawing
from understudy.report.demo import IMITATORS, ORIGINALS, SPARRING, DemoSettings
from understudy.report.html import CaseFigure, Neighbourhood, render_report
from understudy.report.replay import Replay, build_replay
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import Weights
from understudy.reuse.selection import select_action
from understudy.soccer.scene import ObjectType

__all__ = ["report"]


def report(run: DemoRun, train: list[Case], test: list[Case], learned: Weights) -> None:
    run.step("report")
    plots = run.out / "plots"
    plots.mkdir(exist_ok=True)
    f = run.figures
    f["wall_s"] = time.perf_counter() - run.started
    case = _neighbourhood(train, test, learned, run.s, f["training"]["split"])
    pictures = {
        "fitness.svg": drawing.fitness_svg(
            f["training"]["best_per_generation"],
            f["training"]["mean_per_generation"],
            generations=f["training"]["generations"],
            width=520,
            height=240,
        )
    }
    for name, w in f["weights"].items():
        pictures[f"weights-{name}.svg"] = drawing.weights_svg(w)
    for name, m in f["evaluation"].items():
        pictures[f"confusion-{name}.svg"] = drawing.confusion_svg(m["confusion"])
        pictures[f"prf-{name}.svg"] = drawing.prf_svg(m["per_action"])
    for name, b in f["case_bases"].items():
        pictures[f"mix-{name}.svg"] = drawing.action_mix_svg(b["kinds"])
    if case is not None:
        pictures["case.svg"] = drawing.case_svg(case.query.scene, case.query.action)
    for name, svg in pictures.items():
        (plots / name).write_text(svg, encoding="utf-8")
    files = [
        "report.html",
        "figures.json",
        "understudy.db",
        "logs/record/",
        "logs/shadow/",
        "logs/play/",
        "processes/",
        *(f"plots/{n}" for n in pictures),
    ]
    f["files"] = files
    replays = _replays(run)
    (run.out / "report.html").write_text(render_report(f, case, replays), encoding="utf-8")
    (run.out / "figures.json").write_text(
        json.dumps(f, indent=2, default=str) + "\n", encoding="utf-8"
    )
    run.say(
        f"{run.out / 'report.html'} (open it in a browser), figures.json, {len(pictures)} plots"
    )


def _replays(run: DemoRun) -> list[tuple[str, Replay]]:
    """The first fast match of each team against the sparring team, as replays (the imitators'
    with their puppets' answers); none where the match-level comparison did not run."""
    out = []
    for team in (ORIGINALS, IMITATORS):
        games = games_folder(run, team, 0)
        rcgs = sorted(games.glob("*.rcg"))
        if not rcgs:
            return []
        rcl = rcgs[0].with_suffix(".rcl")
        originals = (
            [(p, p.name) for p in sorted(aggregate_folder(run, 0).glob("*.lsf"))]
            if team == IMITATORS
            else []
        )
        try:
            replay = build_replay(rcgs[0], rcl if rcl.exists() else None, originals)
        except ValueError as e:  # ReplayError or LogTooLarge: the report goes on without
            run.say(f"no replay of {rcgs[0]}: {e}")
            return []
        out.append((f"{team} against {SPARRING}", replay))
    return out


def _neighbourhood(
    train: list[Case], test: list[Case], learned: Weights, s: DemoSettings, split: dict[str, int]
) -> Neighbourhood | None:
    """A telling test case (a kick if there is one, else a turn with the ball in view) and its
    nearest cases of the evaluation's base, under the learned weights."""
    rng = random.Random(s.seed)  # the draws `evaluate` makes, in its order
    base = sample(train, split["base"], rng)
    queries = sample(test, min(split["test"], len(test)), rng)
    if not base or not queries:
        return None

    def telling(c: Case) -> int:
        ball = any(o.type is ObjectType.BALL for o in c.scene.objects)
        return {"kick": 3, "turn": 2}.get(c.action.kind, 1) * (2 if ball else 1)

    query = max(queries, key=telling)
    index = CaseIndex.build([c.scene for c in base], [c.action for c in base])
    found = index.knn(query.scene, learned, 3)
    terms = index.type_distances(query.scene)
    chosen = select_action(found[: s.k], index.actions)
    return Neighbourhood(
        CaseFigure(query.scene, query.action, f"{Path(query.source).name} line {query.line}"),
        chosen.text(),
        learned.values,
        "learned",
        [
            (
                CaseFigure(
                    base[n.index].scene,
                    base[n.index].action,
                    f"{Path(base[n.index].source).name} line {base[n.index].line}",
                ),
                n.distance,
                [float(x) for x in terms[:, n.index]],
            )
            for n in found
        ],
    )
