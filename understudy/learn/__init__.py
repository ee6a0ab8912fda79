"""Learn: the weight sets that make retrieval imitate well (the retain step of the cycle).

- `expert`: the weights a person who read each reference agent's code would choose;
- `ga`: the paper's genetic algorithm over the seven per-type weights;
- `tensor`: the per-type distance tensor of validation cases against a base, and batched k-NN
  over it, so a whole population's fitness is one matrix product;
- `sweep`: a categorical context feature's weight (the last action, the play mode), read off
  the held-out global F at every weight at once, exactly;
- `training`: one weight-learning run: split the cases, evolve on validation, score on test;
- `experiment`: the paper's weighting experiment, equal vs expert vs learned over seeded runs,
  with paired t-tests.

Layer 7 of the core: imports `soccer`, `protocol`, `cases`, `retrieve`, `reuse` and `evaluate`.
"""
