"""The retrieval service: k-NN action queries over stored case bases (FastAPI)."""

from services.retrieval.app import create_app
from services.retrieval.settings import Settings

__all__ = ["Settings", "create_app"]
