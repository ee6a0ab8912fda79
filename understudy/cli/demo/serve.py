"""Step 5, serve: two retrieval services on the one database, their indexes built."""

from __future__ import annotations

import secrets

import httpx

from services.processes import free_port
from understudy.cli.demo.processes import DemoFailed
from understudy.cli.demo.run import DemoRun
from understudy.report.demo import CASE_BASE, ORIGINALS

__all__ = ["serve"]


def serve(run: DemoRun) -> tuple[str, str]:
    run.step("serve")
    urls = []
    # two processes on the one database: the imitators' queries must come back inside
    # their cycle, and the shadow's must not queue in front of them
    for name in ("retrieval", "retrieval-shadow"):
        port = free_port()
        p = run.procs.start(
            name,
            ["serve", "retrieval", "--port", str(port), "--database-url", run.db],
            env={"UNDERSTUDY_ADMIN_TOKEN": secrets.token_urlsafe(24)},
        )
        url = f"http://127.0.0.1:{port}"
        run.procs.wait_http(p, url + "/healthz")
        # build the index before the match, so the first sees are answered in time
        r = httpx.post(
            url + "/retrieve",
            headers={"Authorization": f"Bearer {run.token}"},
            json={
                "case_base": CASE_BASE,
                "team": ORIGINALS,
                "see": "(see 0 ((b) 10 0) ((f c) 20 -3))",
            },
            timeout=300,
        )
        if r.status_code != 200:
            raise DemoFailed(f"the retrieval service answered {r.status_code}: {r.text}")
        urls.append(url)
    run.urls["retrieval"] = urls[0]
    run.say(
        f"retrieval service {urls[0]} (the imitators', and the pages at {urls[0]}/ui/)"
        f"; {urls[1]} (the shadow's); index of {CASE_BASE!r} built"
    )
    return urls[0], urls[1]
