"""Scene similarity, the reference: one pair of scenes at a time, written to be obviously right.

`type_distances(query, case)` gives one term per object type; a scene distance is their weighted
sum, `D = Σ_t w_t D_t`. Because the terms do not depend on the weights, the vectorised index and
the GA compute them once and reweigh for free. The vectorised index (`understudy.retrieve.index`) is
checked against this module.

Positions are egocentric Cartesian, `(r cos θ, r sin θ)`. Objects that carry a unique name (the
ball, goals, flags, lines) match by name; players match within their type (teammate, opponent,
unknown), greedily or optimally. Unnamed close objects `(F)`/`(G)` and objects sent without a
distance (low view quality) take no part.

Two forms (a setting, chosen by measurement; see `understudy evaluate`):

- `Form.SUMMED`, the paper's: `D_t` = Σ Euclidean distances of matched pairs + a penalty
  `p(r) = penalty / (1 + r / falloff)` for every object left unmatched on either side, `r` its
  distance from the viewer: a missing object close by costs more than one far away.
- `Form.BOUNDED`: each matched pair has similarity `1 / (1 + d)`; an unmatched object has
  similarity `1 - 1 / (1 + r / falloff)` (0 close by, towards 1 far away; `falloff=0` makes every
  unmatched object count 0); `D_t = 1 - mean similarity` over the pairs and unmatched objects of
  the type, and 0 when neither scene holds one. Every term lies in [0, 1], so no type can swamp
  the others by sheer count, which the summed form suffers from with 20-odd flags in view.
- `Form.MATCHED`: like BOUNDED, but the mean runs over the matched pairs alone, so objects seen
  on one side only do not dilute it; a type with no pair at all is at distance 1 when either
  scene holds one of it (0 when neither does).

Two more settings, described below with their measurements: the pair cost (`PairCost`: plain,
as above, capped, unranked: capped but the ball's, or sensor, the default: unranked with the
ball's gap at the server's resolution) and whether cases that differ from the query in presence
rank last.

The default, BOUNDED with a 10 m falloff, was chosen by measurement on the shared Krislet logs
(1-NN, greedy, the plain pair cost and no presence ranking; accuracy with equal / expert
weights; `understudy evaluate --form F --falloff X`):

| form, falloff      | g1-2 -> g3, all | g1: 9 -> 10th, all | g1-2 -> g3, 350 |
| ------------------ | --------------- | ------------------ | --------------- |
| summed 10/(1+r)    | 0.528 / 0.968   | 0.598 / 0.958      | 0.440 / 0.835   |
| summed 10/(1+r/10) | 0.602 / 0.864   | 0.608 / 0.922      | 0.514 / 0.731   |
| bounded, 0         | 0.766 / 0.931   | 0.832 / 0.946      | 0.672 / 0.830   |
| bounded, 1 m       | 0.680 / 0.992   | 0.678 / 0.996      | 0.465 / 0.890   |
| bounded, 10 m      | 0.824 / 0.984   | 0.878 / 0.978      | 0.575 / 0.843   |
| bounded, 30 m      | 0.815 / 0.967   | 0.872 / 0.960      | 0.632 / 0.810   |
| bounded, 100 m     | 0.796 / 0.944   | 0.844 / 0.946      | 0.647 / 0.839   |
| matched            | 0.764 / 0.931   | 0.846 / 0.946      | 0.668 / 0.830   |

(test sets: 3,000 game-3 cases; 500 cases of the tenth game-1 log; 3,000 game-3 cases.)

The bounded form beats the summed one everywhere. A falloff of 0 (every unmatched object costs
the same) suits equal weights on a small base, 1 m suits expert weights; 10 m, on the scale at
which the server starts hiding players' numbers (unum_far_length 20 m), is the one that does
well under every weighting and base size, so it is the default rather than either extreme.

A pair's cost does not depend on its objects' range, though an unmatched object's does: a ball
or goal seen 50 m away but missing from a case costs 0.17, the same object matched 5 m off
0.83, so near the ball a case that sees no goal beats every kick case (issue 15). Pair costs
that shrink with range were measured and rejected (side-relative names, games 1-2 -> g3: the
whole base, 3,000 random test cases, and every kick (55) and within-reach see (280) of game 3;
accuracy / kick recall / within-reach accuracy, 1-NN):

| pair cost, r̄ = (r_a + r_b) / 2               | expert weights      | equal weights       |
| -------------------------------------------- | ------------------- | ------------------- |
| d / (1 + d) (this module)                    | 0.961 / 0.05 / 0.63 | 0.803 / 0.02 / 0.66 |
| relative: d' = d / (1 + r̄ / falloff)         | 0.966 / 0.09 / 0.63 | 0.740 / 0.05 / 0.66 |
| capped: min(d/(1+d), (u(r_a) + u(r_b)) / 2)  | 0.983 / 0.45 / 0.69 | 0.763 / 0.35 / 0.58 |
| scaled: d/(1+d) · u(max(r_a, r_b))           | 0.978 / 0.62 / 0.81 | 0.720 / 0.02 / 0.10 |
| d'/(1+d') · u(min(r_a, r_b))                 | 0.951 / 0.47 / 0.76 | 0.735 / 0.60 / 0.83 |

(equal weights: 600 random test cases.) Under expert weights the capped and scaled costs help
accuracy and kicks; under equal weights every one loses 4-8 points of accuracy: the 20-odd far
flags and players, cheap to pair once their cost shrinks, outvote the ball. Of game 3's sees
with the ball within 1 m and the goal attacked in view, 43 are answered by a turn and 55 by a
kick (20 of the turns come right after a kick): kicking on every one of them would have a kick
precision of 0.56 there.

What did help under both weight sets, first measured with a throwaway engine and now the
default: presence first, then the capped cost (the ball's cap since lifted, below: `UNRANKED`).
`Similarity.presence`: cases whose `presence`
(which of the ball, `g l` and `g r` they see; the server reports these whenever they are in the
view cone, so presence is exact where positions are noisy) differs from the query's rank after
every case that agrees, whatever their distances (`knn_reference`; the distance itself is
unchanged). `Similarity.pair = PairCost.CAPPED`: a pair costs `min(d/(1+d), (u(r_a) + u(r_b)) / 2)`,
never more than leaving its two objects unmatched (the summed form: `min(d, (p(r_a) + p(r_b)) /
2)`). `presence=False, pair=PairCost.PLAIN` is the similarity before (`understudy evaluate
--pair plain --no-presence`). Measured with the index (`understudy evaluate`, seed 0, games 1-2
-> game 3; the whole base of 45,181 cases against all 15,004 game-3 cases, its 55 kicks
among them; each cell: accuracy, global F, kick recall, parameter agreement; "plain" is the
similarity before, "presence" and "capped" each alone, "both" the two):

| similarity | expert k=1         | expert k=5         | equal k=1          | equal k=5          |
| ---------- | ------------------ | ------------------ | ------------------ | ------------------ |
| plain      | .960 .656 .05 .924 | .958 .646 .02 .923 | .803 .526 .02 .716 | .791 .517 .02 .721 |
| presence   | .923 .810 .76 .895 | .921 .814 .71 .895 | .785 .628 .42 .747 | .792 .563 .15 .760 |
| capped     | .984 .773 .45 .954 | .984 .766 .24 .957 | .788 .628 .35 .762 | .777 .590 .27 .755 |
| both       | .984 .881 .82 .955 | .973 .861 .76 .946 | .812 .684 .40 .785 | .799 .627 .27 .774 |

and by the paper's protocol (a base of 350 cases, 3,000 test cases, 12 kicks among them):

| similarity | expert k=1         | expert k=5         | equal k=1          | equal k=5          |
| ---------- | ------------------ | ------------------ | ------------------ | ------------------ |
| plain      | .790 .500 .00 .720 | .713 .450 .00 .634 | .589 .365 .00 .497 | .532 .333 .00 .460 |
| presence   | .791 .628 .42 .760 | .752 .424 .00 .727 | .723 .415 .00 .687 | .720 .379 .00 .696 |
| capped     | .811 .575 .17 .786 | .774 .431 .00 .756 | .669 .366 .00 .651 | .708 .323 .00 .696 |
| both       | .804 .575 .17 .758 | .741 .395 .00 .729 | .690 .398 .00 .653 | .724 .361 .00 .698 |

On the whole base the two together beat the plain similarity on every figure; of the four
they are best or tied everywhere but expert k=5's accuracy and parameter agreement (capped
alone: .984 / .957) and equal k=1's kick recall (presence alone: .42). By the paper's protocol
they raise accuracy and parameter agreement at every setting and global F at all but expert
k=5 (.395 against .450); with 12 kicks in the test set its kick figures say little. On the 280
game-3 sees with the ball within reach (whole base, expert, k=1) accuracy went from .629 to
.857, kick precision from .06 to .60 and parameter agreement from .20 to .49.

Live it is mixed (`understudy bench play --players 5 --cycles 600 --matches 3 --fast
--no-baseline`, one case base per uniform number, expert weights, the built-in Krislet as each
imitator's puppet; before: the service run with `UNDERSTUDY_SIMILARITY_PAIR=plain
UNDERSTUDY_SIMILARITY_PRESENCE=false`; kind fidelity on the imitators' own sees): within reach
.64 over 412 sees before, .79 over 67 now (the imitators kick, 1.8 kicks a player against 0, and
scored 4 goals in 3 matches against 0), far and centred .77 -> .96, but far and off centre
.82 -> .41, so .86 -> .75 over all. Off centre Krislet turns to the ball; the imitator now
dashes. Offline it is the goals' part of presence, not the cap, that costs: with one player's
games 1-2 as the base and its game 3 as the test (Carleton 1 and 3, University 2 and 4;
expert, k=1), far-and-off-centre accuracy is .905 plain, .752 with presence alone, .946 with
the cap alone and .886 with both; with the ball's presence alone (goals left out of the code)
it is .898 (plain cost) and .946 (capped), but within reach falls back from .85 to .61 / .66.
Near the ball which goal a case sees is what tells a kick from a turn; far from it Krislet
looks at the ball alone, and ranking by the goals first keeps out the cases whose ball is where
the query's is.

Hence the rule `Similarity.presence`, `Presence.AT_BALL` by default: the ball's presence always
counts, the goals' only when the query's ball is within the server's kicking reach
(`soccer.field.KICKABLE_DISTANCE`, 1.085 m); `Presence.ALL` is the rule above, `Presence.NONE`
no ranking (True and False, as settings and stored jobs once said, read as ALL and NONE). On
the whole base, expert k=1: .987 .881 .82 .958 (ALL: .984 .881 .82 .955); equal k=1: .798 .665
.40 .773 (ALL: .812 .684 .40 .785). Live (the bench play above, the three rules in one session,
2 cores, load about 2): kind / kind-and-parameters fidelity over all .806 / .712 (ALL .803 /
.588, NONE .777 / .630); far and off centre .513 / .403 (ALL .465 / .279, NONE .482 / .345);
far and centred .991 (ALL .960); within reach .71 over 98 sees (ALL .76 over 42). Far and off
centre the imitator still dashes where Krislet turns.

Why, measured on the imitators' own sees (one fast match of 600 cycles, 5 imitators with their
puppets, `--aggregate`: 1,841 sees labelled with Krislet's answer, 615 of them far and off
centre, every one a turn; the same case bases, expert weights, k = 5, replayed offline: far and
off centre .545 / .457, as live): of the 280 sees answered by a dash, the query's ball was 26 m
away on average (12 m where right), and the neighbours' balls 12 m and 17 degrees from it. The
cap had flattened the ball's term: at 20 m it is reached 0.5 m off (the unmatched cost there,
0.33), at 40 m 0.25 m off, finer than the server's own resolution (1 degree is 0.35 m at 20 m; the
ball's distance comes in steps of about 10 %, 2 m there). On those 280 sees 96 % of the cases
that agree on presence had the ball term at the cap, so the goal decided: the nearest turn case
with the query's very ball direction (one existed for 93 % of the 615: the base does not lack
them) ranked 185th (median), its goal term .145 against the neighbour's .117, and the dash
cases, every one with the ball at 0 degrees, won.

`PairCost.UNRANKED`, the default until SENSOR (below): capped, but not the ball's pair where
presence ranks by the ball (`Similarity.capped`; every rule but `Presence.NONE`, under which it is
CAPPED). There no case without the ball competes with one that sees it, which is what the cap was
for, so the cap could only flatten the ball's term. The same replay: far and off centre .795 / .706
(capped .545 / .457), all sees .923 / .814 (.839 / .731); with each player's games 1-2 as the base
and its game 3 as the test (k = 5): .956 / .916 against .945 / .907, far and off centre .852
against .813, within reach .842 against .789 (76 sees). On the whole base (expert, k=1, one
session): .9875 .8815 .82 .9575 (CAPPED .9871 .8812 .82 .9580), equal k=1 on 3,000 test cases .870
.669 .25 .843 (CAPPED .782 .523 .08 .761); by the paper's protocol (350 cases, k=1) accuracy and
global F .842 .647 expert, .730 .410 equal (CAPPED .809 .573, .693 .396). Live (the bench play
above, both in one session): kind / kind-and-parameters .888 / .820 (CAPPED .784 / .716), far and
off centre .687 / .603 (.496 / .417). `--pair capped` is the rule before.

What is left, measured the same way: the dashes that remain (126 of the 615) answer a ball 1-3
degrees off (75 of them 1 degree) at about 13 m, from cases at the query's very range with the
ball at 0 degrees: in x, y a degree there (0.22 m) is much finer than a range step (1.3 m), so a
case one range step off but at the query's direction loses. Weighing one degree as one range
step of the server's (the lateral gap times 6, a throwaway replay, not this module) gave far and
off centre .912 on the live sees and .968 on game 3, but within reach .724 and kicks .50 (from
.842 / .75): the resolution of the ball is not what decides near it.

`PairCost.SENSOR` weighs the ball's gap at the server's own resolution, and no finer than its
0.1 m anywhere, so that near the ball it stays the x, y distance (`sensor_gap`). rcssserver
sends a movable object's range rounded in log steps of `quantize_step` (0.1: a step is (e^0.1 -
1) r, 2.1 m at 20 m) and then to 0.1 m, and every direction in whole degrees (0.35 m at 20 m).
The gap's part across the line of sight is scaled by the ratio of the two steps, each no finer
than 0.1 m, at the pair's mean range: 1 up to 0.95 m (the x, y distance: within reach nearly
nothing changes, 1.14 at 1.085 m), rising to 6.03 at 5.7 m and beyond, where a degree weighs one
range step. The gap stays in metres of the radial step, so it is never less than the x, y
distance: the ball's term is never flatter than under UNRANKED, the cap's failure above.
Otherwise SENSOR is UNRANKED (the same caps and presence). Two other scales of the same step
count were measured with a throwaway engine and lost (expert, k=5, the live sees below: far and
off centre .895 with a step worth 0.1 m everywhere, .957 with a step worth the lateral step,
.966 with the radial one, this; x, y .816): a gap that shrinks far off flattens the ball's term
as the cap did, and equal weights lose there to the other types (.319 and .423 against .503; x,
y .368). Goals and flags are left as they are: the server rounds a landmark's range in log steps
of `quantize_step_l`, 0.01, ten times finer, so in x, y their radial gaps are already no coarser
than their lateral ones (0.2 m against 0.35 m at 20 m).

Measured (`understudy evaluate --pair sensor` against `--pair unranked`, one session, games
1-2 -> game 3, the whole base; each cell: accuracy, global F, kick recall, parameter
agreement; expert on all 15,004 test cases, equal on 3,000):

| pair cost | expert k=1         | expert k=5         | equal k=1          | equal k=5          |
| --------- | ------------------ | ------------------ | ------------------ | ------------------ |
| unranked  | .988 .882 .82 .958 | .989 .886 .76 .963 | .870 .669 .25 .843 | .851 .708 .42 .824 |
| sensor    | .995 .886 .82 .965 | .995 .891 .76 .970 | .942 .761 .33 .915 | .926 .796 .50 .901 |

By situation (expert, k=1): far and off centre .971 -> .992 (3,875 sees), far and centred
.997 -> .999, within reach .857 -> .857 (280; k=5 .861 -> .861), kick precision .570 ->
.562 (one more kick answered where Krislet did not kick); equal k=1 within reach .782 -> .818 (55).
Replayed on the imitators' own sees (one fast match, 5 imitators with their puppets,
`run_rounds(rounds=1)`: 2,108 sees labelled with Krislet's answer, 861 far and off centre;
each player's base from its three games, expert, k=5): far and off centre .816 -> .966, all
.922 -> .983 (k=1: .894 -> .973); equal weights k=5 .368 -> .503.

SENSOR is the default since it won live on both venues and against both case bases, measured in
one session (`understudy bench play --players 5 --cycles 1000 --fast`, the service run with
`UNDERSTUDY_SIMILARITY_PAIR=unranked` and `=sensor`, the built-in Krislet as puppet, expert
weights: the ball alone; kind / kind and parameters, within reach kind / kind and parameters):

| base, venue, matches     | unranked                 | sensor                   |
| ------------------------- | ------------------------ | ------------------------ |
| built-in's, pitch, 3      | .960 / .957, .998 / .959 | .999 / .997, .998 / .974 |
| built-in's, rcssserver, 2 | .947 / .946, .996 / .974 | .986 / .984, 1.00 / .976 |
| shared, pitch, 3          | .932 / .878, .509 / .138 | .961 / .913, .777 / .151 |

("built-in's": one team base of the built-in Krislet's own logs, `--bases team --logs`;
"shared": the shared games, a base per player; rcssserver 19.0.0 with `--rcssserver`.)
(far and off centre .867 -> .996, .790 -> .939 and .829 -> .900; the first unranked run had 180
fallbacks, a build sharing the cores, .977 kind on its retrieved answers alone.) Within reach it
was behind once, on 53 sees, when the expert weights still gave the goal 0.4; it is ahead now.
Offline, with the ball-only expert weights, the two tie (games 1-2 -> game 3, the whole base,
k=1: accuracy .9970 / .9969, global F .886 / .882, one more kick answered where Krislet did not
kick, parameter agreement .965 / .964).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from understudy.soccer.field import KICKABLE_DISTANCE
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene, SeenObject

__all__ = [
    "PLAYER_TYPES",
    "PRESENCE_NAMES",
    "TIE",
    "Form",
    "Matching",
    "PairCost",
    "Presence",
    "Similarity",
    "accepted",
    "greedy_pairs",
    "optimal_pairs",
    "presence",
    "presence_accepted",
    "scene_distance",
    "sensor_gap",
    "type_distances",
]

PLAYER_TYPES = (ObjectType.TEAMMATE, ObjectType.OPPONENT, ObjectType.UNKNOWN)
NAMED_TYPES = (ObjectType.BALL, ObjectType.GOAL, ObjectType.FLAG, ObjectType.LINE)


class Matching(StrEnum):
    GREEDY = "greedy"
    OPTIMAL = "optimal"


class Form(StrEnum):
    SUMMED = "summed"
    BOUNDED = "bounded"
    MATCHED = "matched"


class PairCost(StrEnum):
    PLAIN = "plain"  # the form's cost of the distance alone
    CAPPED = "capped"  # never more than the mean of leaving the two unmatched
    UNRANKED = "unranked"  # capped, but not the ball where presence ranks by it (issue 15)
    SENSOR = "sensor"  # the default: unranked, the ball's gap at the server's resolution


class Presence(StrEnum):
    NONE = "none"  # no presence ranking
    ALL = "all"  # the ball's and both goals' presence, always
    AT_BALL = "at_ball"  # the goals' only when the query's ball is within kicking reach


PRESENCE_NAMES = ((ObjectType.BALL, "b"), (ObjectType.GOAL, "g l"), (ObjectType.GOAL, "g r"))
"""The objects whose presence `presence` codes, bit i for the i-th."""

_BALL_BIT, _ALL_BITS = 0b001, 0b111


@dataclass(frozen=True, slots=True)
class Similarity:
    """How two scenes are compared: the form, the player matching, the unmatched penalty, the
    pair cost, and whether cases that agree on `presence` rank first."""

    form: Form = Form.BOUNDED
    matching: Matching = Matching.GREEDY
    penalty: float = 10.0  # SUMMED only: the penalty of an unmatched object at the viewer
    falloff: float = 10.0  # the distance (m) at which the unmatched penalty has halved
    pair: PairCost = PairCost.SENSOR
    presence: Presence = Presence.AT_BALL

    def __post_init__(self) -> None:
        # settings read back from JSON come as plain strings, which `is` would never match;
        # presence was a bool once, and stored jobs and settings still say true or false
        if isinstance(self.presence, bool):
            object.__setattr__(self, "presence", Presence.ALL if self.presence else Presence.NONE)
        kinds = (("form", Form), ("matching", Matching), ("pair", PairCost), ("presence", Presence))
        for name, kind in kinds:
            try:
                object.__setattr__(self, name, kind(getattr(self, name)))
            except ValueError:
                raise ValueError(f"{name} must be one of {[str(v) for v in kind]}") from None
        if not (math.isfinite(self.penalty) and self.penalty >= 0):
            raise ValueError("penalty must be finite and non-negative")
        if not (math.isfinite(self.falloff) and self.falloff >= 0):
            raise ValueError("falloff must be finite and non-negative")

    def unmatched_cost(self, r: float) -> float:
        """What leaving an object at distance r unmatched costs, in the form's units."""
        if self.form is Form.SUMMED:
            return self.penalty / (1.0 + r / self.falloff) if self.falloff > 0 else self.penalty
        return 1.0 / (1.0 + r / self.falloff) if self.falloff > 0 else 1.0

    def capped(self, t: ObjectType) -> bool:
        """Whether the pairs of objects of type t are capped: under UNRANKED, every type's but
        the ball's when presence ranks by the ball (then no case without it competes, and the
        cap would only flatten the ball's term; see the module docstring)."""
        if self.pair in (PairCost.UNRANKED, PairCost.SENSOR):
            return t != ObjectType.BALL or self.presence is Presence.NONE
        return self.pair is PairCost.CAPPED

    def for_type(self, t: ObjectType) -> Similarity:
        """The similarity the objects of type t are compared by (their pairs capped or not)."""
        if self.pair in (PairCost.UNRANKED, PairCost.SENSOR):
            return replace(self, pair=PairCost.CAPPED if self.capped(t) else PairCost.PLAIN)
        return self

    def sensor(self, t: ObjectType) -> bool:
        """Whether the pairs of objects of type t are d metres apart by `sensor_gap` rather than
        in x, y: the ball's under SENSOR."""
        return self.pair is PairCost.SENSOR and t == ObjectType.BALL

    def pair_cost(self, d: float, r_a: float, r_b: float) -> float:
        """What matching two objects d metres apart, at r_a and r_b from their viewers, costs,
        in the form's units."""
        c = d if self.form is Form.SUMMED else d / (1.0 + d)
        if self.pair is not PairCost.PLAIN:  # UNRANKED's exceptions: `for_type`
            return min(c, (self.unmatched_cost(r_a) + self.unmatched_cost(r_b)) / 2.0)
        return c


RANGE_STEP = math.exp(0.1) - 1.0
"""The relative step of a movable object's range (ball, players): the server rounds its log in
steps of `quantize_step`, 0.1, then the range to 0.1 m (rcssserver `calcQuantDist`)."""
DIRECTION_STEP = math.radians(1.0)
"""The step of every direction in a see: whole degrees."""
DISTANCE_STEP = 0.1
"""The finest step of any range in a see (metres)."""


def sensor_gap(d: float, r_a: float, r_b: float) -> float:
    """The gap between two objects d metres apart (x, y), at r_a and r_b from their viewers,
    weighed at the server's resolution of a movable object: the lateral part of d (across the
    line of sight) counts in the server's direction steps as the radial part (along it) counts
    in its range steps, each step no finer than the 0.1 m of a range, and steps are metres of
    the radial one. Up close (a mean range up to 0.95 m) both steps are 0.1 m and this is d;
    from 5.7 m on a degree weighs as much as a range step (2.1 m at 20 m where it is 0.35 m
    across); never less than d (a radial step is never finer than a lateral one), so the ball's
    term is never flatter than in x, y.

    >>> round(sensor_gap(0.5, 0.8, 0.8), 6)  # within reach: the x, y distance
    0.5
    >>> round(sensor_gap(0.349, 20.0, 20.0) / 0.349, 2)  # 1 degree at 20 m: one range step
    6.03
    """
    dr = abs(r_a - r_b)
    lateral2 = max(0.0, d * d - dr * dr)  # d² = dr² + the chord's part across the line of sight
    r = (r_a + r_b) / 2.0
    scale = max(DISTANCE_STEP, RANGE_STEP * r) / max(DISTANCE_STEP, DIRECTION_STEP * r)
    return math.sqrt(dr * dr + lateral2 * scale * scale)


Point = tuple[float, float]


def _xy(o: SeenObject) -> Point:
    assert o.distance is not None
    a = math.radians(o.direction)
    return (o.distance * math.cos(a), o.distance * math.sin(a))


def _usable(o: SeenObject) -> bool:
    return o.distance is not None and (o.type.is_player or o.named)


TIE = 1e-9
"""Metres: greedy matching takes candidates this close to the nearest one as equally near."""


def greedy_pairs(a: list[SeenObject], b: list[SeenObject]) -> list[tuple[int, int]]:
    """Greedy matching: a's objects by distance to the viewer (ties: message order), each taking
    the nearest unmatched object of b (ties: the one nearer the viewer, then message order).

    Ties are common, not a curiosity: positions come on the server's grid (0.1 m, whole degrees),
    so two players at the same range and mirrored bearings about a third are equally far from it,
    and which of the two rounds nearer depends on how the distance is computed. Candidates within
    `TIE` of the nearest count as equal, which makes the rule the same for every implementation.

    >>> from understudy.protocol import parse_see
    >>> s = parse_see('(see 0 ((p) 5 0) ((p) 10 0))')
    >>> t = parse_see('(see 0 ((p) 9 0))')
    >>> greedy_pairs(list(s.objects), list(t.objects))
    [(0, 0)]
    """
    order_a = sorted(range(len(a)), key=lambda i: (a[i].distance, i))
    order_b = sorted(range(len(b)), key=lambda j: (b[j].distance, j))
    pb = {j: _xy(b[j]) for j in order_b}
    free = list(order_b)
    pairs = []
    for i in order_a:
        if not free:
            break
        x, y = _xy(a[i])
        dist = {j: math.hypot(x - pb[j][0], y - pb[j][1]) for j in free}
        nearest = min(dist.values())
        best = next(j for j in free if dist[j] <= nearest + TIE)
        free.remove(best)
        pairs.append((i, best))
    return pairs


def optimal_pairs(
    a: list[SeenObject], b: list[SeenObject], sim: Similarity
) -> list[tuple[int, int]]:
    """Minimum-cost matching where leaving an object unmatched costs its penalty (padded
    assignment: each object may pair with a dummy of its own at its unmatched cost)."""
    m, n = len(a), len(b)
    if m == 0 or n == 0:
        return []
    big = 1e12
    cost = np.zeros((m + n, n + m))
    pa, pb = [_xy(o) for o in a], [_xy(o) for o in b]
    for i in range(m):
        for j in range(n):
            d = math.hypot(pa[i][0] - pb[j][0], pa[i][1] - pb[j][1])
            cost[i, j] = sim.pair_cost(d, a[i].distance or 0.0, b[j].distance or 0.0)
    cost[:m, n:] = big
    cost[m:, :n] = big
    for i in range(m):
        cost[i, n + i] = sim.unmatched_cost(a[i].distance or 0.0)
    for j in range(n):
        cost[m + j, j] = sim.unmatched_cost(b[j].distance or 0.0)
    rows, cols = linear_sum_assignment(cost)
    return sorted((int(i), int(j)) for i, j in zip(rows, cols, strict=True) if i < m and j < n)


Pair = tuple[float, float, float]  # a matched pair: its distance and its objects' ranges


def _pair_similarity(sim: Similarity, pair: Pair) -> float:
    d, r_a, r_b = pair
    if sim.pair is not PairCost.PLAIN:
        return 1.0 - sim.pair_cost(d, r_a, r_b)
    return 1.0 / (1.0 + d)


def _term(sim: Similarity, pairs: list[Pair], unmatched_r: list[float]) -> float:
    if sim.form is Form.SUMMED:
        return sum(sim.pair_cost(*p) for p in pairs) + sum(
            sim.unmatched_cost(r) for r in unmatched_r
        )
    if sim.form is Form.MATCHED:
        if not pairs:
            return 1.0 if unmatched_r else 0.0
        return 1.0 - sum(_pair_similarity(sim, p) for p in pairs) / len(pairs)
    count = len(pairs) + len(unmatched_r)
    if count == 0:
        return 0.0
    s = sum(_pair_similarity(sim, p) for p in pairs)
    s += sum(1.0 - sim.unmatched_cost(r) for r in unmatched_r)
    return 1.0 - s / count


def _named(scene: Scene, t: ObjectType) -> dict[str, SeenObject]:
    out: dict[str, SeenObject] = {}
    for o in scene.objects:
        if o.type == t and _usable(o) and o.name not in out:
            out[o.name] = o
    return out


def type_distances(
    query: Scene, case: Scene, sim: Similarity = Similarity()
) -> npt.NDArray[np.float64]:
    """The seven per-type distance terms between two scenes (ObjectType order)."""
    out = np.zeros(len(OBJECT_TYPES))
    for t in NAMED_TYPES:
        st, gap = sim.for_type(t), sim.sensor(t)
        qa, ca = _named(query, t), _named(case, t)
        pairs: list[Pair] = []
        unmatched: list[float] = []
        for name, o in qa.items():
            c = ca.get(name)
            if c is None:
                unmatched.append(o.distance or 0.0)
            else:
                (x1, y1), (x2, y2) = _xy(o), _xy(c)
                r_a, r_b = o.distance or 0.0, c.distance or 0.0
                d = math.hypot(x1 - x2, y1 - y2)
                pairs.append((sensor_gap(d, r_a, r_b) if gap else d, r_a, r_b))
        unmatched.extend(c.distance or 0.0 for name, c in ca.items() if name not in qa)
        out[t] = _term(st, pairs, unmatched)
    for t in PLAYER_TYPES:
        a = [o for o in query.objects if o.type == t and _usable(o)]
        b = [o for o in case.objects if o.type == t and _usable(o)]
        ij = greedy_pairs(a, b) if sim.matching is Matching.GREEDY else optimal_pairs(a, b, sim)
        pairs = []
        for i, j in ij:
            (x1, y1), (x2, y2) = _xy(a[i]), _xy(b[j])
            pairs.append((math.hypot(x1 - x2, y1 - y2), a[i].distance or 0.0, b[j].distance or 0.0))
        used_a = {i for i, _ in ij}
        used_b = {j for _, j in ij}
        unmatched = [o.distance or 0.0 for i, o in enumerate(a) if i not in used_a]
        unmatched += [o.distance or 0.0 for j, o in enumerate(b) if j not in used_b]
        out[t] = _term(sim, pairs, unmatched)
    return out


def scene_distance(
    query: Scene, case: Scene, weights: npt.ArrayLike, sim: Similarity = Similarity()
) -> float:
    """The weighted distance between two scenes: Σ_t w_t D_t."""
    return float(np.dot(np.asarray(weights, dtype=np.float64), type_distances(query, case, sim)))


def presence(scene: Scene) -> int:
    """Which of the ball and the two goals (`PRESENCE_NAMES`) the scene sees, one bit each."""
    code = 0
    for bit, (t, name) in enumerate(PRESENCE_NAMES):
        if name in _named(scene, t):
            code |= 1 << bit
    return code


def accepted(code: int, ball: float | None, rule: Presence) -> int:
    """The presence codes that rank first for a query of presence `code` whose ball is `ball`
    metres away (None: unseen) under `rule`, as 8 bits: bit c set when code c agrees."""
    if rule is Presence.NONE:
        mask = 0
    elif rule is Presence.ALL or (ball is not None and ball <= KICKABLE_DISTANCE):
        mask = _ALL_BITS
    else:
        mask = _BALL_BIT
    return sum(1 << c for c in range(8) if c & mask == code & mask)


def presence_accepted(scene: Scene, rule: Presence) -> int:
    """`accepted` for a query scene: its presence code and its ball's distance."""
    ball = _named(scene, ObjectType.BALL).get("b")
    return accepted(presence(scene), None if ball is None else ball.distance, rule)
