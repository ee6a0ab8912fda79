"""Thin service shells over the Understudy core: retrieval, trainer, agent proxy.

Each is transport, configuration and lifecycle; the logic they need lives in `understudy`.
They import the core and the store, and the shared helpers here (`keepalive`, `processes`,
`workers`), never each other.
"""
