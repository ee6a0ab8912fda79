"""The practice pitch: rcssserver's rules, its senses and its player protocol on UDP.

- `params`: the server's parameters with their defaults, and the param messages of each version;
- `vision`: a world state in, one player's exact `see` out, as the server computes it;
- `sensors`: the body sense and the hear messages;
- `see_timer`: when rcssserver sends each player its sees (the see phase from its connection);
- `world`: the simulated match (physics, the players' commands, the referee), pure;
- `game_log`: the server's game logs (`.rcg` in ULG6 text, `.rcl`), as rcssserver 19 writes
  and names them;
- `server`: the pitch on UDP, a thin asyncio shell over a `World`.

Layer 2 of the core: imports `understudy.soccer` and `understudy.protocol`. It sits below the
cases because a player's log rebuilt from a game record replays the server's senses
(`understudy.cases.from_game` uses `vision`, `sensors` and `see_timer`).
"""
