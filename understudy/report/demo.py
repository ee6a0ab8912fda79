"""`understudy demo`: the whole system end to end, as a plan of steps and the figures they give.

This module is the pure part: the settings and what they mean, the steps in order (what each
one does, in words a newcomer reads), fitting the split sizes to the cases a short match gives,
the evaluation table (equal, expert and learned weights on the same base and test cases), and
the summary of the imitation match. `understudy.cli.demo` runs the steps: it starts the
processes (pitch, proxies, services, agents) and prints as it goes.

>>> s = DemoSettings(cycles=300, generations=5)
>>> [step.key for step in plan(s)][:3]
['record', 'import', 'train']
>>> fit_split(s, train_cases=900, test_cases=800)
(300, 600, 800)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from understudy.cases.case import Case
from understudy.evaluate.offline import Evaluation, EvaluationSettings, evaluate
from understudy.learn.expert import expert_weights
from understudy.retrieve.weights import Weights

__all__ = [
    "CASE_BASE",
    "IMITATORS",
    "ORIGINALS",
    "SPARRING",
    "TEST_CASE_BASE",
    "DemoSettings",
    "Step",
    "evaluation_table",
    "fit_split",
    "imitation_summary",
    "plan",
]

ORIGINALS = "Krislet"  # the team that is watched, then imitated
SPARRING = "Sparring"  # its opponents in the recorded match (Krislets too: the test cases)
IMITATORS = "Understudy"  # the imitating team
CASE_BASE = "krislet"  # from the originals' logs: what the imitators play from
TEST_CASE_BASE = "krislet-test"  # from the sparring team's logs: cases the GA never sees
TEAM = "demo"  # the store's team that owns both case bases and the weight sets


@dataclass(frozen=True, slots=True)
class DemoSettings:
    """What the demo does; the defaults take a few minutes on two cores."""

    out: Path = Path("demo-out")
    players: int = 5  # per side
    cycles: int = 2000  # the recorded match's length in simulator cycles (two halves), fast
    play_cycles: int = 1000  # the imitation match's, in real time (100 ms a cycle)
    matches: int = 3  # fast matches of each team against the sparring team (0: none)
    match_cycles: int = 600  # each of those matches' cycles
    population: int = 20
    generations: int = 50
    base: int = 350  # the paper's case-base size
    validation: int = 1500
    test: int = 1500
    k: int = 1  # neighbours, in the GA's fitness, the evaluation and the imitators
    seed: int = 0
    server: str | None = None  # HOST:PORT of a real rcssserver; None: the practice pitch
    keep_running: bool = False
    match_timeout_s: float = 1800.0  # a real server's match runs in real time
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        problems = []
        if not 1 <= self.players <= 11:
            problems.append("--players must be 1 to 11 (a side)")
        if self.cycles < 100:
            problems.append("--cycles must be at least 100 (a shorter match gives too few cases)")
        if self.play_cycles < 20:
            problems.append("--play-cycles must be at least 20")
        if self.matches < 0 or self.match_cycles < 20:
            problems.append("--matches must be 0 or more and --match-cycles at least 20")
        if self.population < 2:
            problems.append("--population must be at least 2")
        if self.generations < 1:
            problems.append("--generations must be at least 1")
        if min(self.base, self.validation, self.test) < 1:
            problems.append("--base, --validation and --test must be at least 1")
        if not 1 <= self.k <= 64:
            problems.append("--k must be 1 to 64")
        if self.server is not None:
            _, sep, port = self.server.rpartition(":")
            if not sep or not port.isdigit():
                problems.append(
                    f"--server takes HOST:PORT (e.g. 127.0.0.1:6000), not {self.server!r}"
                )
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def where(self) -> str:
        return "the practice pitch" if self.server is None else f"the rcssserver at {self.server}"

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["out"] = str(self.out)
        return out


@dataclass(frozen=True, slots=True)
class Step:
    """One step of the demo: a short key, what it does in a line, and more detail."""

    key: str
    title: str
    detail: str


def plan(s: DemoSettings) -> list[Step]:
    """The demo's steps in order."""
    return [
        Step(
            "record",
            "record a match of reference Krislets through the record proxy",
            f"{s.players} Krislets a side ({ORIGINALS} vs {SPARRING}) play {s.cycles} cycles "
            f"on {s.where}; `understudy proxy record` sits between them and the server and "
            "writes one .lsf log per player",
        ),
        Step(
            "import",
            "import the logs into case bases",
            f"{ORIGINALS}'s logs become case base {CASE_BASE!r}, {SPARRING}'s {TEST_CASE_BASE!r}"
            " (test cases the GA never sees), in the SQLite database of the output folder",
        ),
        Step(
            "train",
            "learn weights with the trainer service (a shortened GA)",
            f"`understudy serve trainer` runs one job: population {s.population}, "
            f"{s.generations} generations (the paper: 50 and 1,000), k={s.k}",
        ),
        Step(
            "evaluate",
            "compare equal, expert and learned weights",
            "the same base and test cases for all three: accuracy, global F (the mean "
            "per-action F) and F per action",
        ),
        Step(
            "serve",
            "start the retrieval service",
            "`understudy serve retrieval`: k-NN queries over HTTP, and the /ui pages",
        ),
        Step(
            "play",
            "play the imitators against the original team, shadowed",
            f"{s.players} imitators ({IMITATORS}, `understudy proxy play`, learned weights) "
            f"against the original Krislets for {s.play_cycles} cycles in real time (a query "
            "per see at the original's pace, learned from its log, each answered inside its "
            "100 ms cycle); `understudy proxy shadow` asks the "
            "imitator about every see of the originals too: live agreement; each imitator "
            "has the built-in Krislet as its puppet (`--puppet`): live fidelity on its own "
            f"sees; then {s.matches} fast matches of {s.match_cycles} cycles of each team "
            f"against {SPARRING} (on the pitch): goals, action mix, play near the ball",
        ),
        Step(
            "report",
            "write report.html, figures.json and the plots",
            f"everything lands in {s.out}/",
        ),
    ]


def fit_split(s: DemoSettings, *, train_cases: int, test_cases: int) -> tuple[int, int, int]:
    """(base, validation, test) sizes that fit the cases a match gave: the settings' sizes,
    shrunk where a short match gave fewer (the base to at most a third of the training cases,
    validation to the rest)."""
    if train_cases < 2 or test_cases < 1:
        raise ValueError(
            f"the match gave {train_cases} training and {test_cases} test cases: "
            "too few to learn from; play longer (--cycles)"
        )
    base = min(s.base, max(1, train_cases // 3))
    validation = min(s.validation, train_cases - base)
    return base, validation, min(s.test, test_cases)


def evaluation_table(
    train: Sequence[Case],
    test: Sequence[Case],
    learned: Weights,
    *,
    base: int,
    test_size: int,
    k: int = 1,
    seed: int = 0,
    expert: str = "krislet",
) -> dict[str, Evaluation]:
    """Equal, expert and learned weights, each on the same base (drawn from `train`) and the
    same test cases (drawn from `test`)."""
    settings = EvaluationSettings(base_size=base, test_size=test_size, k=k, seed=seed)
    weights = {"equal": Weights.equal(), "expert": expert_weights(expert), "learned": learned}
    return {name: evaluate(train, test, w, settings) for name, w in weights.items()}


def _mix(players: Sequence[Mapping[str, Any]], team: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for p in players:
        if p.get("team") == team:
            for kind, n in (p.get("commands") or {}).items():
                if kind in ("dash", "turn", "kick"):
                    out[kind] = out.get(kind, 0) + int(n)
    return dict(sorted(out.items()))


def imitation_summary(
    match: Mapping[str, Any], play: Mapping[str, Any], shadow: Mapping[str, Any]
) -> dict[str, Any]:
    """The imitation match in a few figures: the score, the imitators' queries (latency,
    deadline misses, fallbacks), both teams' action mix, the shadow's live agreement (each
    player's accuracy, pooled over the scored sees) and, with puppets, the imitators' live
    fidelity on their own sees (`understudy.play.fidelity`)."""
    imitators = list(play.get("players") or [])
    shadowed = [p for p in shadow.get("players") or [] if p.get("scored")]
    sees = sum(int(p.get("sees") or 0) for p in imitators)
    scored = sum(int(p["scored"]) for p in shadowed)
    per_kind: dict[str, dict[str, float]] = {}
    for p in shadowed:
        for kind, a in (p.get("per_action") or {}).items():
            acc = per_kind.setdefault(kind, {"support": 0.0, "hits": 0.0})
            acc["support"] += a["support"]
            acc["hits"] += a["recall"] * a["support"]
    teams = match.get("teams") or [None, None]
    return {
        "score": match.get("score"),
        "teams": teams,
        "cycles": match.get("cycles"),
        "imitators": {
            "players": len(imitators),
            "sees": sees,
            "queries": sum(int(p.get("queries") or 0) for p in imitators),
            "deadline_misses": sum(int(p.get("deadline_misses") or 0) for p in imitators),
            "fallbacks": sum(int(p.get("fallbacks") or 0) for p in imitators),
            "p50_ms_max": max((p.get("p50_ms") or 0.0 for p in imitators), default=None),
            "p99_ms_max": max((p.get("p99_ms") or 0.0 for p in imitators), default=None),
        },
        "mix": {
            IMITATORS: _mix(match.get("players") or [], IMITATORS),
            ORIGINALS: _mix(match.get("players") or [], ORIGINALS),
        },
        "live_fidelity": play.get("live_fidelity"),
        "shadow": {
            "players": len(shadowed),
            "scored": scored,
            "accuracy": (
                sum(p["accuracy"] * p["scored"] for p in shadowed) / scored if scored else None
            ),
            "global_f_mean": (
                sum(p["global_f"] for p in shadowed) / len(shadowed) if shadowed else None
            ),
            "recall_by_action": {
                k: v["hits"] / v["support"] for k, v in sorted(per_kind.items()) if v["support"]
            },
            "per_player": [
                {
                    "unum": p.get("unum"),
                    "scored": p["scored"],
                    "accuracy": p["accuracy"],
                    "global_f": p["global_f"],
                }
                for p in shadowed
            ],
        },
    }
