"""Reading .lsf logs, identities, pairing policies and summaries, on recorded logs."""

from __future__ import annotations

import gzip
from pathlib import Path

from tests.conftest import source_of
from understudy.cases.lsf import LogReader, LsfWriter
from understudy.cases.pairing import Pairing, read_cases, summarise

# what each source is: its teams, and its sees per log (a full match of the real Krislets, as
# ../shared/README.md says; 1,000 cycles of the pitch's, a see every 150 ms: tests/fixtures)
FACTS = {
    "pitch": (("TeamA", "TeamB"), range(550, 800)),
    "krislet-classic": (("Carleton", "University"), range(3000, 4001)),
}


def test_log_summary(krislet_logs_anywhere: list[Path]) -> None:
    log = krislet_logs_anywhere[0]
    teams, sees = FACTS[source_of(log)]
    s = summarise(log)
    assert s.player is not None and s.player.team in teams
    assert s.player.unum is not None
    assert s.malformed == 0
    assert s.sees in sees
    assert s.commands["dash"] > s.commands["turn"] > s.commands.get("kick", 0)
    # Krislet's 200 ms timer against 150 ms sees: many sees get no command
    assert s.sees_without_command > 0
    acting = sum(s.commands[k] for k in ("dash", "turn", "kick", "move"))
    assert s.cases == acting - s.commands_without_see


def test_pairing_policies(krislet_logs_anywhere: list[Path]) -> None:
    each, _ = read_cases(krislet_logs_anywhere[1])
    first, sf = read_cases(krislet_logs_anywhere[1], pairing=Pairing.FIRST_COMMAND)
    assert len(first) + sf.commands_dropped == len(each)
    for c in each[:200]:
        assert c.see_text.startswith("(see ")
        assert c.scene.time >= 0
    kinds = {c.action.kind for c in each}
    assert {"dash", "turn"} <= kinds
    only_kicks, _ = read_cases(krislet_logs_anywhere[1], kinds=["kick"])
    assert all(c.action.kind == "kick" for c in only_kicks)


def test_command_pairs_with_the_most_recent_see(tmp_path: Path) -> None:
    log = tmp_path / "p.lsf"
    log.write_text(
        "(init T (version 9))\n(init l 3 before_kick_off)\n(move -10 0)\n"
        "(see 0 ((b) 1 0))\n(see 0 ((b) 2 0))\n(dash 20.0)\n(turn 5.0)\n(see 1 ((b) 3 0))\n"
        "(sense_body 1 (view_mode high normal))\n"
    )
    cases, s = read_cases(log)
    assert [(c.scene.objects[0].distance, c.action.kind) for c in cases] == [
        (2.0, "dash"),
        (2.0, "turn"),
    ]
    assert s.commands_without_see == 1  # the move before any see
    assert s.sees_without_command == 2
    assert s.player is not None and (s.player.team, s.player.unum, s.player.side) == ("T", 3, "l")


def test_a_right_side_players_scenes_are_named_as_the_left_side_names_them(
    tmp_path: Path,
) -> None:
    log = tmp_path / "r.lsf"
    log.write_text(
        "(see 0 ((g l) 9 0))\n(turn 1)\n"  # before the init reply: the server's names
        "(init T (version 9))\n(init r 2 before_kick_off)\n"
        "(see 0 ((g l) 10 0) ((f t l 20) 30 5) ((l b) 5 80) ((b) 2 0))\n(dash 20.0)\n"
        "(reconnect T 2)\n(reconnect l play_on)\n(see 1 ((g l) 11 0))\n(turn 5.0)\n"
    )
    cases, s = read_cases(log)
    assert [[o.name for o in c.scene.objects] for c in cases] == [
        ["g l"],
        ["g r", "f b r 20", "l t", "b"],
        ["g l"],  # the reconnect reply put the player on the left
    ]
    assert s.player is not None and s.player.side == "l"


def test_recorded_right_side_logs_are_mirrored(pitch_logs: list[Path]) -> None:
    from understudy.protocol import parse_see

    right = [p for p in pitch_logs if read_cases(p)[1].player.side == "r"]  # type: ignore[union-attr]
    assert right, "the project's match has right-side players"
    cases, s = read_cases(right[0])
    assert s.player is not None
    for c in cases[:300]:
        assert c.scene == parse_see(c.see_text, s.player.team, "r")
    assert any(c.scene != parse_see(c.see_text, s.player.team) for c in cases)


def test_malformed_lines_are_reported_and_skipped(tmp_path: Path) -> None:
    log = tmp_path / "bad.lsf.gz"
    with gzip.open(log, "wt") as f:
        f.write(
            "(init T (version 9))\n(see 0 ((b) 1 0))\n(see 0 ((b) 1 x))\n(dash 1\n"
            "(dash 10.0)\n\x00\x00\n"
        )
    reader = LogReader(log)
    entries = list(reader)
    assert len(entries) == 3
    assert reader.malformed_lines == [3, 4]
    assert "bad.lsf.gz, line 3" in str(reader.errors[0])
    cases, s = read_cases(log)
    assert len(cases) == 1 and s.malformed == 2


def test_writer_round_trips_and_strips_padding(tmp_path: Path) -> None:
    path = tmp_path / "out" / "T_1.lsf"
    with LsfWriter(path) as w:
        w.write(b"(init T (version 9))\x00")
        w.write("(see 0 ((b) 1 0))")
        w.write("")
    assert path.read_text() == "(init T (version 9))\n(see 0 ((b) 1 0))\n"
    gz = tmp_path / "T_2.lsf.gz"
    with LsfWriter(gz) as w:
        w.write("(dash 1.0)")
    assert [e.text for e in LogReader(gz)] == ["(dash 1.0)"]


def test_skimmed_kinds_are_shape_checked_only(tmp_path: Path) -> None:
    log = tmp_path / "s.lsf"
    log.write_text(
        "(init T (version 9))\n(sense_body 0 (view_mode high normal))\n"
        "(sense_body 0 (view_mode high\n(sense_body x (weird))\n(see 0 ((b) 1 0))\n"
        "(dash 10.0)\n"
    )
    full = LogReader(log)
    assert len(list(full)) == 4 and full.malformed_lines == [3, 4]
    skimming = LogReader(log, skim=frozenset({"sense_body"}))
    kinds = [type(e.item).__name__ for e in skimming]
    # a balanced but wrong sense_body passes a skim; an unbalanced one does not
    assert kinds == ["Command", "Skimmed", "Skimmed", "See", "Command"]
    assert skimming.malformed_lines == [3]
    cases, s = read_cases(log)
    assert len(cases) == 1 and s.messages["sense_body"] == 2 and s.malformed == 1


def test_a_line_of_several_commands_reads_as_those_commands(tmp_path: Path) -> None:
    # an agent2d-style player sends a cycle's commands in one datagram, logged as one line
    log = tmp_path / "pyrus.lsf"
    log.write_text(
        "(init Pyrus (version 18))\n(init l 2 before_kick_off)\n(think)\n"
        "(see 0 ((b) 1 0))\n"
        "(turn 60.00)(change_view wide)(turn_neck 0.0)(attentionto our 5)(done)\n"
        '(see 1 ((b) 2 0))\n(dash 80)(say "x) (y")(done)\n'
        "(dash 80)junk(done)\n"
    )
    reader = LogReader(log)
    entries = list(reader)
    assert [(e.line, e.text) for e in entries[4:9]] == [
        (5, "(turn 60.00)"),
        (5, "(change_view wide)"),
        (5, "(turn_neck 0.0)"),
        (5, "(attentionto our 5)"),
        (5, "(done)"),
    ]
    assert reader.malformed_lines == [8]  # something not a command between them: one error
    cases, s = read_cases(log, kinds=["turn", "dash", "turn_neck", "change_view", "say"])
    assert [(c.scene.time, c.action.kind) for c in cases] == [
        (0, "turn"),
        (0, "change_view"),
        (0, "turn_neck"),
        (1, "dash"),
        (1, "say"),
    ]
    assert s.commands["done"] == 2 and s.commands["attentionto"] == 1
    summary = summarise(log)
    assert summary.messages["think"] == 1 and "Unknown" not in summary.messages
    assert summary.malformed == 1


def test_an_answer_is_the_first_datagram_after_a_see(tmp_path: Path) -> None:
    # Pyrus2D answers each see with one datagram: a body command and what goes beside it
    log = tmp_path / "pyrus.lsf"
    log.write_text(
        "(init Pyrus (version 18))\n(init l 2 before_kick_off)\n(turn_neck 5)\n"
        "(see 0 ((b) 1 0))\n"
        "(turn 60.00)(change_view wide)(turn_neck 0.0)(attentionto our 5)(done)\n"
        "(dash 50)(done)\n"  # a second datagram for the same see: dropped
        '(see 1 ((b) 2 0))\n(sense_body 1 (view_mode high normal))\n(dash 80)(say "x")(kick 1 0)\n'
        "(see 2 ((b) 3 0))\n(turn_neck 10)(change_view normal)(done)\n"  # no body command
        "(see 3 ((b) 4 0))\n(see 4 ((b) 5 0))\n(kick 50 0)(turn_neck 1)\n"
    )
    cases, s = read_cases(log, pairing=Pairing.ANSWER, kinds=None)
    got = [(c.scene.time, c.action.kind, [e.kind for e in c.extras]) for c in cases]
    assert got == [
        (0, "turn", ["change_view", "turn_neck", "attentionto"]),
        (1, "dash", ["say"]),
        (4, "kick", ["turn_neck"]),
    ]
    assert s.cases == 3
    assert s.commands_dropped == 2  # the second datagram's dash, the kick beside a dash
    assert s.sees_without_command == 2  # the see answered without a body command, and see 3
    assert s.commands_without_see == 1
    # the kinds filter the body command; extras are kept whatever they are
    turns, _ = read_cases(log, pairing=Pairing.ANSWER, kinds=["turn"])
    assert [(c.action.kind, len(c.extras)) for c in turns] == [("turn", 3)]
    # the other pairings carry no extras
    each, _ = read_cases(log, kinds=None)
    assert all(c.extras == () for c in each)
