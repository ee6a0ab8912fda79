"""Report: what Understudy measured, for people to look at.

- `drawing`: pictures as SVG text: a case as its player saw it (the paper's Figure 1) and the
  charts (fitness, weights, confusion, precision/recall/F, action mix) the pages and the
  report share;
- `replay`: a match frame by frame from its game logs (and puppets' answers), and its compact
  JSON, which the browser's player (`/ui/matches`, the report) draws;
- `html`: the demo's self-contained `report.html`;
- `paper`: the paper's Tables 1-3 with our figures beside the paper's (`understudy paper`);
- `demo`: the demo's plan: its settings, its seven steps in words, the split it fits to a
  short match, and the tables and summaries of its figures.

Layer 9 of the core: imports every layer below it.
"""
