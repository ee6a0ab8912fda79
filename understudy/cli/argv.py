"""Options that take several values (`--train A.lsf B.lsf ...`), which click does not parse,
and old spellings of options that have changed.

Before click sees the arguments, `--train A B C` becomes `--train A --train B --train C` for the
options listed in MULTI_VALUE; each such option is then a plain repeatable click option. An
option in ALIASES becomes what it stands for.

>>> expand_multi_value(["evaluate", "--train", "a", "b", "--k", "1", "--test", "c"])
['evaluate', '--train', 'a', '--train', 'b', '--k', '1', '--test', 'c']
>>> expand_aliases(["evaluate", "--no-presence", "--k", "1"])
['evaluate', '--presence', 'none', '--k', '1']
"""

from __future__ import annotations

__all__ = [
    "ALIASES",
    "MULTI_VALUE",
    "NECK_HELP",
    "PRESENCE_HELP",
    "expand_aliases",
    "expand_multi_value",
]

MULTI_VALUE = frozenset({"--train", "--test"})

# presence ranking was a flag (--presence/--no-presence) before it became a rule
ALIASES = {"--no-presence": ("--presence", "none")}

PRESENCE_HELP = (
    "cases that differ from the query in seeing the ball or a goal rank last: all, at_ball (the "
    "goals count only with the ball within kicking reach) or none (--no-presence)"
)

NECK_HELP = (
    "a reused answer's turn_neck: verbatim (the turn as the case sent it), or aimed (the turn to "
    "the head angle the case's turn ended at)"
)


def expand_aliases(argv: list[str]) -> list[str]:
    """Replace each old spelling in ALIASES by what it stands for."""
    out: list[str] = []
    for i, arg in enumerate(argv):
        if arg == "--":
            out.extend(argv[i:])
            break
        out.extend(ALIASES.get(arg, (arg,)))
    return out


def expand_multi_value(argv: list[str]) -> list[str]:
    """Repeat a multi-value option's flag before each of its values."""
    out: list[str] = []
    current: str | None = None
    for i, arg in enumerate(argv):
        if arg == "--":
            out.extend(argv[i:])
            break
        if arg in MULTI_VALUE:
            current = arg
            out.append(arg)
            continue
        if arg.startswith("-"):
            current = None
        elif current is not None and out[-1] != current:
            out.append(current)
        out.append(arg)
    return out
