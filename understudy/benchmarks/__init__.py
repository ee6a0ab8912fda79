"""Benchmarks: each prints figures next to a plain reference measured in the same run.

Every benchmark `understudy bench ...` runs lives here, one module each:

- `wakeup`: the machine's own latency floor (how late a sleeping process wakes), run beside
  the latency benchmarks and reported with their tails;
- `parse`: see messages parsed per second, the fast parser against the reference;
- `retrieval`: k-NN latency from 10,000 to 1,000,000 cases, against the reference similarity;
- `ga`: the paper's full GA protocol, against direct k-NN fitness;
- `importing`: cases per second into the database, against a plain insert;
- `serve`: the retrieval service under a match's load and flat out;
- `flood`: one team flooding `/retrieve/batch` beside another team's single queries, the
  single client's latency alone and beside the flood, and what the flood was refused;
- `proxy`: the delay the record proxy adds, against a direct round trip and a bare relay;
- `udp_flood`: the record proxy flooded from many source ports and by a hoarder: whether a
  real player still joins, the reflection to a forged source, and what the flood costs in
  memory and on disk;
- `play`: imitation matches on the pitch or a real rcssserver (real time, or fast), and the
  original team in the same setting: latency, live fidelity from puppets, see phases and
  fallbacks by phase, and match-level figures per team (kicks toward the own goal too);
- `servers`: the servers those matches are played on: the practice pitch or a real rcssserver
  started for the match, behind one interface;
- `dagger`: rounds of play with puppets, import of the labelled sees, and play again (DAgger),
  each round's live fidelity.

Timings are never asserted in tests; the tests here check that the figures are computed right.
A shell beside `understudy.cli`: it may import the whole core, the store and the services
(`serve`, `proxy` and `play` start them as processes).
"""
