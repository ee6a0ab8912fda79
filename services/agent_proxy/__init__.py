"""The agent proxy: record, shadow and play over asyncio UDP (DESIGN §5)."""

from services.agent_proxy.app import run
from services.agent_proxy.settings import ProxySettings

__all__ = ["ProxySettings", "run"]
