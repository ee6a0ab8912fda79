"""Thin service shells over the Understudy core: retrieval, trainer, agent proxy."""
