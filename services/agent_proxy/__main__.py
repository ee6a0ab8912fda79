"""`python -m services.agent_proxy [record|shadow|play]`: settings from `UNDERSTUDY_PROXY_*`."""

from __future__ import annotations

import sys

from services.agent_proxy.app import run, run_process
from services.agent_proxy.settings import ProxySettings

if __name__ == "__main__":
    settings = ProxySettings()
    if len(sys.argv) > 1:
        settings = ProxySettings.model_validate({**settings.model_dump(), "mode": sys.argv[1]})
    run_process(run(settings))
