"""`understudy bench dagger`: rounds of play, import, play (DAgger), each round's live fidelity.

Round r: the imitators (one case base per uniform number, `Carleton_{unum}`, at first from the
originals' logs) play a fast match on the pitch against Krislets, each with the built-in
Krislet as its puppet and `proxy play --aggregate`: their own sees, labelled with what the
original does on them, become `.lsf` logs. Those are uploaded to the player's case base
through the retrieval service (`POST /case-bases/{name}/logs`, what `understudy import` does),
which serves the new version from the next round on. Each round reports the live fidelity it
was played with and the case bases' sizes after its import: the states the imitator visits
are taught to it round after round.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

import httpx

from understudy.benchmarks.play import ADMIN, SHARED, _fill, _imitation_match, shared_logs, venue
from understudy.benchmarks.servers import PitchServer
from understudy.cases.pairing import Pairing
from understudy.retrieve.weights import Weights

__all__ = ["run_rounds"]

WARM_SEE = "(see 0 ((b) 10 0) ((f c) 5 -3))"


def _serve_version(
    url: str, token: str, name: str, version: int, weights: Weights, workers: int = 1
) -> None:
    """Until the service answers from case base `name` at `version` (its index builds
    in the background; the old one answers meanwhile): `4 × workers` answers in a row, since
    each worker process builds its own and a request reaches any of them."""
    deadline = time.monotonic() + 600
    in_a_row = 0
    while True:
        r = httpx.post(
            url + "/retrieve",
            headers={"Authorization": f"Bearer {token}"},
            json={
                "case_base": name,
                "team": "Understudy",
                "weights": list(weights.values),
                "see": WARM_SEE,
            },
            timeout=600,
        )
        # 409: the version it serves still holds no case (a base the last round first taught)
        if r.status_code != 409:
            r.raise_for_status()
            if r.json().get("case_base_version", version) >= version:
                in_a_row += 1
                if in_a_row >= 4 * workers:
                    return
                continue
        in_a_row = 0
        if time.monotonic() > deadline:
            raise RuntimeError(f"case base {name} version {version} was not served in time")
        time.sleep(0.1)  # polling for a condition, bounded by the deadline


@contextmanager
def _workdir(folder: Path | None) -> Iterator[Path]:
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        yield folder
        return
    with tempfile.TemporaryDirectory(prefix="understudy-bench-dagger-") as tmp:
        yield Path(tmp)


def run_rounds(
    *,
    rounds: int = 3,
    players: int = 3,
    cycles: int = 1000,
    weights: Weights | None = None,
    sources: Callable[[int], list[Path]] = shared_logs,
    moves: Sequence[Path] = (SHARED / "game1" / "Carleton_{unum}.lsf.gz",),
    case_base: str = "Carleton_{unum}",
    original: str = "krislet",
    noise: bool = True,
    folder: Path | None = None,
    rcssserver: Path | None = None,
    pace: str = "auto",
    puppet: str | None = None,
    pairing: Pairing = Pairing.EACH_COMMAND,
    proxy_args: Sequence[str] = (),
    think_timeout: float | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """`rounds` rounds of a fast match (`cycles`, `players` a side) and the import of its
    labelled sees; per round the live fidelity, the score, the imitators' action mix, the
    labelled cases added and each case base's size after the import. `sources(unum)` are the
    logs each case base (`case_base`, by uniform number) starts from; `original` is the
    built-in agent each imitator has as its puppet; a `case_base` without `{unum}` is one base
    all imitators answer from and every imitator's labelled sees go to. The rounds are played on
    the pitch, or with `rcssserver` (a binary) on a real server. The rounds' logs, labelled sees and
    store stay in `folder` when given (its store is made afresh), else in a temporary folder.
    `moves` are the patterns of the originals' logs the kick-off moves come from, one a round
    in turn; `pace` is the imitators' (`proxy play --pace`; auto: each its original's, from
    the round's `moves` log).

    Another original than a built-in agent: `puppet`, the command that starts it (`proxy play
    --puppet`, `{host}`, `{port}`, `{team}`, `{unum}` filled in), with its cases read and its
    labelled sees imported under `pairing` (`answer` for a player that sends a cycle's
    commands together, Pyrus2D), `proxy_args` for the imitators (`--goalie`, `--version 18`,
    ...) and `think_timeout`, the pitch's wait for every `(done)` (Pyrus2D's needs
    rcssserver's 1.25 s)."""
    from services.processes import running_server
    from understudy.learn.expert import expert_weights

    weights = weights or expert_weights("krislet")
    server, cycles = venue(rcssserver, cycles, log)
    if rcssserver is None and think_timeout is not None:
        server = partial(PitchServer, think_timeout=think_timeout)
    result: dict[str, Any] = {
        "players": players,
        "cycles": cycles,
        "weights": {**weights.to_mapping(), **weights.feature_mapping()},
        "pace": pace,
        "puppet": puppet or f"built-in {original}",
        "pairing": pairing.value,
        "rounds": [],
    }
    with _workdir(folder) as tmp:
        (tmp / "dagger.db").unlink(missing_ok=True)
        shutil.rmtree(tmp / "aggregate", ignore_errors=True)  # an earlier run's labelled sees
        db = f"sqlite+aiosqlite:///{tmp}/dagger.db"
        token = _fill(db, players, None, log, sources, name=case_base, pairing=pairing)
        headers = {"Authorization": f"Bearer {token}"}
        # a worker per core, as `bench play`: the imitators' queries arrive together
        workers = os.cpu_count() or 1
        with running_server(db, ADMIN, workers=workers, preload=True, timeout=600) as url:
            sizes = {}
            for name in dict.fromkeys(case_base.format(unum=u) for u in range(1, players + 1)):
                r = httpx.get(url + f"/case-bases/{name}", headers=headers, timeout=60)
                r.raise_for_status()
                for unum in range(1, players + 1):
                    if case_base.format(unum=unum) == name:
                        sizes[unum] = r.json()["cases"]
                if r.json()["cases"]:  # an empty base answers 409 until a round teaches it
                    _serve_version(url, token, name, r.json()["version"], weights, workers)
            result["initial_cases"] = sizes
            for n in range(rounds):
                pattern = str(tmp / "aggregate" / f"Understudy_{{unum}}.round{n + 1}.lsf")
                figures, summary, stats = _imitation_match(
                    tmp / f"round{n + 1}",
                    url,
                    token,
                    weights,
                    players,
                    cycles,
                    True,
                    noise,
                    True,
                    n,
                    log,
                    moves=moves[n % len(moves)],
                    aggregate=pattern,
                    case_base=case_base,
                    original=original,
                    server=server,
                    pace=pace,
                    program=puppet,
                    proxy_args=proxy_args,
                )
                fidelity = stats.get("live_fidelity")
                added, sizes = {}, {}
                # one upload per case base (a team base takes every imitator's labelled sees)
                uploads: dict[str, list[tuple[int, Path]]] = {}
                for unum in range(1, players + 1):
                    path = Path(pattern.format(unum=unum))
                    if path.exists():
                        uploads.setdefault(case_base.format(unum=unum), []).append((unum, path))
                for name, paths in uploads.items():
                    r = httpx.post(
                        url + f"/case-bases/{name}/logs",
                        params={"pairing": pairing.value},
                        headers=headers,
                        files=[("files", (p.name, p.read_bytes())) for _, p in paths],
                        timeout=600,
                    )
                    r.raise_for_status()
                    body = r.json()
                    for (unum, _), f in zip(paths, body["files"], strict=True):
                        added[unum] = f.get("cases", 0) or 0
                        sizes[unum] = body["case_base"]["cases"]
                    if body["case_base"]["cases"]:
                        _serve_version(
                            url, token, name, body["case_base"]["version"], weights, workers
                        )
                entry = {
                    "round": n + 1,
                    "score": summary["score"],
                    "teams": figures["teams"],
                    "imitator_mix": figures["imitator_mix"],
                    "live_fidelity": fidelity,
                    "cases_added": added,
                    "cases_after": sizes,
                    "puppet_errors": [p["error"] for p in stats.get("puppets", []) if p["error"]],
                }
                result["rounds"].append(entry)
                f = fidelity or {}
                log(
                    f"round {n + 1}: live fidelity kind {f.get('kind')} kind+params "
                    f"{f.get('kind_params')} over {f.get('paired')} sees; "
                    f"{sum(added.values())} labelled cases added"
                )
    log(json.dumps([{k: r[k] for k in ("round", "cases_after")} for r in result["rounds"]]))
    return result
