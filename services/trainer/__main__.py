"""`python -m services.trainer`: the API on UNDERSTUDY_HOST:UNDERSTUDY_PORT plus workers."""

from __future__ import annotations

from services.trainer.serve import serve
from services.trainer.settings import Settings

if __name__ == "__main__":
    serve(Settings())
