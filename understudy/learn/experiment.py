"""The paper's weighting experiment: equal, expert and learned weights over seeded runs.

Each run draws a case base and validation cases from the training cases (disjoint), and test
cases from the test cases; the GA learns weights whose fitness is measured on the validation
cases only, and all three weight sets are then scored on the test cases, which the GA never saw.
The summary gives mean ± std over runs, the mean learned weights (the paper's Table 2) and paired
t-tests of learned against equal and against expert weights (a one-sample t-test of the per-run
differences, as the paper's "single-sample t-test").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from understudy.cases.case import Case
from understudy.evaluate.metrics import Metrics
from understudy.learn.expert import expert_weights
from understudy.learn.ga import GAResult, GASettings, Progress
from understudy.learn.training import Cases, Plan
from understudy.learn.training import train as train_once
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import TYPE_LABELS, Weights

__all__ = [
    "SCHEMES",
    "ExperimentResult",
    "ExperimentSettings",
    "RunResult",
    "markdown_report",
    "run_experiment",
]

SCHEMES = ("equal", "expert", "learned")


@dataclass(frozen=True, slots=True)
class ExperimentSettings:
    base: int = 350
    validation: int = 3000
    test: int = 3000
    runs: int = 10
    seed: int = 0
    ga: GASettings = field(default_factory=GASettings)
    similarity: Similarity = field(default_factory=Similarity)

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError("runs must be at least 1")


@dataclass(frozen=True, slots=True)
class RunResult:
    seed: int
    metrics: dict[str, Metrics]  # scheme -> test metrics
    weights: dict[str, Weights]
    ga: GAResult


@dataclass(frozen=True)
class ExperimentResult:
    settings: ExperimentSettings
    runs: list[RunResult] = field(default_factory=list)

    def _values(self, scheme: str, get: Callable[[Metrics], float]) -> list[float]:
        return [get(r.metrics[scheme]) for r in self.runs]

    def kinds(self) -> list[str]:
        return sorted({k for r in self.runs for m in r.metrics.values() for k in m.per_action})

    def mean_weights(self) -> dict[str, float]:
        w = np.mean([r.weights["learned"].as_array() for r in self.runs], axis=0)
        return dict(zip(TYPE_LABELS, (float(v) for v in w), strict=True))

    def t_tests(self) -> dict[str, dict[str, float | None]]:
        """p-values of the paired t-test, learned vs each other scheme, per measure."""
        out: dict[str, dict[str, float | None]] = {}
        for other in ("equal", "expert"):
            row: dict[str, float | None] = {}
            for name, get in (("accuracy", _acc), ("global_f", _gf)):
                a = np.array(self._values("learned", get))
                b = np.array(self._values(other, get))
                row[name] = _paired_p(a, b)
            out[f"learned_vs_{other}"] = row
        return out

    def to_json(self) -> dict[str, object]:
        """The stable shape of `understudy experiment --json`."""
        out: dict[str, object] = {}
        for scheme in SCHEMES:
            acc = self._values(scheme, _acc)
            gf = self._values(scheme, _gf)
            per: dict[str, dict[str, float]] = {}
            for k in self.kinds():
                per[k] = {
                    m: float(np.mean([_action(r.metrics[scheme], k, m) for r in self.runs]))
                    for m in ("recall", "precision", "f1")
                }
                per[k].update(
                    {
                        f"{m}_std": _std([_action(r.metrics[scheme], k, m) for r in self.runs])
                        for m in ("recall", "precision", "f1")
                    }
                )
            entry: dict[str, object] = {
                "accuracy_mean": float(np.mean(acc)),
                "accuracy_std": _std(acc),
                "global_f_mean": float(np.mean(gf)),
                "global_f_std": _std(gf),
                "per_action": per,
            }
            if scheme == "learned":
                entry["weights"] = self.mean_weights()
                entry["validation_fitness_mean"] = float(np.mean([r.ga.fitness for r in self.runs]))
            elif scheme == "expert":
                entry["weights"] = self.runs[0].weights["expert"].to_mapping()
            out[scheme] = entry
        out["t_tests"] = self.t_tests()
        s = self.settings
        out["settings"] = {
            "base": s.base,
            "validation": s.validation,
            "test": s.test,
            "runs": s.runs,
            "seed": s.seed,
            "ga": s.ga.to_json(),
            "similarity": {
                "form": str(s.similarity.form),
                "matching": str(s.similarity.matching),
                "penalty": s.similarity.penalty,
                "falloff": s.similarity.falloff,
                "pair": str(s.similarity.pair),
                "presence": str(s.similarity.presence),
            },
        }
        out["runs"] = [
            {
                "seed": r.seed,
                "weights": r.weights["learned"].to_mapping(),
                "validation_fitness": r.ga.fitness,
                "generations": r.ga.generations,
                "metrics": {k: m.to_json() for k, m in r.metrics.items()},
            }
            for r in self.runs
        ]
        return out


def _acc(m: Metrics) -> float:
    return m.accuracy


def _gf(m: Metrics) -> float:
    return m.global_f


def _action(m: Metrics, kind: str, measure: str) -> float:
    a = m.per_action.get(kind)
    return 0.0 if a is None else float(getattr(a, measure))


def _std(v: Sequence[float]) -> float:
    return float(np.std(v, ddof=1)) if len(v) > 1 else 0.0


def _paired_p(a: np.ndarray, b: np.ndarray) -> float | None:
    d = a - b
    if len(d) < 2:
        return None
    if np.all(d == d[0]):
        # no spread: the test is undefined; an identical result is no evidence either way
        return 1.0 if d[0] == 0 else 0.0
    p = float(stats.ttest_rel(a, b).pvalue)
    return p if math.isfinite(p) else None


RunProgress = Callable[[int, Progress], bool | None]


def run_experiment(
    train: Sequence[Case],
    test: Sequence[Case],
    settings: ExperimentSettings = ExperimentSettings(),
    expert: Weights | None = None,
    progress: RunProgress | None = None,
) -> ExperimentResult:
    """Run the experiment; `progress(run, generation report)` may return False to cancel."""
    expert = expert_weights() if expert is None else expert
    result = ExperimentResult(settings)
    train_cases = Cases([c.scene for c in train], [c.action for c in train])
    test_cases = Cases([c.scene for c in test], [c.action for c in test])
    for r in range(settings.runs):
        seed = settings.seed + r
        plan = Plan(
            settings.base,
            settings.validation,
            settings.test,
            GASettings.from_mapping({**settings.ga.to_json(), "seed": seed}),
            settings.similarity,
        )
        callback = None if progress is None else (lambda p, r=r: progress(r, p))
        compare = {"equal": Weights.equal(), "expert": expert}
        t = train_once(train_cases, test_cases, plan, compare, callback)
        weights = {**compare, "learned": t.weights}
        result.runs.append(RunResult(seed, t.test_metrics, weights, t.ga))
        if t.ga.stop_reason == "cancelled":
            break
    return result


def markdown_report(result: ExperimentResult) -> str:
    """The experiment as a markdown report: the Table 3 form, then the Table 2 form."""
    j = result.to_json()
    kinds = result.kinds()
    s = result.settings
    lines = [
        "# Weighting experiment",
        "",
        f"{len(result.runs)} runs (seeds {s.seed}–{s.seed + len(result.runs) - 1}); per run "
        f"{s.base} base and {s.validation} validation cases from the training logs, "
        f"{s.test} test cases from the test logs; GA population {s.ga.population}, "
        f"{s.ga.generations} generations, k={s.ga.k}; similarity {s.similarity.form}, "
        f"{s.similarity.matching} matching, {s.similarity.pair} pair cost, presence "
        f"{s.similarity.presence}. Mean ± std over runs, on the test "
        "cases.",
        "",
        "| weights | accuracy | global F | "
        + " | ".join(f"recall {k}" for k in kinds)
        + " | "
        + " | ".join(f"precision {k}" for k in kinds)
        + " |",
        "|---|---|---|" + "---|" * (2 * len(kinds)),
    ]
    for scheme in SCHEMES:
        e = j[scheme]
        assert isinstance(e, dict)
        pa = e["per_action"]
        cells = [
            scheme,
            f"{100 * e['accuracy_mean']:.2f}% ± {100 * e['accuracy_std']:.2f}",
            f"{e['global_f_mean']:.3f} ± {e['global_f_std']:.3f}",
        ]
        cells += [f"{pa[k]['recall']:.2f} ± {pa[k]['recall_std']:.2f}" for k in kinds]
        cells += [f"{pa[k]['precision']:.2f} ± {pa[k]['precision_std']:.2f}" for k in kinds]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Mean learned weights (Table 2 form):", ""]
    mw = result.mean_weights()
    lines.append("| " + " | ".join(TYPE_LABELS) + " |")
    lines.append("|" + "---|" * len(TYPE_LABELS))
    lines.append("| " + " | ".join(f"{mw[t]:.2f}" for t in TYPE_LABELS) + " |")
    lines += ["", "Paired t-tests, learned vs (p-values):", ""]
    lines.append("| vs | accuracy | global F |")
    lines.append("|---|---|---|")
    for name, row in result.t_tests().items():
        vs = name.removeprefix("learned_vs_")
        lines.append(f"| {vs} | {_p(row['accuracy'])} | {_p(row['global_f'])} |")
    return "\n".join(lines) + "\n"


def _p(p: float | None) -> str:
    return "n/a" if p is None else f"{p:.3g}"
