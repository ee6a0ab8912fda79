"""`understudy paper`: the paper's Tables 1-3, reproduced on the pitch by one command.

For each built-in agent: a team of it plays fast matches on the pitch against Krislets,
recorded through the record proxy; the last match's logs are the test set, the others the
training set. Then the paper's protocol (`understudy experiment`: a 350-case base, 3,000 test
cases, k = 1, equal / expert / learned weights over seeded GA runs with paired t-tests) and the
whole base (every training case, every test case, equal and expert weights). Then, with
`--live` (the default), live fidelity: imitators answering from the whole training base (expert
weights) play a fast match against Krislets, each with the agent itself as its puppet, which
says what the original does on every see the imitator gets; with `--dagger N`, N more matches,
each from case bases grown by the last one's sees labelled with the puppet's answers (the
states the imitator visits, which the original's own logs never show). The tables go to
`OUT/paper.md` and `OUT/paper.json`, our figures beside the paper's.
"""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path
from typing import Any

import typer

from understudy.evaluate.offline import EvaluationSettings, evaluate, load_cases
from understudy.learn.experiment import ExperimentSettings, run_experiment
from understudy.learn.expert import expert_weights
from understudy.learn.ga import GASettings
from understudy.play.agents import make_agent
from understudy.play.match import TeamSpec, play_match
from understudy.report.paper import PAPER, markdown
from understudy.retrieve.weights import Weights

__all__ = ["paper"]

AGENTS = ("linerun", "squarerun", "chaseball", "krislet", "two-role")
_AGENT_OF = {"two-role": "team"}  # the expert weights' name -> the agent registry's
_TEAM_NAME = {
    "linerun": "LineRun",
    "squarerun": "SquareRun",
    "chaseball": "ChaseBall",
    "krislet": "Krislet",
    "two-role": "TwoRole",
}
SPARRING = "Sparring"


def _record(agent: str, out: Path, matches: int, players: int, cycles: int) -> list[list[Path]]:
    """Each match's logs of the agent's team, recorded through the record proxy."""
    from services.agent_proxy.relay import RecordProxy

    logs = []
    for m in range(matches):
        folder = out / "logs" / agent / f"match{m + 1}"

        def relay(port: int, folder: Path = folder) -> RecordProxy:
            return RecordProxy(("127.0.0.1", port), listen=("127.0.0.1", 0), out=folder)

        left = TeamSpec(_AGENT_OF.get(agent, agent), players, _TEAM_NAME[agent])
        right = TeamSpec("krislet", players, SPARRING)
        asyncio.run(play_match(left, right, cycles=cycles, out=folder, seed=m, relay=relay))
        logs.append(sorted(folder.glob(f"{_TEAM_NAME[agent]}_*.lsf")))
    return logs


def _whole_base(train: list[Any], test: list[Any], agent: str) -> dict[str, Any]:
    settings = EvaluationSettings(base_size=None, test_size=None, k=1)
    out = {}
    for scheme, w in (("equal", Weights.equal()), ("expert", expert_weights(agent))):
        e = evaluate(train, test, w, settings).to_json()
        out[scheme] = {k: e[k] for k in ("accuracy", "global_f", "per_action", "test_size")}
    return out


def _live(
    agent: str, recorded: list[list[Path]], out: Path, players: int, cycles: int, dagger: int
) -> Any:
    """The imitators' live fidelity against the agent as puppet, and the match's score; with
    `dagger` rounds after it, each round's, the labelled sees of one round taught to the next."""
    from understudy.benchmarks.dagger import run_rounds

    team = _TEAM_NAME[agent]
    by_unum = {
        u: [p for logs in recorded[:-1] for p in logs if p.name == f"{team}_{u}.lsf"]
        for u in range(1, players + 1)
    }
    result = run_rounds(
        rounds=1 + dagger, players=players, cycles=cycles, weights=expert_weights(agent),
        sources=by_unum.__getitem__, moves=[recorded[0][0].parent / (team + "_{unum}.lsf")],
        case_base=team + "_{unum}", original=_AGENT_OF.get(agent, agent), noise=False,
        folder=out / "live" / agent, log=_quiet,
    )  # fmt: skip
    first = result["rounds"][0]
    live = {k: first[k] for k in ("live_fidelity", "score", "teams", "imitator_mix")}
    live["cycles"] = cycles
    if dagger:
        live["dagger"] = [
            {k: r[k] for k in ("round", "live_fidelity", "score", "imitator_mix", "cases_after")}
            for r in result["rounds"]
        ]
    return live


def _quiet(_: str) -> None:
    """Progress the benchmark helpers print, which this command keeps to its own lines."""


def paper(
    out: Path = typer.Option(..., "--out", help="folder for the logs, paper.md and paper.json"),
    agents: str = typer.Option(",".join(AGENTS), help="the agents, comma-separated"),
    matches: int = typer.Option(3, min=2, help="matches recorded per agent (the last is the test)"),
    players: int = typer.Option(5, min=1, max=11, help="players a side"),
    cycles: int = typer.Option(3000, min=100, help="cycles a match (two halves)"),
    runs: int = typer.Option(10, min=1, help="GA runs per agent (the paper: 10)"),
    generations: int = typer.Option(1000, min=1, help="GA generations (the paper: 1,000)"),
    population: int = typer.Option(50, min=2, help="GA population (the paper: 50)"),
    base: int = typer.Option(350, min=1, help="case-base size per run (the paper: 350)"),
    validation: int = typer.Option(3000, min=1, help="GA validation cases per run"),
    test_size: int = typer.Option(3000, min=1, help="test cases per run (the paper: 3,000)"),
    live: bool = typer.Option(
        True, help="play the imitators with the agent as puppet and report live fidelity"
    ),
    dagger: int = typer.Option(
        0,
        min=0,
        help="DAgger rounds after the live match: its sees, labelled by the puppet, join the "
        "case bases and the imitators play again",
    ),
    as_json: bool = typer.Option(False, "--json", help="print paper.json's object"),
) -> None:
    """Record each built-in agent on the pitch, run the paper's protocol and the whole base,
    and write Tables 1-3 beside the paper's."""
    chosen = [a.strip() for a in agents.split(",") if a.strip()]
    unknown = [a for a in chosen if a not in AGENTS]
    if unknown or not chosen:
        raise typer.BadParameter(f"agents are some of {', '.join(AGENTS)}, not {unknown}")
    for a in chosen:
        make_agent(_AGENT_OF.get(a, a))
    out.mkdir(parents=True, exist_ok=True)
    settings = ExperimentSettings(
        base=base,
        validation=validation,
        test=test_size,
        runs=runs,
        ga=GASettings(population=population, generations=generations),
    )
    results: dict[str, dict[str, Any]] = {}
    for agent in chosen:
        start = time.monotonic()
        typer.echo(f"{agent}: recording {matches} matches of {cycles} cycles", err=True)
        recorded = _record(agent, out, matches, players, cycles)
        train, _ = load_cases([p for logs in recorded[:-1] for p in logs])
        test, _ = load_cases(recorded[-1])
        typer.echo(
            f"{agent}: {len(train):,} training cases, {len(test):,} test cases; "
            f"{runs} GA runs of {generations} generations",
            err=True,
        )
        if len(train) < base + validation or len(test) < test_size:
            typer.echo(
                f"error: {agent} left {len(train):,} training and {len(test):,} test cases, "
                f"fewer than --base + --validation ({base + validation:,}) and --test-size "
                f"({test_size:,}): record more (--matches, --cycles) or ask for fewer",
                err=True,
            )
            raise typer.Exit(1)
        experiment = run_experiment(train, test, settings, expert_weights(agent)).to_json()
        results[agent] = {
            "name": PAPER.get(agent, {}).get("name", agent),
            "train_cases": len(train),
            "test_cases": len(test),
            "experiment": experiment,
            "whole_base": _whole_base(train, test, agent),
        }
        if live:
            typer.echo(f"{agent}: imitators against Krislets, the agent as puppet", err=True)
            results[agent]["live"] = _live(agent, recorded, out, players, cycles, dagger)
        results[agent]["seconds"] = time.monotonic() - start
    description = (
        f"{matches} fast matches of {cycles} cycles per agent on the pitch, {players} a side "
        f"against Krislets, recorded through the record proxy; train on the first "
        f"{matches - 1}, test on the last; a {settings.base}-case base, {settings.test} test "
        f"cases, k = 1, {runs} GA runs (population {population}, {generations} generations); "
        "whole base: every training case, every test case."
        + (
            " Live: one fast match of imitators (the whole training base, expert weights, "
            "k = 5) against Krislets, each with the agent as its puppet."
            if live
            else ""
        )
        + (
            f" Then {dagger} DAgger rounds: each match's sees, labelled with the puppet's "
            "answers, join the case bases the next match plays from."
            if live and dagger
            else ""
        )
    )
    about = {"description": description, "agents": chosen}
    body = {"settings": about, "agents": results}
    (out / "paper.json").write_text(json.dumps(body, indent=2) + "\n")
    (out / "paper.md").write_text(markdown(results, about))
    if as_json:
        typer.echo(json.dumps(body, indent=2))
    else:
        typer.echo((out / "paper.md").read_text())
