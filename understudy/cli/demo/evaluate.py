"""Step 4, evaluate: equal, expert and learned weights on the same base and test cases."""

from __future__ import annotations

from rich.table import Table

from understudy.cases.case import Case
from understudy.cli.demo.run import DemoRun
from understudy.evaluate.offline import Evaluation
from understudy.report.demo import ORIGINALS, SPARRING, evaluation_table
from understudy.retrieve.weights import Weights

__all__ = ["evaluate"]


def evaluate(
    run: DemoRun, train: list[Case], test: list[Case], learned: Weights
) -> dict[str, Evaluation]:
    run.step("evaluate")
    split = run.figures["training"]["split"]
    with run.progress() as bar:
        bar.add_task("retrieving for three weight sets", total=None)
        table = evaluation_table(
            train,
            test,
            learned,
            base=split["base"],
            test_size=min(split["test"], len(test)),
            k=run.s.k,
            seed=run.s.seed,
        )
    run.figures["evaluation"] = {n: e.to_json() for n, e in table.items()}
    first = next(iter(table.values()))
    kinds = sorted({k for e in table.values() for k in e.metrics.per_action})
    t = Table(
        "weights",
        "accuracy",
        "global F",
        *(f"F {k}" for k in kinds),
        title=f"base {first.base_size} cases ({ORIGINALS}), test {first.test_size} "
        f"cases ({SPARRING}), k={run.s.k}",
    )
    for name, e in table.items():
        m = e.metrics
        t.add_row(
            name,
            f"{m.accuracy:.4f}",
            f"{m.global_f:.4f}",
            *(f"{m.per_action[k].f1:.3f}" if k in m.per_action else "-" for k in kinds),
        )
    run.console.print(t)
    return table
