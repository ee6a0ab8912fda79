"""Request and response bodies of the retrieval service, with OpenAPI examples."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import (
    AwareDatetime,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StringConstraints,
    Tag,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from services.conformance import Integer, PresenceRule, RequestBody
from understudy.cases.context import REMEMBERED, CaseContext
from understudy.retrieve.similarity import Matching, PairCost
from understudy.retrieve.weights import FEATURES, TYPE_LABELS, WEIGHT_LABELS
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse, Selection, Vote
from understudy.soccer.field import FLAGS, GOALS, LINES
from understudy.soccer.scene import ObjectType, Scene, SeenObject

__all__ = [
    "ActionOut",
    "BatchRequest",
    "BatchResponse",
    "CaseBaseCreate",
    "CaseBaseDetailOut",
    "CaseBaseOut",
    "FileReportOut",
    "ImportOut",
    "Label",
    "Name",
    "NeighbourOut",
    "ObjectIn",
    "Problem",
    "Query",
    "RetrieveRequest",
    "RetrieveResponse",
    "RetrieveSceneRequest",
    "RetrieveSeeRequest",
    "SceneIn",
    "SceneQuery",
    "SeeQuery",
    "TeamCreate",
    "TeamName",
    "TeamOut",
    "TokenCreate",
    "TokenListed",
    "TokenOut",
    "UploadOut",
    "WeightList",
    "WeightMap",
    "WeightSetIn",
    "WeightSetOut",
]

# Every name (team, case base, weight set, job) in a body, a path or a query is one of these,
# checked before anything reaches the database: Postgres refuses NUL in text and values longer
# than their column, which came back as a 500.
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$"
_NAME_DOC = "letters, digits, `_`, `.` and `-`, starting with a letter or digit"
Name = Annotated[
    str,
    StringConstraints(min_length=1, max_length=128, pattern=NAME_PATTERN),
    Field(description=_NAME_DOC),
]
TeamName = Annotated[
    str,
    StringConstraints(min_length=1, max_length=64, pattern=NAME_PATTERN),
    Field(description=_NAME_DOC),
]
# free text that is stored (a token's label, a job id): no control characters (NUL above all)
_TEXT_PATTERN = r"^[^\x00-\x1f\x7f]*$"
Label = Annotated[str, StringConstraints(max_length=128, pattern=_TEXT_PATTERN)]
_LABEL_TYPE = {t.label: t for t in ObjectType}
_NAMES: dict[ObjectType, frozenset[str]] = {
    ObjectType.BALL: frozenset({"b"}),
    ObjectType.GOAL: frozenset({*GOALS, "G"}),
    ObjectType.FLAG: frozenset({*FLAGS, "F"}),
    ObjectType.LINE: frozenset(LINES),
}
_PLAYER_NAMES = frozenset({"p", "P"})
# ... and as the schema's alternatives, one per kind of object (`ObjectIn` checks the same)
_NAMES_BY_TYPE: list[Any] = [
    *(
        {"properties": {"type": {"const": t.label}, "name": {"enum": sorted(names)}}}
        for t, names in _NAMES.items()
    ),
    {
        "properties": {
            "type": {"enum": [label for label, t in _LABEL_TYPE.items() if t.is_player]},
            "name": {"enum": sorted(_PLAYER_NAMES)},
        }
    },
]
Finite = Field(allow_inf_nan=False)

SEE_EXAMPLE = (
    "(see 12 ((b) 5.5 -3 0.1 0) ((g r) 40.4 12) ((f c) 20.1 -8) "
    '((p "Carleton" 3) 10 20) ((p "University") 30 -40))'
)
WEIGHTS_EXAMPLE: list[Any] = [0.4, 0.18, 0.0, 0.05, 0.37, 0.0, 0.0]


# What `understudy.retrieve.weights.Weights` takes, told to the schema (Weights checks it, its
# errors naming the rule): seven numbers (twelve with the context features), or numbers by type
# or feature label; none below 0, one above.
_WEIGHT: dict[str, Any] = {"type": "number", "minimum": 0}
WeightList = Annotated[
    list[float],
    WithJsonSchema(
        {
            "anyOf": [
                {
                    "type": "array",
                    "items": _WEIGHT,
                    "minItems": n,
                    "maxItems": n,
                    "contains": {"type": "number", "exclusiveMinimum": 0},
                }
                for n in (len(TYPE_LABELS), len(WEIGHT_LABELS))
            ],
            "description": f"seven numbers ({', '.join(TYPE_LABELS)}), or twelve: those and "
            f"the context features' ({', '.join(FEATURES)})",
        }
    ),
]
WeightMap = Annotated[
    dict[str, float],
    WithJsonSchema(
        {
            "type": "object",
            "propertyNames": {"enum": list(WEIGHT_LABELS)},
            "additionalProperties": _WEIGHT,
            "anyOf": [
                {"required": [t], "properties": {t: {"exclusiveMinimum": 0}}} for t in WEIGHT_LABELS
            ],
        }
    ),
]


class Problem(BaseModel):
    """An error: what was wrong."""

    detail: Any = Field(examples=["no case base 'krislet'"])


class ObjectIn(RequestBody):
    """One seen object, as the see message gives it (egocentric polar, degrees, metres)."""

    model_config = ConfigDict(
        json_schema_extra={
            "anyOf": _NAMES_BY_TYPE,
            "examples": [
                {"type": "ball", "name": "b", "distance": 5.5, "direction": -3},
                {
                    "type": "teammate",
                    "name": "p",
                    "distance": 10,
                    "direction": 20,
                    "team": "Carleton",
                    "unum": 3,
                },
            ],
        },
    )

    type: Literal["ball", "goal", "flag", "line", "teammate", "opponent", "unknown"]
    name: str = Field(max_length=16, description="b, g r, f c, l t, ... or p for players")
    distance: float | None = Field(None, ge=0, le=1000, allow_inf_nan=False)
    direction: float = Field(ge=-360, le=360, allow_inf_nan=False)
    dist_change: float | None = Field(None, allow_inf_nan=False)
    dir_change: float | None = Field(None, allow_inf_nan=False)
    body_dir: float | None = Field(None, allow_inf_nan=False)
    head_dir: float | None = Field(None, allow_inf_nan=False)
    point_dir: float | None = Field(None, allow_inf_nan=False)
    team: str | None = Field(None, max_length=64)
    unum: Integer | None = Field(None, ge=1, le=99)
    goalie: bool = False
    close: bool = False

    @model_validator(mode="after")
    def _known_name(self) -> ObjectIn:
        t = _LABEL_TYPE[self.type]
        allowed = _PLAYER_NAMES if t.is_player else _NAMES[t]
        if self.name not in allowed:
            raise ValueError(f"{self.name!r} is not the name of a {self.type}")
        return self

    def seen(self) -> SeenObject:
        return SeenObject(
            _LABEL_TYPE[self.type],
            self.name,
            self.distance,
            self.direction,
            self.dist_change,
            self.dir_change,
            self.body_dir,
            self.head_dir,
            self.team,
            self.unum,
            self.goalie,
            self.close,
            self.point_dir,
        )


class SceneIn(RequestBody):
    time: Integer = Field(0, ge=0, le=10**9)
    objects: list[ObjectIn] = Field(min_length=1, max_length=256)

    def scene(self) -> Scene:
        return Scene(self.time, tuple(o.seen() for o in self.objects))


_SIDE_DOC = (
    "the viewer's side, l or r: the scene's goals, flags and lines are then named as a left-side "
    "player names them (for r every l/r and t/b swapped, so `g l` is always the viewer's own "
    "goal), as the case base's cases are; leave it out only where the case base's logs had no "
    "init reply either"
)


class BodyIn(RequestBody):
    """The latest body sense; each value left out is unknown."""

    stamina: float | None = Field(None, ge=0, le=1e6, allow_inf_nan=False)
    speed: float | None = Field(None, ge=0, le=100, allow_inf_nan=False)
    head_angle: float | None = Field(None, ge=-360, le=360, allow_inf_nan=False)
    view_mode: str | None = Field(
        None, max_length=32, pattern=r"^[a-z]+( [a-z]+)?$", examples=["high normal"]
    )


class RememberedIn(RequestBody):
    name: Literal["b", "g l", "g r"] = Field(
        description="the ball or a goal (named as the viewer's side names them)"
    )
    distance: float = Field(ge=0, le=1000, allow_inf_nan=False)
    direction: float = Field(ge=-360, le=360, allow_inf_nan=False)
    age: Integer = Field(ge=0, le=1 << 20, description="sees since it was last seen")


class ContextIn(RequestBody):
    """What the player knew beside the see (`understudy.cases.context`): what the context
    features (`body`, `play_mode`, `last_action`, `memory` weights) compare; left out, the
    empty context."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "body": {"stamina": 7600, "speed": 0.4, "head_angle": 0,
                             "view_mode": "high normal"},
                    "play_mode": "play_on",
                    "last_action": "(dash 100)",
                    "memory": [{"name": "b", "distance": 12.2, "direction": 40, "age": 3}],
                }
            ]
        },
    )  # fmt: skip

    body: BodyIn | None = None
    play_mode: str | None = Field(None, max_length=64, pattern=r"^[A-Za-z0-9_]+$")
    last_action: str | None = Field(
        None, max_length=64, description="the last action command sent", examples=["(dash 100)"]
    )
    memory: list[RememberedIn] = Field(
        default_factory=list,
        max_length=len(REMEMBERED),
        description="the ball and goals out of view: where each was last seen, how long ago",
    )

    def context(self) -> CaseContext:
        """The context (ValueError where `last_action` is no action command)."""
        return CaseContext.from_json(self.model_dump())


_CONTEXT_DOC = "what the player knew beside the see, for the context features"


class SceneQuery(RequestBody):
    """A scene as JSON objects (each player's type says whose side it is on)."""

    scene: SceneIn
    side: Literal["l", "r"] | None = Field(None, description=_SIDE_DOC)
    context: ContextIn | None = Field(None, description=_CONTEXT_DOC)

    @model_validator(mode="before")
    @classmethod
    def _no_team(cls, data: Any) -> Any:
        if isinstance(data, dict) and "team" in data:
            raise ValueError("`team` goes with `see`; in `scene`, give each player's type")
        return data


class SeeQuery(RequestBody):
    """A scene as the raw see text, with the viewer's team name."""

    see: str = Field(min_length=1, max_length=16_384, examples=[SEE_EXAMPLE])
    team: str | None = Field(
        None,
        min_length=1,
        max_length=64,
        description="the viewer's team: tells teammates from opponents",
        examples=["Carleton"],
    )
    side: Literal["l", "r"] | None = Field(None, description=_SIDE_DOC, examples=["l"])
    context: ContextIn | None = Field(None, description=_CONTEXT_DOC)


def _query_kind(v: Any) -> str | None:
    if isinstance(v, SceneQuery | SeeQuery):
        return "scene" if isinstance(v, SceneQuery) else "see"
    if not isinstance(v, dict):
        return "see"  # not an object: that variant's error says so
    scene, see = "scene" in v, "see" in v
    return None if scene == see else ("scene" if scene else "see")


# Exactly one of the two, in the schema (`oneOf` of two closed objects) as in the validation
_ONE_SCENE = Discriminator(
    _query_kind,
    custom_error_type="one_scene",
    custom_error_message="give exactly one of `scene` (JSON objects) and `see` (raw text)",
)
Query = Annotated[Annotated[SceneQuery, Tag("scene")] | Annotated[SeeQuery, Tag("see")], _ONE_SCENE]


class _Settings(RequestBody):
    case_base: Name = Field(examples=["krislet"])
    k: Integer = Field(5, ge=1, le=64)
    matching: Matching = Field(default=Matching.GREEDY, strict=False)
    pair: PairCost | None = Field(
        default=None,
        strict=False,
        description="a matched pair's cost, `unranked` (capped, but not the ball's where presence"
        " ranks by it), `sensor` (unranked, the ball's gap weighed at the server's resolution),"
        " `capped` or `plain`; the service's setting when left out",
    )
    presence: PresenceRule | None = Field(
        default=None,
        description="whether cases that differ from the query in seeing the ball or a goal rank"
        " after the others: `all`, `at_ball` (the goals count only with the ball within kicking"
        " reach) or `none` (true and false: `all` and `none`); the service's setting when left"
        " out",
    )
    weights: Name | WeightList | WeightMap | None = Field(
        None,
        description="a stored weight set's name, seven numbers (ball, goal, flag, line,"
        " teammate, opponent, unknown; twelve with the context features body, play_mode,"
        " change, last_action, memory), or numbers by type or feature; equal weights when left"
        " out",
        examples=["paper", WEIGHTS_EXAMPLE],
    )
    selection: Selection = Field(default=Selection.NEAREST, strict=False)
    vote: Vote = Field(
        Vote.RANKED,
        strict=False,
        description="`ranked`: the nearest of k neighbours votes k, the next k - 1, ..., equal"
        " distances sharing their ranks' mean (the majority where all are as near); `majority`:"
        " one vote each (the paper)",
    )
    reuse: Reuse = Field(
        Reuse.ADAPTED,
        strict=False,
        description="`adapted`: each parameter carried over relative to the scene attribute it"
        " follows (learned of the case base); `verbatim`: the neighbour's numbers (the paper)",
    )
    neck: NeckReuse = Field(
        NeckReuse.VERBATIM,
        strict=False,
        description="under adapted reuse, the `turn_neck` of the `extras`: `verbatim`, the turn"
        " the reused case sent; `aimed`, the turn that reaches the head angle the case's turn"
        " ended at (from the query's `context.body.head_angle`)",
    )

    @field_validator("weights")
    @classmethod
    def _weights_shape(cls, v: Any) -> Any:
        if isinstance(v, list) and len(v) not in (len(TYPE_LABELS), len(WEIGHT_LABELS)):
            raise ValueError(
                f"seven weights ({', '.join(TYPE_LABELS)}), or twelve with the context "
                f"features ({', '.join(FEATURES)}), not {len(v)}"
            )
        if isinstance(v, list | dict):
            values = v if isinstance(v, list) else list(v.values())
            for x in values:
                if x != x or x in (float("inf"), float("-inf")):
                    raise ValueError("weights must be finite numbers")
        return v


class RetrieveSceneRequest(_Settings, SceneQuery):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "case_base": "krislet",
                    "scene": {
                        "time": 12,
                        "objects": [
                            {"type": "ball", "name": "b", "distance": 5.5, "direction": -3},
                            {"type": "flag", "name": "f c", "distance": 20.1, "direction": -8},
                        ],
                    },
                    "k": 3,
                }
            ]
        },
    )


class RetrieveSeeRequest(_Settings, SeeQuery):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "case_base": "krislet",
                    "see": SEE_EXAMPLE,
                    "team": "Carleton",
                    "k": 5,
                    "matching": "greedy",
                    "weights": WEIGHTS_EXAMPLE,
                    "selection": "nearest",
                }
            ]
        },
    )


RetrieveRequest = Annotated[
    Annotated[RetrieveSceneRequest, Tag("scene")] | Annotated[RetrieveSeeRequest, Tag("see")],
    _ONE_SCENE,
]


class BatchRequest(_Settings):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "case_base": "krislet",
                    "k": 5,
                    "queries": [
                        {"see": SEE_EXAMPLE, "team": "Carleton"},
                        {
                            "scene": {
                                "objects": [
                                    {"type": "ball", "name": "b", "distance": 3, "direction": 10}
                                ]
                            }
                        },
                    ],
                }
            ]
        },
    )

    queries: list[Query] = Field(min_length=1, max_length=1024)


class ActionOut(BaseModel):
    kind: str = Field(examples=["dash"])
    args: list[float | str] = Field(examples=[[60.0]])
    command: str = Field(examples=["(dash 60.0)"], description="the text to send the server")


class NeighbourOut(BaseModel):
    case_id: int
    distance: float
    kind: str
    args: list[float | str]


class _Answer(BaseModel):
    action: ActionOut
    extras: list[str] = Field(
        default_factory=list,
        examples=[["(turn_neck 30.0)", "(change_view wide)"]],
        description="the commands to send beside `action` in the same datagram: those the"
        " nearest neighbour of the action's kind sent beside its own (neck, view, attention,"
        " say), as texts; empty for a case base imported under another pairing than answer",
    )
    neighbours: list[NeighbourOut]


class RetrieveResponse(_Answer):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "action": {"kind": "dash", "args": [60.0], "command": "(dash 60.0)"},
                    "extras": [],
                    "neighbours": [
                        {"case_id": 17, "distance": 0.12, "kind": "dash", "args": [60.0]}
                    ],
                    "case_base_version": 3,
                    "elapsed_ms": 0.8,
                }
            ]
        }
    )

    case_base_version: int
    elapsed_ms: float


class BatchResponse(BaseModel):
    results: list[_Answer]
    case_base_version: int
    elapsed_ms: float


class TeamCreate(RequestBody):
    name: TeamName


class TeamOut(BaseModel):
    id: int
    name: str


class TokenCreate(RequestBody):
    label: Label = ""
    expires_at: AwareDatetime | None = Field(
        None,
        strict=False,
        description="when the token stops working (with its offset); never when left out",
    )

    @field_validator("expires_at")
    @classmethod
    def _in_the_future(cls, v: datetime | None) -> datetime | None:
        if v is not None and v <= datetime.now(UTC):
            raise ValueError("expires_at must be in the future")
        return v


class TokenListed(BaseModel):
    id: int = Field(description="what `DELETE /admin/teams/{team}/tokens/{id}` revokes")
    label: str
    created_at: datetime
    expires_at: datetime | None
    revoked_at: datetime | None


class TokenOut(BaseModel):
    id: int = Field(description="what `DELETE /admin/teams/{team}/tokens/{id}` revokes")
    team: str
    token: str = Field(description="shown once; only its hash is stored")
    expires_at: datetime | None


class CaseBaseCreate(RequestBody):
    model_config = ConfigDict(json_schema_extra={"examples": [{"name": "krislet"}]})
    name: Name


class CaseBaseOut(BaseModel):
    name: str
    version: int
    cases: int
    created_at: datetime
    updated_at: datetime


class ImportOut(BaseModel):
    id: int
    file_name: str
    sha256: str
    size: int
    player: str | None
    cases: int
    sees: int
    commands: int
    malformed: int
    errors: list[str]
    created_at: datetime


class RuleOut(BaseModel):
    kind: str
    arg: int = Field(description="which numeric argument of the command")
    attribute: str = Field(description="target:quantity", examples=["b:direction"])
    label: str = Field(examples=["ball direction"])
    slope: float
    intercept: float
    cases: int = Field(description="cases of this kind the rule explains")
    support: int = Field(description="cases of this kind")
    share: float


class AdaptationOut(BaseModel):
    version: int = Field(description="the case base version it was learned of")
    rules: list[RuleOut]


class PaceOut(BaseModel):
    every: int = Field(
        description="the original's pace: an imitator sends at most one body command every"
        " this many cycles, answering its latest see (`proxy play --pace auto`); 1: every see",
        examples=[2],
    )
    gaps: dict[str, int] = Field(
        description="how many of the original's consecutive body commands were how many cycles"
        " apart, over the imported logs (pace: their lower quartile); logs imported before"
        " gaps were kept add none",
        examples=[{"1": 120, "2": 2400, "3": 60}],
    )
    steady: bool = Field(
        False,
        description="the original keeps its pace in at least three gaps of four, as a timer"
        " does: an imitator acts when its time comes, answering its latest see again if no new"
        " one came (`proxy play --pace auto`)",
    )


class CaseBaseDetailOut(CaseBaseOut):
    kinds: dict[str, int] = Field(description="cases per action kind", examples=[{"dash": 9}])
    imports: list[ImportOut]
    adaptation: AdaptationOut | None = Field(
        None,
        description="what adapted reuse learned of the cases (at the first retrieval after an"
        " import); null until then",
    )
    pace: PaceOut = Field(description="how often the original acted, from its logs")


class FileReportOut(BaseModel):
    file_name: str
    status: Literal["imported", "skipped", "failed"]
    sha256: str
    size: int
    player: str | None
    cases: int
    sees: int
    commands: int
    malformed: int
    errors: list[str]
    message: str
    import_id: int | None


class UploadOut(BaseModel):
    case_base: CaseBaseOut
    files: list[FileReportOut]


class WeightSetIn(RequestBody):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"weights": WEIGHTS_EXAMPLE, "origin": "expert"},
                {
                    "weights": {"ball": 1, "goal": 0.5},
                    "origin": "trainer",
                    "job_id": "7",
                    "metrics": {"accuracy": 0.81},
                },
            ]
        },
    )

    weights: WeightList | WeightMap = Field(
        description="seven numbers in type order (twelve with the context features), or numbers"
        " by type or feature (missing ones weigh 0)"
    )
    origin: Literal["equal", "expert", "trainer"] = "expert"
    job_id: Annotated[str, StringConstraints(max_length=64, pattern=_TEXT_PATTERN)] | None = None
    metrics: dict[str, float] | None = None

    @field_validator("weights")
    @classmethod
    def _finite(cls, v: Any) -> Any:
        return _Settings._weights_shape(v)

    @field_validator("metrics")
    @classmethod
    def _finite_metrics(cls, v: dict[str, float] | None) -> dict[str, float] | None:
        if v is not None and any(x != x or abs(x) == float("inf") for x in v.values()):
            raise ValueError("metrics must be finite numbers")
        return v


class WeightSetOut(BaseModel):
    name: str
    weights: dict[str, float]
    origin: str
    job_id: str | None
    metrics: dict[str, Any] | None
    updated_at: datetime


MATCH_ID_PATTERN = r"^[0-9a-f]{32}$"
MatchId = Annotated[
    str,
    StringConstraints(min_length=32, max_length=32, pattern=MATCH_ID_PATTERN),
    Field(description="a match's id, as `POST /matches` answered it", examples=["0" * 32]),
]


class MatchOut(BaseModel):
    """An uploaded match: its teams and score as its game log ends, and what came with it."""

    id: str = Field(examples=["3f2a9c0d5e6b4a1f8c7d6e5f4a3b2c1d"])
    file_name: str = Field(examples=["20261218192018-Krislet_4-vs-Sparring_5.rcg"])
    label: str = Field(examples=["imitators against Sparring"])
    left: str
    right: str
    score: list[int] = Field(description="left, right", min_length=2, max_length=2)
    cycles: int
    players: int
    commands: bool = Field(description="whether a command log (.rcl) came with it")
    originals: bool = Field(description="whether puppets' aggregate logs came with it")
    size: int = Field(description="bytes uploaded, all files")
    replay_bytes: int = Field(description="the replay's JSON, uncompressed")
    created_at: datetime
