"""Weight sets: one non-negative weight per object type, and optionally per context feature,
normalised together to sum 1.

The context features (`FEATURES`: body, play_mode, change, last_action, memory; see
`understudy.retrieve.features`) weigh 0 unless given, and a weight set whose features all weigh
0 is the very weight set of the seven types alone: every stored weight set, `--weights` string
and API payload means what it meant before there were features.

>>> w = Weights.parse("2,1,0,0,1,0,0")
>>> w.values
(0.5, 0.25, 0.0, 0.0, 0.25, 0.0, 0.0)
>>> w.to_mapping()["ball"]
0.5
>>> Weights.of([1e308] * 7).values[0] == 1 / 7
True
>>> Weights.parse("2,1,0,0,1,0,0,0,0,0,0,0") == w
True
>>> Weights.from_mapping({"ball": 1, "memory": 1}).feature_mapping()["memory"]
0.5
>>> w.feature_mapping()
{}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from understudy.soccer.scene import OBJECT_TYPES

__all__ = ["FEATURES", "TYPE_LABELS", "WEIGHT_LABELS", "Weights"]

TYPE_LABELS: tuple[str, ...] = tuple(t.label for t in OBJECT_TYPES)
FEATURES: Final[tuple[str, ...]] = ("body", "play_mode", "change", "last_action", "memory")
"""The context features a weight set may weigh besides the object types, in genome order."""
WEIGHT_LABELS: tuple[str, ...] = (*TYPE_LABELS, *FEATURES)


@dataclass(frozen=True, slots=True)
class Weights:
    """Seven weights in ObjectType order (ball, goal, flag, line, teammate, opponent, unknown),
    and the context features' (`FEATURES` order; `()` when every one is 0)."""

    values: tuple[float, ...]
    features: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if len(self.values) != len(OBJECT_TYPES):
            raise ValueError(
                f"a weight set has {len(OBJECT_TYPES)} weights, not {len(self.values)}"
            )
        if self.features and len(self.features) != len(FEATURES):
            raise ValueError(
                f"a weight set has {len(FEATURES)} feature weights, not {len(self.features)}"
            )
        every = (*self.values, *self.features)
        if any(not math.isfinite(v) or v < 0 for v in every):
            raise ValueError(f"weights must be finite and non-negative: {every}")
        if not any(self.features):
            object.__setattr__(self, "features", ())
        # the types' sum first, then the features': with no features, exactly the old total
        total = sum(self.values) + sum(self.features)
        if math.isinf(total):  # finite weights whose sum overflows: scale them down first
            top = max(every)
            object.__setattr__(self, "values", tuple(v / top for v in self.values))
            object.__setattr__(self, "features", tuple(v / top for v in self.features))
            total = sum(self.values) + sum(self.features)
        if total <= 0:
            raise ValueError("at least one weight must be positive")
        if not math.isclose(total, 1.0, rel_tol=0, abs_tol=1e-12):
            object.__setattr__(self, "values", tuple(v / total for v in self.values))
            object.__setattr__(self, "features", tuple(v / total for v in self.features))

    @classmethod
    def of(cls, values: Sequence[float]) -> Weights:
        """Weights from seven numbers, or twelve (the features' after the types'), normalised."""
        v = [float(x) for x in values]
        if len(v) == len(WEIGHT_LABELS):
            return cls(tuple(v[: len(OBJECT_TYPES)]), tuple(v[len(OBJECT_TYPES) :]))
        return cls(tuple(v))

    @classmethod
    def equal(cls) -> Weights:
        """Every type weighs the same (and no feature counts)."""
        return cls.of([1.0] * len(OBJECT_TYPES))

    @classmethod
    def from_mapping(cls, m: Mapping[str, float]) -> Weights:
        """Weights by type or feature label; missing ones weigh 0, unknown labels are an
        error."""
        unknown = set(m) - set(WEIGHT_LABELS)
        if unknown:
            raise ValueError(
                f"unknown object types or features {sorted(unknown)}; expected {WEIGHT_LABELS}"
            )
        return cls.of([float(m.get(label, 0.0)) for label in WEIGHT_LABELS])

    @classmethod
    def parse(cls, text: str) -> Weights:
        """Seven (or twelve, with the features) comma-separated numbers, or `equal`."""
        if text.strip() == "equal":
            return cls.equal()
        try:
            parts = [float(p) for p in text.split(",")]
        except ValueError:
            raise ValueError(
                f"weights: expected seven comma-separated numbers, got {text!r}"
            ) from None
        return cls.of(parts)

    @property
    def has_features(self) -> bool:
        """Whether any context feature weighs more than 0."""
        return bool(self.features)

    def as_array(self) -> npt.NDArray[np.float64]:
        return np.asarray(self.values, dtype=np.float64)

    def feature_array(self) -> npt.NDArray[np.float64]:
        """The features' weights, `FEATURES` order (zeros when none counts)."""
        return np.asarray(self.features or (0.0,) * len(FEATURES), dtype=np.float64)

    def to_mapping(self) -> dict[str, float]:
        return dict(zip(TYPE_LABELS, self.values, strict=True))

    def feature_mapping(self) -> dict[str, float]:
        """The features' weights by name; empty when none counts (so old shapes stay)."""
        return dict(zip(FEATURES, self.features, strict=True)) if self.features else {}

    def __str__(self) -> str:
        return ",".join(f"{v:.4g}" for v in (*self.values, *self.features))
