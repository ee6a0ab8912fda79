"""The param messages against what a real rcssserver 19 sent, version by version."""

from __future__ import annotations

import re

import pytest

from tests.conftest import shared_path
from understudy.pitch.params import (
    PlayerParams,
    ServerParams,
    hetero_player_types,
    player_param_message,
    player_type_message,
    server_param_message,
    type_field_names,
)
from understudy.protocol import PlayerType, ServerParam, parse_message

SAMPLES = {7: "v7_TeamA_1.txt", 9: "v9_TeamA_2.txt", 15: "v15_TeamA_3.txt", 19: "v19_TeamA_4.txt"}


def sample_messages(version: int) -> list[str]:
    path = shared_path("protocol-samples", SAMPLES[version])
    return [line.split(None, 2)[2].strip() for line in path.read_text().splitlines()]


def first(msgs: list[str], kind: str) -> str:
    return next(m for m in msgs if m.startswith(f"({kind} "))


# The sample server ran with half_time 30 s; everything else is rcssserver 19's default.
SAMPLE_SERVER = ServerParams(half_time=30)


@pytest.mark.parametrize("version", sorted(SAMPLES))
def test_server_and_player_param_equal_the_real_server(version: int) -> None:
    msgs = sample_messages(version)
    assert server_param_message(SAMPLE_SERVER, version) == first(msgs, "server_param")
    assert player_param_message(PlayerParams(), version) == first(msgs, "player_param")


_V19_ONLY = ("dist_noise_rate", "focus_dist_noise_rate", "land_dist_noise_rate")
_V19_ONLY += ("land_focus_dist_noise_rate",)


def test_version_18_gets_the_version_19_params_less_the_noise_rates() -> None:
    # rcssserver 19 sends the four noise rates from protocol 19 on: 196 server_param and 26
    # player_type fields to a v18 player (Pyrus2D), 200 and 30 to a v19 one (the sample)
    msgs = sample_messages(19)

    def without_rates(message: str) -> str:
        return re.sub(r"\((" + "|".join(_V19_ONLY) + r") [^()]*\)", "", message)

    real = without_rates(first(msgs, "server_param"))
    assert server_param_message(SAMPLE_SERVER, 18) == real
    assert len(re.findall(r"\((\w+) ", real)) == 1 + 196
    types = hetero_player_types(SAMPLE_SERVER, PlayerParams())
    real_type = without_rates(first(msgs, "player_type"))
    assert player_type_message(types[0], 18) == real_type
    assert len(type_field_names(18)) == 26 and len(type_field_names(19)) == 30


@pytest.mark.parametrize("version", sorted(SAMPLES))
def test_player_types_are_the_real_servers(version: int) -> None:
    """The default type equals the real server's; every type has the real one's fields."""
    msgs = sample_messages(version)
    real = [m for m in msgs if m.startswith("(player_type ")]
    types = hetero_player_types(SAMPLE_SERVER, PlayerParams())
    mine = [player_type_message(t, version) for t in types]
    assert len(mine) == len(real) == 18
    assert mine[0] == real[0]
    if version >= 8:
        names = [re.findall(r"\((\w+) ", m)[1:] for m in real]
        assert all(n == list(type_field_names(version)) for n in names)
        assert [re.findall(r"\((\w+) ", m)[1:] for m in mine] == names
    else:
        assert all(len(m.split()) == len(r.split()) for m, r in zip(mine, real, strict=True))


def test_random_player_types_follow_the_rules() -> None:
    types = hetero_player_types(SAMPLE_SERVER, PlayerParams())
    assert len(types) == 18
    for t in types[1:]:
        assert 0.3 <= t.player_decay <= 0.5
        assert t.inertia_moment == pytest.approx(5 + (t.player_decay - 0.4) * 25)
        assert 0.6 <= t.kickable_margin <= 0.8
        assert t.kick_rand == pytest.approx(t.kickable_margin - 0.6)
        real_max = 100 * t.dash_power_rate * t.effort_max / (1 - t.player_decay)
        assert 0.75 - 1e-9 < real_max < t.player_speed_max + 1e-9


@pytest.mark.parametrize("version", range(7, 20))
def test_every_version_parses_back(version: int) -> None:
    sp = ServerParams()
    msg = parse_message(server_param_message(sp, version))
    assert isinstance(msg, ServerParam)
    if version >= 8:
        assert msg.values["ball_decay"] == 0.94
        assert ("max_dash_power" in msg.values) == (version >= 13)
        assert ("dist_noise_rate" in msg.values) == (version >= 19)
    t = parse_message(player_type_message(hetero_player_types(sp, PlayerParams())[3], version))
    assert isinstance(t, PlayerType)


def test_overrides_are_checked() -> None:
    assert ServerParams(half_time=15).half_time_cycles == 150
    with pytest.raises(KeyError):
        ServerParams(no_such_param=1)
