"""The parameters rcssserver announces, with its defaults, and the param messages of each version.

The pitch simulates with these numbers and sends them in `server_param`, `player_param` and
`player_type` exactly as the real server does for the client's protocol version: positional
values in version 7, `(name value)` pairs sorted by name from version 8, each parameter only from
the version that introduced it. Numbers print the way a C++ stream prints a double (six
significant digits), so `0.006` stays `0.006` and `8000` stays `8000`.

>>> sp = ServerParams()
>>> sp["ball_decay"], sp["visible_angle"]
(0.94, 90)
>>> server_param_message(sp, 9).startswith('(server_param (audio_cut_dist 50)(auto_mode 1)')
True
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Final

from understudy.soccer.field import FIELD_LENGTH, FIELD_WIDTH

__all__ = [
    "LOGGER_VERSION",
    "MAX_VERSION",
    "MIN_VERSION",
    "ParamValue",
    "PlayerParams",
    "PlayerType",
    "ServerParams",
    "format_value",
    "hetero_player_types",
    "player_param_message",
    "player_type_message",
    "server_param_message",
    "type_field_names",
]

MIN_VERSION: Final = 7
MAX_VERSION: Final = 19
LOGGER_VERSION: Final = 999
"""The version rcssserver writes its game log's parameters at: all of them, a few (999) no
client is sent."""

ParamValue = int | float | str


def _words(text: str) -> tuple[str, ...]:
    return tuple(text.split())


# (name, rcssserver 19 default, protocol version that first sends it). half_time is in seconds
# (the server plays half_time * 10 cycles a half).
_SERVER_TABLE: Final[tuple[tuple[str, ParamValue, int], ...]] = (
    ("audio_cut_dist", 50, 7),
    ("auto_mode", 1, 9),
    ("back_dash_rate", 0.7, 13),
    ("back_passes", 1, 8),
    ("ball_accel_max", 2.7, 7),
    ("ball_decay", 0.94, 7),
    ("ball_rand", 0.05, 7),
    ("ball_size", 0.085, 7),
    ("ball_speed_max", 3, 7),
    ("ball_stuck_area", 3, 11),
    ("ball_weight", 0.2, 7),
    ("catch_ban_cycle", 5, 7),
    ("catch_probability", 1, 7),
    ("catchable_area_l", 1.2, 7),
    ("catchable_area_w", 1, 7),
    ("ckick_margin", 1, 7),
    ("clang_advice_win", 1, 7),
    ("clang_define_win", 1, 7),
    ("clang_del_win", 1, 8),
    ("clang_info_win", 1, 7),
    ("clang_mess_delay", 50, 7),
    ("clang_mess_per_cycle", 1, 7),
    ("clang_meta_win", 1, 7),
    ("clang_rule_win", 1, 8),
    ("clang_win_size", 300, 7),
    ("coach", 0, 7),
    ("coach_msg_file", "", LOGGER_VERSION),
    ("coach_port", 6001, 8),
    ("coach_w_referee", 0, 7),
    ("connect_wait", 40, 9),
    ("control_radius", 2, 7),
    ("dash_angle_step", 1, 13),
    ("dash_power_rate", 0.006, 7),
    ("dist_noise_rate", 0.0125, 19),
    ("drop_ball_time", 100, 7),
    ("effort_dec", 0.005, 7),
    ("effort_dec_thr", 0.3, 7),
    ("effort_inc", 0.01, 7),
    ("effort_inc_thr", 0.6, 7),
    ("effort_init", 1, 7),
    ("effort_min", 0.6, 7),
    ("extra_half_time", 100, 13),
    ("extra_stamina", 50, 12),
    ("fixed_teamname_l", "", 16),
    ("fixed_teamname_r", "", 16),
    ("focus_dist_noise_rate", 0.0125, 19),
    ("forbid_kick_off_offside", 1, 7),
    ("foul_cycles", 5, 14),
    ("foul_detect_probability", 0.5, 14),
    ("foul_exponent", 10, 14),
    ("free_kick_faults", 1, 8),
    ("freeform_send_period", 20, 8),
    ("freeform_wait_period", 600, 8),
    ("fullstate_l", 0, 7),
    ("fullstate_r", 0, 7),
    ("game_log_compression", 0, 8),
    ("game_log_dated", 1, 8),
    ("game_log_dir", "./", 8),
    ("game_log_fixed", 0, 8),
    ("game_log_fixed_name", "rcssserver", 8),
    ("game_log_version", 6, 8),
    ("game_logging", 1, 8),
    ("game_over_wait", 20, 9),
    ("goal_width", 14.02, 7),
    ("goalie_max_moves", 2, 7),
    ("golden_goal", 0, 14),
    ("half_time", 300, 7),
    ("hear_decay", 1, 7),
    ("hear_inc", 1, 7),
    ("hear_max", 1, 7),
    ("illegal_defense_dist_x", 16.5, 16),
    ("illegal_defense_duration", 20, 16),
    ("illegal_defense_number", 0, 16),
    ("illegal_defense_width", 40.32, 16),
    ("inertia_moment", 5, 7),
    ("keepaway", 0, 9),
    ("keepaway_length", 20, 9),
    ("keepaway_log_dated", 1, 9),
    ("keepaway_log_dir", "./", 9),
    ("keepaway_log_fixed", 0, 9),
    ("keepaway_log_fixed_name", "rcssserver", 9),
    ("keepaway_logging", 0, 9),
    ("keepaway_start", -1, 9),
    ("keepaway_width", 20, 9),
    ("kick_off_wait", 20, 9),
    ("kick_power_rate", 0.027, 7),
    ("kick_rand", 0.1, 7),
    ("kick_rand_factor_l", 1, 7),
    ("kick_rand_factor_r", 1, 7),
    ("kickable_margin", 0.7, 7),
    ("land_dist_noise_rate", 0.00125, 19),
    ("land_focus_dist_noise_rate", 0.00125, 19),
    ("landmark_file", "~/.rcssserver-landmark.xml", 8),
    ("log_date_format", "%Y%m%d%H%M%S-", 8),
    ("log_times", 0, 8),
    ("max_back_tackle_power", 0, 12),
    ("max_catch_angle", 90, 17),
    ("max_dash_angle", 180, 13),
    ("max_dash_power", 100, 13),
    ("max_goal_kicks", 3, 8),
    ("max_monitors", -1, LOGGER_VERSION),
    ("max_tackle_power", 100, 12),
    ("maxmoment", 180, 7),
    ("maxneckang", 90, 7),
    ("maxneckmoment", 180, 7),
    ("maxpower", 100, 7),
    ("min_catch_angle", -90, 17),
    ("min_dash_angle", -180, 13),
    ("min_dash_power", 0, 13),
    ("minmoment", -180, 7),
    ("minneckang", -90, 7),
    ("minneckmoment", -180, 7),
    ("minpower", -100, 7),
    ("nr_extra_halfs", 0, 9),
    ("nr_normal_halfs", 2, 9),
    ("offside_active_area_size", 2.5, 7),
    ("offside_kick_margin", 9.15, 7),
    ("olcoach_port", 6002, 8),
    ("old_coach_hear", 0, 7),
    ("pen_allow_mult_kicks", 1, 9),
    ("pen_before_setup_wait", 10, 9),
    ("pen_coach_moves_players", 1, 9),
    ("pen_dist_x", 42.5, 9),
    ("pen_max_extra_kicks", 5, 9),
    ("pen_max_goalie_dist_x", 14, 9),
    ("pen_nr_kicks", 5, 9),
    ("pen_random_winner", 0, 9),
    ("pen_ready_wait", 10, 9),
    ("pen_setup_wait", 70, 9),
    ("pen_taken_wait", 150, 9),
    ("penalty_shoot_outs", 0, 9),
    ("player_accel_max", 1, 7),
    ("player_decay", 0.4, 7),
    ("player_rand", 0.1, 7),
    ("player_size", 0.3, 7),
    ("player_speed_max", 1.05, 7),
    ("player_speed_max_min", 0.75, 12),
    ("player_weight", 60, 7),
    ("point_to_ban", 5, 8),
    ("point_to_duration", 20, 8),
    ("port", 6000, 8),
    ("prand_factor_l", 1, 7),
    ("prand_factor_r", 1, 7),
    ("profile", 0, 8),
    ("proper_goal_kicks", 0, 8),
    ("quantize_step", 0.1, 7),
    ("quantize_step_l", 0.01, 7),
    ("record_messages", 0, 8),
    ("recover_dec", 0.002, 7),
    ("recover_dec_thr", 0.3, 7),
    ("recover_init", 1, 9),
    ("recover_min", 0.5, 7),
    ("recv_step", 10, 7),
    ("red_card_probability", 0, 15),
    ("say_coach_cnt_max", 128, 7),
    ("say_coach_msg_size", 128, 7),
    ("say_msg_size", 10, 7),
    ("send_comms", 0, 8),
    ("send_step", 150, 7),
    ("send_vi_step", 100, 7),
    ("sense_body_step", 100, 7),
    ("side_dash_rate", 0.4, 13),
    ("simulator_step", 100, 7),
    ("slow_down_factor", 1, 7),
    ("slowness_on_top_for_left_team", 1, 8),
    ("slowness_on_top_for_right_team", 1, 8),
    ("stamina_capacity", 130600, 13),
    ("stamina_inc_max", 45, 7),
    ("stamina_max", 8000, 7),
    ("start_goal_l", 0, 7),
    ("start_goal_r", 0, 7),
    ("stopped_ball_vel", 0.01, 8),
    ("synch_micro_sleep", 1, 8),
    ("synch_mode", 0, 8),
    ("synch_offset", 60, 8),
    ("synch_see_offset", 0, 12),
    ("tackle_back_dist", 0, 8),
    ("tackle_cycles", 10, 8),
    ("tackle_dist", 2, 8),
    ("tackle_exponent", 6, 8),
    ("tackle_power_rate", 0.027, 8),
    ("tackle_rand_factor", 2, 14),
    ("tackle_width", 1.25, 8),
    ("team_actuator_noise", 0, 7),
    ("team_l_start", "", 9),
    ("team_r_start", "", 9),
    ("text_log_compression", 0, 8),
    ("text_log_dated", 1, 8),
    ("text_log_dir", "./", 8),
    ("text_log_fixed", 0, 8),
    ("text_log_fixed_name", "rcssserver", 8),
    ("text_logging", 1, 8),
    ("use_offside", 1, 7),
    ("verbose", 0, 8),
    ("visible_angle", 90, 7),
    ("visible_distance", 3, 7),
    ("wind_ang", 0, 7),
    ("wind_dir", 0, 7),
    ("wind_force", 0, 7),
    ("wind_none", 0, 7),
    ("wind_rand", 0, 7),
    ("wind_random", 0, 7),
)

# Version 7 sends values alone, in the order of the server's old binary struct; a few entries are
# derived values, not named parameters.
_SERVER_V7_ORDER: Final = _words(
    "goal_width inertia_moment player_size player_decay player_rand player_weight "
    "player_speed_max player_accel_max stamina_max stamina_inc_max recover_init recover_dec_thr "
    "recover_min recover_dec effort_init effort_dec_thr effort_min effort_dec effort_inc_thr "
    "effort_inc kick_rand team_actuator_noise prand_factor_l prand_factor_r kick_rand_factor_l "
    "kick_rand_factor_r ball_size ball_decay ball_rand ball_weight ball_speed_max ball_accel_max "
    "dash_power_rate kick_power_rate kickable_margin control_radius =control_radius_width "
    "maxpower minpower maxmoment minmoment maxneckmoment minneckmoment maxneckang minneckang "
    "visible_angle visible_distance wind_dir wind_force wind_ang wind_rand =kickable_area "
    "catchable_area_l catchable_area_w catch_probability goalie_max_moves ckick_margin "
    "offside_active_area_size wind_none wind_random say_coach_cnt_max say_coach_msg_size "
    "clang_win_size clang_define_win clang_meta_win clang_advice_win clang_info_win "
    "clang_mess_delay clang_mess_per_cycle =half_time_cycles simulator_step send_step recv_step "
    "sense_body_step =lcm_step say_msg_size hear_max hear_inc hear_decay catch_ban_cycle "
    "slow_down_factor use_offside forbid_kick_off_offside offside_kick_margin audio_cut_dist "
    "quantize_step quantize_step_l =-1 =-1 =-1 =-1 =-1 =-1 =-1 coach coach_w_referee "
    "old_coach_hear send_vi_step start_goal_l start_goal_r fullstate_l fullstate_r drop_ball_time"
)

_PLAYER_TABLE: Final[tuple[tuple[str, ParamValue, int], ...]] = (
    ("allow_mult_default_type", 0, 14),
    ("catchable_area_l_stretch_max", 1.3, 14),
    ("catchable_area_l_stretch_min", 1, 14),
    ("dash_power_rate_delta_max", 0, 7),
    ("dash_power_rate_delta_min", 0, 7),
    ("effort_max_delta_factor", -0.004, 7),
    ("effort_min_delta_factor", -0.004, 7),
    ("extra_stamina_delta_max", 50, 7),
    ("extra_stamina_delta_min", 0, 7),
    ("foul_detect_probability_delta_factor", 0, 14),
    ("inertia_moment_delta_factor", 25, 7),
    ("kick_power_rate_delta_max", 0, 14),
    ("kick_power_rate_delta_min", 0, 14),
    ("kick_rand_delta_factor", 1, 7),
    ("kickable_margin_delta_max", 0.1, 7),
    ("kickable_margin_delta_min", -0.1, 7),
    ("new_dash_power_rate_delta_max", 0.0008, 8),
    ("new_dash_power_rate_delta_min", -0.0012, 8),
    ("new_stamina_inc_max_delta_factor", -6000, 8),
    ("player_decay_delta_max", 0.1, 7),
    ("player_decay_delta_min", -0.1, 7),
    ("player_size_delta_factor", -100, 7),
    ("player_speed_max_delta_max", 0, 7),
    ("player_speed_max_delta_min", 0, 7),
    ("player_types", 18, 7),
    ("pt_max", 1, 7),
    ("random_seed", 1797132238, 8),
    ("stamina_inc_max_delta_factor", 0, 7),
    ("subs_max", 3, 7),
)

_PLAYER_V7_ORDER: Final = _words(
    "player_types subs_max pt_max player_speed_max_delta_min player_speed_max_delta_max "
    "stamina_inc_max_delta_factor player_decay_delta_min player_decay_delta_max "
    "inertia_moment_delta_factor dash_power_rate_delta_min dash_power_rate_delta_max "
    "player_size_delta_factor kickable_margin_delta_min kickable_margin_delta_max "
    "kick_rand_delta_factor extra_stamina_delta_min extra_stamina_delta_max "
    "effort_max_delta_factor effort_min_delta_factor"
)


def format_value(v: ParamValue) -> str:
    """A value as rcssserver prints it: `%g` doubles, plain integers, quoted strings.

    >>> format_value(0.0060), format_value(130600), format_value(125.09597), format_value('./')
    ('0.006', '130600', '125.096', '"./"')
    """
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, int):
        return str(v)
    return f"{v:g}"


class _Table(Mapping[str, ParamValue]):
    """A read-only name -> value table with the server's defaults and per-name versions."""

    _defaults: Mapping[str, ParamValue]
    _since: Mapping[str, int]

    def __init__(self, **overrides: ParamValue) -> None:
        unknown = set(overrides) - set(self._defaults)
        if unknown:
            raise KeyError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        self._values = MappingProxyType({**self._defaults, **overrides})

    def __getitem__(self, name: str) -> ParamValue:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def num(self, name: str) -> float:
        """A numeric parameter as a float."""
        v = self._values[name]
        if isinstance(v, str):
            raise TypeError(f"{name} is not a number")
        return float(v)

    def since(self, name: str) -> int:
        """The first protocol version whose param message carries `name`."""
        return self._since[name]

    def named_pairs(self, version: int) -> str:
        return "".join(
            f"({n} {format_value(self._values[n])})"
            for n in sorted(self._values)
            if self._since[n] <= version
        )


class ServerParams(_Table):
    """rcssserver's server parameters; keyword arguments override defaults (`half_time=30`)."""

    _defaults = MappingProxyType({n: v for n, v, _ in _SERVER_TABLE})
    _since = MappingProxyType({n: s for n, _, s in _SERVER_TABLE})

    def replace(self, **overrides: ParamValue) -> ServerParams:
        return ServerParams(**{**self._values, **overrides})

    @property
    def kickable_area(self) -> float:
        return self.num("player_size") + self.num("kickable_margin") + self.num("ball_size")

    @property
    def half_time_cycles(self) -> int:
        step = self.num("simulator_step") / self.num("slow_down_factor")
        return int(self.num("half_time") * 1000.0 / step + 0.5)

    def derived(self, name: str) -> ParamValue:
        """A version 7 positional value that is not a named parameter."""
        if name == "control_radius_width":
            return self.num("control_radius") - self.num("player_size")
        if name == "kickable_area":
            return self.kickable_area
        if name == "half_time_cycles":
            return self.half_time_cycles
        if name == "lcm_step":
            steps = [
                int(self.num(n))
                for n in (
                    "simulator_step",
                    "send_step",
                    "recv_step",
                    "sense_body_step",
                    "send_vi_step",
                )
            ]
            out = 1
            for s in steps:
                out = out * s // math.gcd(out, s)
            return out
        return int(name)


class PlayerParams(_Table):
    """rcssserver's player (heterogeneous type) parameters."""

    _defaults = MappingProxyType({n: v for n, v, _ in _PLAYER_TABLE})
    _since = MappingProxyType({n: s for n, _, s in _PLAYER_TABLE})


def server_param_message(sp: ServerParams, version: int) -> str:
    """The `server_param` message for a client of protocol `version`."""
    if version < 8:
        vals = [
            format_value(sp.derived(n[1:]) if n.startswith("=") else sp[n])
            for n in _SERVER_V7_ORDER
        ]
        return "(server_param " + " ".join(vals) + ")"
    return "(server_param " + sp.named_pairs(version) + ")"


def player_param_message(pp: PlayerParams, version: int) -> str:
    """The `player_param` message for a client of protocol `version`."""
    if version < 8:
        return "(player_param " + " ".join(format_value(pp[n]) for n in _PLAYER_V7_ORDER) + ")"
    return "(player_param " + pp.named_pairs(version) + ")"


_MAX_OBSERVATION: Final = math.hypot(FIELD_LENGTH, FIELD_WIDTH)


@dataclass(frozen=True, slots=True)
class PlayerType:
    """One heterogeneous player type: the body constants the physics and the vision use."""

    id: int
    player_speed_max: float
    stamina_inc_max: float
    player_decay: float
    inertia_moment: float
    dash_power_rate: float
    player_size: float
    kickable_margin: float
    kick_rand: float
    extra_stamina: float
    effort_max: float
    effort_min: float
    kick_power_rate: float = 0.027
    foul_detect_probability: float = 0.5
    catchable_area_l_stretch: float = 1.0
    unum_far_length: float = 20.0
    unum_too_far_length: float = 40.0
    team_far_length: float = _MAX_OBSERVATION
    team_too_far_length: float = _MAX_OBSERVATION
    player_max_observation_length: float = _MAX_OBSERVATION
    ball_vel_far_length: float = 20.0
    ball_vel_too_far_length: float = 40.0
    ball_max_observation_length: float = _MAX_OBSERVATION
    flag_chg_far_length: float = 20.0
    flag_chg_too_far_length: float = 40.0
    flag_max_observation_length: float = _MAX_OBSERVATION
    dist_noise_rate: float = 0.0125
    focus_dist_noise_rate: float = 0.0125
    land_dist_noise_rate: float = 0.00125
    land_focus_dist_noise_rate: float = 0.00125

    @classmethod
    def default(cls, sp: ServerParams) -> PlayerType:
        """Type 0: the server's own constants."""
        return cls(
            id=0,
            player_speed_max=sp.num("player_speed_max"),
            stamina_inc_max=sp.num("stamina_inc_max"),
            player_decay=sp.num("player_decay"),
            inertia_moment=sp.num("inertia_moment"),
            dash_power_rate=sp.num("dash_power_rate"),
            player_size=sp.num("player_size"),
            kickable_margin=sp.num("kickable_margin"),
            kick_rand=sp.num("kick_rand"),
            extra_stamina=sp.num("extra_stamina"),
            effort_max=sp.num("effort_init"),
            effort_min=sp.num("effort_min"),
            kick_power_rate=sp.num("kick_power_rate"),
            foul_detect_probability=sp.num("foul_detect_probability"),
        )

    def kickable_area(self, ball_size: float) -> float:
        """How far from the player's centre the ball's centre may be to be kicked."""
        return self.player_size + self.kickable_margin + ball_size


# The fields each version's player_type carries, in the server's order.
_TYPE_V8: Final = _words(
    "id player_speed_max stamina_inc_max player_decay inertia_moment "
    "dash_power_rate player_size kickable_margin kick_rand extra_stamina "
    "effort_max effort_min"
)
_TYPE_V14: Final = _words("kick_power_rate foul_detect_probability catchable_area_l_stretch")
_TYPE_V18: Final = _words(
    "unum_far_length unum_too_far_length team_far_length team_too_far_length "
    "player_max_observation_length ball_vel_far_length ball_vel_too_far_length "
    "ball_max_observation_length flag_chg_far_length flag_chg_too_far_length "
    "flag_max_observation_length"
)
# rcssserver 19 (heteroplayer.cpp, serverparam.cpp) sends its noise rates from protocol 19 on
_TYPE_V19: Final = _words(
    "dist_noise_rate focus_dist_noise_rate land_dist_noise_rate land_focus_dist_noise_rate"
)


def _type_fields(version: int) -> list[str]:
    names = list(_TYPE_V8)
    if version >= 14:
        names += _TYPE_V14
    if version >= 18:
        names += _TYPE_V18
    if version >= 19:
        names += _TYPE_V19
    return names


def player_type_message(pt: PlayerType, version: int) -> str:
    """The `player_type` message for one type."""
    names = _type_fields(version)
    if version < 8:
        return "(player_type " + " ".join(format_value(getattr(pt, n)) for n in names) + ")"
    return "(player_type " + "".join(f"({n} {format_value(getattr(pt, n))})" for n in names) + ")"


def hetero_player_types(
    sp: ServerParams, pp: PlayerParams, seed: int | None = None
) -> tuple[PlayerType, ...]:
    """Type 0 and `player_types - 1` random types drawn by the server's trade-off rules.

    Each draw trades one constant against another (faster decay for more inertia, a wider
    kickable margin for more kick noise, ...) and is redrawn until the type's real top speed lies
    between `player_speed_max_min` and its `player_speed_max`, as rcssserver does. The random
    generator is Python's, so the values differ from a real server's with the same seed.
    """
    rng = random.Random(int(pp.num("random_seed")) if seed is None else seed)
    base = PlayerType.default(sp)
    out = [base]

    def delta(lo_name: str, hi_name: str) -> float:
        lo, hi = pp.num(lo_name), pp.num(hi_name)
        return lo if lo == hi else rng.uniform(min(lo, hi), max(lo, hi))

    for type_id in range(1, int(pp.num("player_types"))):
        t = replace(base, id=type_id)
        for _ in range(1000):
            d = delta("player_speed_max_delta_min", "player_speed_max_delta_max")
            speed_max = base.player_speed_max + d
            d = delta("player_decay_delta_min", "player_decay_delta_max")
            decay = base.player_decay + d
            inertia = base.inertia_moment + d * pp.num("inertia_moment_delta_factor")
            d = delta("dash_power_rate_delta_min", "dash_power_rate_delta_max")
            size = base.player_size + d * pp.num("player_size_delta_factor")
            d = delta("new_dash_power_rate_delta_min", "new_dash_power_rate_delta_max")
            dpr = base.dash_power_rate + d
            stamina_inc = base.stamina_inc_max + d * pp.num("new_stamina_inc_max_delta_factor")
            d = delta("kickable_margin_delta_min", "kickable_margin_delta_max")
            margin = base.kickable_margin + d
            kick_rand = base.kick_rand + d * pp.num("kick_rand_delta_factor")
            d = delta("extra_stamina_delta_min", "extra_stamina_delta_max")
            extra = base.extra_stamina + d
            effort_max = base.effort_max + d * pp.num("effort_max_delta_factor")
            effort_min = base.effort_min + d * pp.num("effort_min_delta_factor")
            d = delta("kick_power_rate_delta_min", "kick_power_rate_delta_max")
            kpr = base.kick_power_rate + d
            foul = base.foul_detect_probability + d * pp.num("foul_detect_probability_delta_factor")
            stretch = delta("catchable_area_l_stretch_min", "catchable_area_l_stretch_max")
            if (
                min(speed_max, decay, dpr, size, stamina_inc, margin, effort_max, effort_min) <= 0
                or min(inertia, kick_rand, extra) < 0
            ):
                continue
            real_max = sp.num("maxpower") * dpr * effort_max / (1.0 - decay)
            if sp.num("player_speed_max_min") - 1e-10 < real_max < speed_max + 1e-10:
                t = PlayerType(
                    type_id,
                    speed_max,
                    stamina_inc,
                    decay,
                    inertia,
                    dpr,
                    size,
                    margin,
                    kick_rand,
                    extra,
                    effort_max,
                    effort_min,
                    kpr,
                    foul,
                    stretch,
                )
                break
        out.append(t)
    return tuple(out)


def type_field_names(version: int) -> tuple[str, ...]:
    """The field names of a `player_type` message in `version` (named versions)."""
    return tuple(_type_fields(version))
