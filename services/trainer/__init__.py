"""The trainer service: GA weight-learning jobs over stored case bases (FastAPI + workers)."""

from services.trainer.app import create_app
from services.trainer.settings import Settings

__all__ = ["Settings", "create_app"]
