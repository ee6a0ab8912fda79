"""Reuse: from the retrieved neighbours to the command a player sends.

- `selection`: the paper's reuse, a majority vote over the neighbours' action kinds with the
  parameters of the nearest neighbour of that kind (or their mean);
- `agreement`: whether two commands have the same effect as the server executes them (kind, then
  arguments clipped to the server's bounds and within tolerance);
- `adaptation`: reuse that adapts: which scene attribute each action parameter follows, learned
  from the cases, and the retrieved parameter carried over relative to it.

Layer 5 of the core: imports `soccer`, `protocol`, `cases` and `retrieve`.
"""
