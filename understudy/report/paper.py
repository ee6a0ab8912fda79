"""The paper's Tables 1-3 with our figures beside the paper's (`understudy paper`).

Each agent's figures are an experiment's JSON (`understudy.learn.experiment`: equal, expert and
learned weights over seeded runs of the paper's protocol) and the whole-base evaluations
(`understudy.evaluate.offline`, every training case in the base, every test case scored).

>>> rows = table1({"linerun": _example()})
>>> rows[0]["agent"], rows[0]["paper_accuracy"], rows[0]["accuracy"]
('LineRun', 0.9351, 0.99)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

__all__ = ["PAPER", "live_section", "markdown", "table1", "table2", "table3"]

PAPER: Final[dict[str, dict[str, Any]]] = {
    # Table 1 (equal weights): accuracy, recall dash/turn
    "linerun": {"name": "LineRun", "equal": 0.9351, "recall": {"dash": 0.96, "turn": 0.72}},
    "squarerun": {"name": "SquareRun", "equal": 0.8736, "recall": {"dash": 0.94, "turn": 0.46}},
    "chaseball": {"name": "ChaseBall", "equal": 0.8322, "recall": {"dash": 0.84, "turn": 0.58}},
    # Table 3: accuracy (learned, equal, expert), recall kick/dash/turn; Table 2: learned weights
    "krislet": {
        "name": "Krislet",
        "learned": 0.7283,
        "equal": 0.6837,
        "expert": 0.7027,
        "recalls": {
            "learned": (0.51, 0.84, 0.52),
            "equal": (0.11, 0.80, 0.32),
            "expert": (0.16, 0.82, 0.39),
        },
        "weights": (0.40, 0.18, 0.00, 0.05, 0.37, 0.00, 0.00),
    },
    "two-role": {
        "name": "NewKrislet (attacker/defender)",
        "learned": 0.7113,
        "equal": 0.6570,
        "expert": 0.6907,
        "recalls": {
            "learned": (0.46, 0.83, 0.53),
            "equal": (0.23, 0.80, 0.43),
            "expert": (0.43, 0.80, 0.46),
        },
        "weights": (0.38, 0.10, 0.00, 0.22, 0.30, 0.00, 0.00),
    },
}
"""The paper's figures by our agent name (the attacker/defender team stands for NewKrislet)."""

TABLE1: Final = ("linerun", "squarerun", "chaseball")
TABLE3: Final = ("krislet", "two-role")
_TYPES: Final = ("ball", "goal", "flag", "line", "teammate", "opponent", "unknown")


def _recall(experiment: Mapping[str, Any], scheme: str, kind: str) -> float | None:
    per = experiment[scheme]["per_action"].get(kind)
    return None if per is None else float(per["recall"])


def table1(results: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Table 1's rows (the basic agents, equal weights) for the agents in `results`."""
    rows = []
    for agent in TABLE1:
        if agent not in results:
            continue
        r, p = results[agent], PAPER[agent]
        e = r["experiment"]
        rows.append(
            {
                "agent": p["name"],
                "accuracy": e["equal"]["accuracy_mean"],
                "accuracy_std": e["equal"]["accuracy_std"],
                "recall_dash": _recall(e, "equal", "dash"),
                "recall_turn": _recall(e, "equal", "turn"),
                "whole_base_accuracy": r["whole_base"]["equal"]["accuracy"],
                "paper_accuracy": p["equal"],
                "paper_recall_dash": p["recall"]["dash"],
                "paper_recall_turn": p["recall"]["turn"],
            }
        )
    return rows


def table2(results: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Table 2's rows: each agent's mean learned weights, the paper's where it has them."""
    rows = []
    for agent, r in results.items():
        w = r["experiment"]["learned"]["weights"]
        paper = PAPER.get(agent, {}).get("weights")
        rows.append(
            {
                "agent": PAPER.get(agent, {}).get("name", agent),
                "weights": {t: float(w[t]) for t in _TYPES},
                "paper_weights": dict(zip(_TYPES, paper, strict=True)) if paper else None,
            }
        )
    return rows


def table3(results: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Table 3's rows (the soccer agents): accuracy and recall kick/dash/turn under each weight
    set, with the t-tests of learned against the others."""
    rows = []
    for agent in TABLE3:
        if agent not in results:
            continue
        r, p = results[agent], PAPER[agent]
        e = r["experiment"]
        row: dict[str, Any] = {"agent": p["name"]}
        for scheme in ("learned", "equal", "expert"):
            row[scheme] = {
                "accuracy": e[scheme]["accuracy_mean"],
                "global_f": e[scheme]["global_f_mean"],
                "recall": [_recall(e, scheme, k) for k in ("kick", "dash", "turn")],
                "paper_accuracy": p[scheme],
                "paper_recall": list(p["recalls"][scheme]),
            }
        row["whole_base"] = r["whole_base"]
        row["t_tests"] = e["t_tests"]
        rows.append(row)
    return rows


def _pct(v: float | None) -> str:
    return "–" if v is None else f"{100 * v:.2f}%"


def _num(v: float | None) -> str:
    return "–" if v is None else f"{v:.2f}"


def markdown(results: Mapping[str, Mapping[str, Any]], settings: Mapping[str, Any]) -> str:
    """The three tables as markdown, ours beside the paper's."""
    out = [
        "# The paper's tables, reproduced",
        "",
        f"Protocol: {settings['description']}",
        "",
        "## Table 1: basic agents (equal weights)",
        "",
        "| agent | accuracy | recall dash/turn | whole base | paper accuracy | paper recall |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in table1(results):
        out.append(
            f"| {row['agent']} | {_pct(row['accuracy'])} ± {100 * row['accuracy_std']:.2f} | "
            f"{_num(row['recall_dash'])}/{_num(row['recall_turn'])} | "
            f"{_pct(row['whole_base_accuracy'])} | {_pct(row['paper_accuracy'])} | "
            f"{row['paper_recall_dash']:.2f}/{row['paper_recall_turn']:.2f} |"
        )
    out += [
        "",
        "## Table 2: mean learned weights (the paper's below each of its agents)",
        "",
        "| agent | " + " | ".join(_TYPES) + " |",
        "| --- |" + " --- |" * len(_TYPES),
    ]
    for row in table2(results):
        out.append(
            f"| {row['agent']} | " + " | ".join(f"{row['weights'][t]:.2f}" for t in _TYPES) + " |"
        )
        if row["paper_weights"]:
            out.append(
                "| (paper) | " + " | ".join(f"{row['paper_weights'][t]:.2f}" for t in _TYPES) + " |"
            )
    out += [
        "",
        "## Table 3: soccer agents",
        "",
        "| agent | weights | accuracy | global F | recall kick/dash/turn | paper accuracy | "
        "paper recall |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in table3(results):
        for scheme in ("learned", "equal", "expert"):
            s = row[scheme]
            recall = "/".join(_num(v) for v in s["recall"])
            paper_recall = "/".join(f"{v:.2f}" for v in s["paper_recall"])
            out.append(
                f"| {row['agent']} | {scheme} | {_pct(s['accuracy'])} | {s['global_f']:.3f} | "
                f"{recall} | {_pct(s['paper_accuracy'])} | {paper_recall} |"
            )
        wb = row["whole_base"]
        for scheme in ("equal", "expert"):
            out.append(
                f"| {row['agent']} | {scheme}, whole base | {_pct(wb[scheme]['accuracy'])} | "
                f"{wb[scheme]['global_f']:.3f} | – | – | – |"
            )
    out.append("")
    tests = [(row["agent"], row["t_tests"]) for row in table3(results)]
    if tests:
        out += ["Paired t-tests, learned against (p-values, accuracy / global F):", ""]
        for agent, t in tests:
            parts = [
                f"{vs}: {_p(t[key].get('accuracy'))} / {_p(t[key].get('global_f'))}"
                for vs in ("equal", "expert")
                if (key := f"learned_vs_{vs}") in t
            ]
            out.append(f"- {agent}: " + "; ".join(parts))
        out.append("")
    out += live_section(results)
    return "\n".join(out)


def live_section(results: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Markdown lines of each agent's live fidelity (none when no agent was played live)."""
    played = [(a, r["live"]) for a, r in results.items() if r.get("live")]
    if not played:
        return []
    out = [
        "## Live fidelity (the imitator's command against the original's, on the imitator's "
        "own sees)",
        "",
        "| agent | sees paired | kind | kind and parameters | within reach (kind, n) | "
        "answered by retrieval (kind, n) | score |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for agent, live in played:
        f = live["live_fidelity"] or {}
        reach = f.get("by_situation", {}).get("within_reach", {})
        retrieved = f.get("by_source", {}).get("retrieved", {})
        out.append(
            f"| {PAPER.get(agent, {}).get('name', agent)} | {f.get('paired', 0):,} | "
            f"{_pct(f.get('kind'))} | {_pct(f.get('kind_params'))} | "
            f"{_pct(reach.get('kind'))}, {reach.get('count', 0)} | "
            f"{_pct(retrieved.get('kind'))}, {retrieved.get('count', 0)} | "
            f"{live['teams'][0]} {live['score'][0]}–{live['score'][1]} {live['teams'][1]} |"
        )
    out.append("")
    taught = [(a, live["dagger"]) for a, live in played if live.get("dagger")]
    if taught:
        out += [
            "### DAgger: each round plays from the case bases the last round's labelled sees grew",
            "",
            "| agent | round | kind | kind and parameters | score | cases after (all players) |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for agent, rounds in taught:
            name = PAPER.get(agent, {}).get("name", agent)
            for r in rounds:
                f = r["live_fidelity"] or {}
                out.append(
                    f"| {name} | {r['round']} | {_pct(f.get('kind'))} | "
                    f"{_pct(f.get('kind_params'))} | {r['score'][0]}–{r['score'][1]} | "
                    f"{sum(r['cases_after'].values()):,} |"
                )
        out.append("")
    return out


def _p(v: float | None) -> str:
    return "–" if v is None else f"{v:.3g}"


def _example() -> dict[str, Any]:
    per = {"dash": {"recall": 0.99}, "turn": {"recall": 0.98}}
    scheme = {"accuracy_mean": 0.99, "accuracy_std": 0.0, "global_f_mean": 0.9, "per_action": per}
    return {
        "experiment": {"equal": scheme, "expert": scheme, "learned": scheme, "t_tests": {}},
        "whole_base": {"equal": {"accuracy": 0.995, "global_f": 0.9}},
    }
