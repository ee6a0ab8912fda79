"""`python -m services.retrieval`: serve on UNDERSTUDY_HOST:UNDERSTUDY_PORT."""

from __future__ import annotations

from services.retrieval.serve import serve
from services.retrieval.settings import Settings

if __name__ == "__main__":
    serve(Settings())
