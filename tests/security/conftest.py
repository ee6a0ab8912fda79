"""The attacks of the hardening issue, each a test: the retrieval service's fixtures (an app on
each database, an in-process client, teams with tokens) are shared with its own tests."""

from tests.services.retrieval.conftest import app, client, make_team, settings

__all__ = ["app", "client", "make_team", "settings"]
