"""Reuse: from the retrieved neighbours to the command a player sends.

- `selection`: the paper's reuse, a majority vote over the neighbours' action kinds with the
  parameters of the nearest neighbour of that kind (or their mean).

Layer 5 of the core: imports `soccer`, `protocol`, `cases` and `retrieve`.
"""
