"""Play: players in a match, the ones to imitate and the imitators' own logic.

- `agents`: the reference agents (Krislet, ChaseBall, LineRun, SquareRun, a two-role team) and
  the UDP client that plays any of them against the pitch or a real rcssserver;
- `live`: imitation during a match, what the agent proxy does that is not transport: the cycle
  clock, the safe command, kick-off moves, the imitators' stats and the shadow's score;
- `fidelity`: live fidelity, the imitator's command for each of its own sees against the one
  the original (a puppet fed the same messages) sent, overall and by situation;
- `compare`: teams compared at match level over several matches (goals with a 95 % interval,
  action mix, play near the ball, distance to it, kicks, live fidelity);
- `match`: a whole match in one process: the pitch, both teams' agents, their logs.

Layer 8 of the core: imports every layer below it (`soccer` up to `learn`).
"""
