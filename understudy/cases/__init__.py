"""Cases in: what a player saw and did, read from its logs and from a match's game record.

- `case`: a case (a scene and the command that answered it) and a player's identity;
- `context`: what the player knew beside the see (body sense, play mode, last action, memory
  of the ball and goals out of view), kept up from the message stream by one tracker;
- `limits`: the caps on what reading one log may cost (bytes, line length, lines), enforced
  while it streams: every log from elsewhere is read through them;
- `lsf`: `.lsf` logs, one raw protocol message a line, read and written;
- `logpipe`: `.lsf` logs written by a process of their own, fed through a pipe;
- `pairing`: cases from a log, each command paired with the most recent see before it;
- `pace`: how often the original acts, the cycles between its body commands;
- `rcg`, `rcl`: rcssserver's game log and command log, streamed;
- `from_game`: each player's `.lsf` rebuilt from a match's `.rcg` and `.rcl`;
- `compare_sees`: how faithfully a rebuilt log reproduces a recorded one;
- `game_summary`: a real match's summary from its `.rcg` and `.rcl`, in the pitch summary's
  shape.

Layer 3 of the core: imports `soccer`, `protocol` and `pitch` (whose senses `from_game`
replays).
"""
