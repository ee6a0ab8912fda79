"""Retrieve: how near two scenes are, and the k cases nearest a new one.

- `weights`: a weight set, one non-negative weight per object type and optionally per context
  feature, normalised to sum 1 (a plain value the similarity takes; `understudy.learn` learns
  them);
- `features`: the context features (body sense, play mode, change values, last action,
  memory) as distance terms in [0, 1]: the reference, and a case base's table of them;
- `similarity`: the reference similarity, one pair of scenes at a time, obviously right;
- `knn`: the reference k nearest neighbours (one case at a time), ties to the case stored first;
- `index`: the case base in a compact structure of arrays, scanned by the fused kernel of
  `index_kernel` (Numba); the same answers as the reference;
- `index_numpy`: the plain NumPy index, kept as a second oracle;
- `cost`: what a request of many queries costs, estimated before it runs (the service's
  budget).

Layer 4 of the core: imports `soccer`, `protocol` and `cases`.
"""
