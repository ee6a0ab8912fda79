"""Weight sets: one non-negative weight per object type, normalised to sum 1.

>>> w = Weights.parse("2,1,0,0,1,0,0")
>>> w.values
(0.5, 0.25, 0.0, 0.0, 0.25, 0.0, 0.0)
>>> w.to_mapping()["ball"]
0.5
>>> Weights.of([1e308] * 7).values[0] == 1 / 7
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from understudy.soccer.scene import OBJECT_TYPES

__all__ = ["TYPE_LABELS", "Weights"]

TYPE_LABELS: tuple[str, ...] = tuple(t.label for t in OBJECT_TYPES)


@dataclass(frozen=True, slots=True)
class Weights:
    """Seven weights in ObjectType order (ball, goal, flag, line, teammate, opponent, unknown)."""

    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.values) != len(OBJECT_TYPES):
            raise ValueError(
                f"a weight set has {len(OBJECT_TYPES)} weights, not {len(self.values)}"
            )
        if any(not math.isfinite(v) or v < 0 for v in self.values):
            raise ValueError(f"weights must be finite and non-negative: {self.values}")
        total = sum(self.values)
        if math.isinf(total):  # finite weights whose sum overflows: scale them down first
            top = max(self.values)
            object.__setattr__(self, "values", tuple(v / top for v in self.values))
            total = sum(self.values)
        if total <= 0:
            raise ValueError("at least one weight must be positive")
        if not math.isclose(total, 1.0, rel_tol=0, abs_tol=1e-12):
            object.__setattr__(self, "values", tuple(v / total for v in self.values))

    @classmethod
    def of(cls, values: Sequence[float]) -> Weights:
        """Weights from seven numbers, normalised."""
        return cls(tuple(float(v) for v in values))

    @classmethod
    def equal(cls) -> Weights:
        """Every type weighs the same."""
        return cls.of([1.0] * len(OBJECT_TYPES))

    @classmethod
    def from_mapping(cls, m: Mapping[str, float]) -> Weights:
        """Weights by type label; missing types weigh 0, unknown labels are an error."""
        unknown = set(m) - set(TYPE_LABELS)
        if unknown:
            raise ValueError(f"unknown object types {sorted(unknown)}; expected {TYPE_LABELS}")
        return cls.of([float(m.get(label, 0.0)) for label in TYPE_LABELS])

    @classmethod
    def parse(cls, text: str) -> Weights:
        """Seven comma-separated numbers, or `equal`."""
        if text.strip() == "equal":
            return cls.equal()
        try:
            parts = [float(p) for p in text.split(",")]
        except ValueError:
            raise ValueError(
                f"weights: expected seven comma-separated numbers, got {text!r}"
            ) from None
        return cls.of(parts)

    def as_array(self) -> npt.NDArray[np.float64]:
        return np.asarray(self.values, dtype=np.float64)

    def to_mapping(self) -> dict[str, float]:
        return dict(zip(TYPE_LABELS, self.values, strict=True))

    def __str__(self) -> str:
        return ",".join(f"{v:.4g}" for v in self.values)
