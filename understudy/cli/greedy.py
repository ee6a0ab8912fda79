"""`--train a b c` on the command line: options that take every value up to the next option.

Click options take one value per flag; the experiment's interface lists several logs after one
flag. `spread` rewrites `--train a b --test c` to `--train a --train b --test c` before parsing.

>>> spread(["experiment", "--train", "a", "b", "--test", "c", "--runs", "2"], {"--train", "--test"})
['experiment', '--train', 'a', '--train', 'b', '--test', 'c', '--runs', '2']
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

__all__ = ["GREEDY_OPTIONS", "spread"]

GREEDY_OPTIONS = frozenset({"--train", "--test"})


def spread(argv: Sequence[str], greedy: Collection[str] = GREEDY_OPTIONS) -> list[str]:
    """Repeat a greedy option's flag before each of the values that follow it."""
    out: list[str] = []
    current: str | None = None
    for i, arg in enumerate(argv):
        if arg == "--":
            out.extend(argv[i:])
            break
        if arg.startswith("-"):
            current = arg if arg in greedy else None
            out.append(arg)
            continue
        if current is not None and out[-1] != current:
            out.append(current)
        out.append(arg)
    return out
