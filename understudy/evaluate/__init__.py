"""Evaluate: how faithful an imitation is (the paper's yardstick, the revise step of the cycle).

- `metrics`: accuracy, per-action precision, recall and F, the global F, the confusion matrix;
- `situations`: the situation a see is in, by what it shows of the ball (what live fidelity is
  broken down by);
- `conflicts`: cases whose inputs are the same but whose actions differ, and which context a
  see does not show explains them (the sign of a player with state);
- `phases`: a player's see phase read off a match's records, the schedule under which its
  commands are best explained by what it saw (for `logs from-game`);
- `offline`: the paper's evaluation on logs: a base drawn from training logs, test cases from
  others, k-NN and action selection on each, scored; and cross-validation over logs;
- `own_goal`: kicks toward the player's own goal, for one kick and over a log.

Layer 6 of the core: imports `soccer`, `protocol`, `cases`, `retrieve` and `reuse`.
"""
