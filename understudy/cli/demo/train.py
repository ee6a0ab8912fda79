"""Step 3, train: a shortened GA job on the trainer service learns the weights."""

from __future__ import annotations

import time

import httpx

from services.processes import free_port
from understudy.cli.demo.processes import DemoFailed
from understudy.cli.demo.run import DemoRun
from understudy.learn.expert import expert_weights
from understudy.report.demo import CASE_BASE, TEST_CASE_BASE, fit_split
from understudy.retrieve.weights import Weights

__all__ = ["train"]


def train(run: DemoRun) -> Weights:
    run.step("train")
    bases = run.figures["case_bases"]
    base, validation, test = fit_split(
        run.s, train_cases=bases[CASE_BASE]["cases"], test_cases=bases[TEST_CASE_BASE]["cases"]
    )
    port = free_port()
    trainer = run.procs.start(
        "trainer",
        ["serve", "trainer", "--port", str(port), "--workers", "1", "--database-url", run.db],
    )
    url = f"http://127.0.0.1:{port}"
    run.procs.wait_http(trainer, url + "/health")
    run.urls["trainer"] = url
    ga = {"population": run.s.population, "generations": run.s.generations, "k": run.s.k}
    body = {
        "case_base": CASE_BASE,
        "test_case_base": TEST_CASE_BASE,
        "weight_set": "learned",
        "split": {"base": base, "validation": validation, "test": test},
        "ga": ga,
        "seed": run.s.seed,
    }
    run.say(
        f"trainer service {url}; job: population {run.s.population}, "
        f"{run.s.generations} generations, k={run.s.k}, seed {run.s.seed}; base "
        f"{base}, validation {validation} (from {CASE_BASE}), test {test} (from "
        f"{TEST_CASE_BASE})"
    )
    headers = {"Authorization": f"Bearer {run.token}"}
    with httpx.Client(base_url=url, headers=headers, timeout=30) as c:
        r = c.post("/jobs", json=body)
        if r.status_code != 202:
            raise DemoFailed(f"the trainer refused the job ({r.status_code}): {r.text}")
        job_id = r.json()["id"]
        with run.progress() as bar:
            task = bar.add_task("GA generations", total=run.s.generations)
            while True:
                j = c.get(f"/jobs/{job_id}").json()
                best = "" if j["best_fitness"] is None else f" best F {j['best_fitness']:.4f}"
                bar.update(task, completed=j["generation"], description=f"GA generations{best}")
                if j["status"] in ("succeeded", "failed", "cancelled"):
                    break
                if not trainer.alive():
                    raise run.procs.dead(trainer, "training")
                time.sleep(0.25)
    if j["status"] != "succeeded":
        raise DemoFailed(f"the training job {j['status']}: {j['error']}")
    result = j["result"]
    learned = Weights.from_mapping(result["weights"])
    run.figures["training"] = {
        "job": job_id, "split": {"base": base, "validation": validation, "test": test},
        **{k: result[k] for k in ("generations", "validation_fitness", "stop_reason",
                                  "best_per_generation", "mean_per_generation",
                                  "elapsed_s")}}  # fmt: skip
    run.figures["weights"] = {
        "equal": Weights.equal().to_mapping(),
        "expert": expert_weights().to_mapping(),
        "learned": learned.to_mapping(),
    }
    run.say(
        f"learned in {result['elapsed_s']:.1f} s ({result['generations']} generations"
        f", validation global F {result['validation_fitness']:.4f}): "
        + ", ".join(f"{k} {v:.3f}" for k, v in learned.to_mapping().items())
    )
    return learned
