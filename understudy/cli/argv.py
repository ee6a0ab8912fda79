"""Options that take several values (`--train A.lsf B.lsf ...`), which click does not parse.

Before click sees the arguments, `--train A B C` becomes `--train A --train B --train C` for the
options listed in MULTI_VALUE; each such option is then a plain repeatable click option.

>>> expand_multi_value(["evaluate", "--train", "a", "b", "--k", "1", "--test", "c"])
['evaluate', '--train', 'a', '--train', 'b', '--k', '1', '--test', 'c']
"""

from __future__ import annotations

__all__ = ["MULTI_VALUE", "expand_multi_value"]

MULTI_VALUE = frozenset({"--train", "--test"})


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
