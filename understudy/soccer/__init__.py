"""The soccer itself, as rcssserver describes it: the values every other layer speaks in.

- `field`: the field's size, its goals, the positions of its 55 flags and 4 lines, and the
  kicking reach;
- `angles`: degrees folded the way the server folds them;
- `scene`: what a player sees, as values: the seven object types, a seen object, a scene;
- `sides`: scenes named as a left-side viewer names them, whichever side the viewer plays on;
- `play_modes`: the play modes in which the match is under way.

Layer 0 of the core: imports nothing of Understudy (the standard library only).
"""
