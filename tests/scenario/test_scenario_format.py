"""Scenario files: what they accept, and every rejection rule with its file:line: reason."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from al5d_fw.board import ms
from al5d_fw.protocol import (
    CRC16_CCITT_FALSE,
    Command,
    Coordinate,
    Logger,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    Speed,
    WireProfile,
    frame,
)
from al5d_fw.scenario import (
    ResetPin,
    ScenarioError,
    Send,
    Until,
    Wait,
    load_scenario,
    parse_scenario,
)
from al5d_fw.scenario.format import message_fields, parse_condition
from al5d_fw.scenario.source_map import SourceMap

HEAD = """\
[scenario]
name = "t"
end_after_ms = 10
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _error(tmp_path: Path, text: str) -> ScenarioError:
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    return caught.value


def test_every_action_kind_parses_to_cycles_and_framed_bytes(tmp_path: Path) -> None:
    (tmp_path / "prog.txt").write_text("250,0,215,0,0,22,50,100\n", encoding="ascii")
    path = _write(
        tmp_path,
        """\
        # a comment
        [scenario]
        name = "all-kinds_1.0"
        description = "every kind"
        end_ms = 900

        [board]
        fixmath_profile = "cmsis-linear"
        atan_profile = "nolerp"
        start_speed = 40

        [[action]]
        at_ms = 100
        send = "X"
        value = -250

        [[action]]
        after_ms = 5
        send = "XYZABG"
        x = 1
        y = 2
        z = 3
        alpha = 4
        beta = 5
        grip = 6

        [[action]]
        at_cycle = 10_600_001
        send_raw = "C0 36\\nc0"

        [[action]]
        send = "INSTR"
        commands = [[1, 2, 3, 4, 5, 6, 7, 8]]

        [[action]]
        send_program = "prog.txt"

        [[action]]
        wait_ms = 20

        [[action]]
        until = "  replies   >=  2 "
        timeout_ms = 50

        [[action]]
        reset_pin = true

        [[action]]
        send = "PWMOFF"
        """,
    )
    scenario = load_scenario(path)
    assert (scenario.name, scenario.description, scenario.source) == (
        "all-kinds_1.0",
        "every kind",
        str(path),
    )
    assert scenario.config.math.sine == "cmsis-linear" and scenario.config.math.atan == "nolerp"
    assert scenario.config.start_speed == 40
    assert (scenario.end_at, scenario.end_after, scenario.end_line) == (ms(900), 0, 5)
    timing = [(a.line, a.at, a.after) for a in scenario.actions]
    assert timing == [
        (12, ms(100), 0),
        (17, None, ms(5)),
        (27, 10_600_001, 0),
        (31, None, 0),
        (35, None, 0),
        (38, None, 0),
        (41, None, 0),
        (45, None, 0),
        (48, None, 0),
    ]
    steps = [a.step for a in scenario.actions]
    program = Program([ProgramCommand(1, 2, 3, 4, 5, 6, 7, 8)])
    assert steps[:5] == [
        Send(frame(Coordinate(MessageId.X, -250))),
        Send(frame(Pose(1, 2, 3, 4, 5, 6))),
        Send(bytes((0xC0, 0x36, 0xC0))),
        Send(frame(program)),
        Send(frame(Program([ProgramCommand(250, 0, 215, 0, 0, 22, 50, 100)]))),
    ]
    assert steps[5] == Wait(ms(20))
    assert isinstance(steps[6], Until) and steps[6].timeout == ms(50)
    assert steps[6].condition.kind == "replies" and steps[6].condition.count == 2
    assert steps[7] == ResetPin()
    assert steps[8] == Send(frame(Command(MessageId.PWMOFF)))
    assert [a.text for a in scenario.actions] == [
        "send X value=-250",
        "send XYZABG x=1 y=2 z=3 alpha=4 beta=5 grip=6",
        "send raw 3 bytes c0 36 c0",
        "send INSTR 1 commands",
        "send program prog.txt (1 commands)",
        "wait 20 ms",
        "until replies >= 2 (timeout 50 ms)",
        "reset pin",
        "send PWMOFF",
    ]


def test_messages_are_framed_with_the_scenario_wire_profile(tmp_path: Path) -> None:
    scenario = load_scenario(
        _write(
            tmp_path,
            HEAD
            + """
            [wire]
            byteorder = "big"
            crc = "CRC-16/CCITT-FALSE"
            crc_byteorder = "big"
            max_packet_length = 2000
            speed_max = 120

            [[action]]
            send = "SPEED"
            percent = 110
            """,
        )
    )
    profile = WireProfile("big", CRC16_CCITT_FALSE, "big", 2000, 100, 1, 120)
    assert scenario.profile == profile
    assert scenario.actions[0].step == Send(frame(Speed(110), profile))


def test_text_and_field_names_follow_the_message_classes() -> None:
    assert message_fields(MessageId.X) == ("value",)
    assert message_fields(MessageId.ANGLES) == ("q0", "q1", "q2", "q3", "q4", "q5")
    assert message_fields(MessageId.FREEHEAP) == ("free_bytes",)
    assert message_fields(MessageId.LOGGER) == ("text",)
    assert message_fields(MessageId.INSTR) == ("commands",)
    assert message_fields(MessageId.RESET) == ()


def test_logger_text_is_sent_as_ascii(tmp_path: Path) -> None:
    text = HEAD + '[[action]]\nsend = "LOGGER"\ntext = "a b=c"\n'
    scenario = parse_scenario(text)
    assert scenario.actions[0].step == Send(frame(Logger("a b=c")))


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("idle", "idle"),
        ("led  on", "led"),
        ("led off", "led"),
        ("pwm on", "pwm"),
        ("pwm off", "pwm"),
        ("replies >= 0", "replies"),
        ("reply SENDAGAIN", "reply"),
    ],
)
def test_the_until_vocabulary(text: str, kind: str) -> None:
    condition = parse_condition(text)
    assert condition.kind == kind
    assert condition.on == text.endswith("on")


# ------------------------------------------------------------------ rejections


@pytest.mark.parametrize(
    ("body", "line", "reason"),
    [
        ("[scenario]\nname = \n", 2, "TOML syntax: "),
        (
            '[scenario]\nname = "t"\nend_ms = 1\ncolour = "red"\n',
            4,
            "unknown key 'colour' in [scenario]",
        ),
        (HEAD + "\n[extras]\na = 1\n", 5, "unknown key 'extras' in the file"),
        (HEAD + "[board]\nstart_sped = 3\n", 5, "unknown key 'start_sped' in [board]"),
        (HEAD + "[board.extra]\na = 1\n", 4, "unknown key 'extra' in [board]"),
        (HEAD + "[board]\nled_period = 5\n[board.extra]\n", 6, "unknown key 'extra' in [board]"),
        (HEAD + "[wire]\ncrc_order = 1\n", 5, "unknown key 'crc_order' in [wire]"),
        (
            HEAD + '[[action]]\nsend = "PWMON"\nvalue = 3\n',
            6,
            "unknown key 'value' in a send of PWMON",
        ),
        (
            HEAD + '[[action]]\nsend = "X"\nvalue = 3\nvalu = 3\n',
            7,
            "unknown key 'valu' in a send of X",
        ),
        (
            HEAD + "[[action]]\nwait_ms = 3\nsend_raw_ = 1\n",
            6,
            "unknown key 'send_raw_' in a wait_ms action",
        ),
        (
            HEAD + '[[action]]\nuntil = "idle"\ntimeout = 3\n',
            6,
            "unknown key 'timeout' in a until action",
        ),
        (HEAD + '[[action]]\nsend = "FOO"\n', 5, "unknown message name 'FOO'"),
        (HEAD + '[[action]]\nsend = "x"\n', 5, "unknown message name 'x'"),
        (HEAD + '[[action]]\nsend = "X"\n', 5, "X needs value"),
        (
            HEAD + '[[action]]\nsend = "X"\nvalue = 40000\n',
            6,
            "Coordinate.value = 40000 is outside the int16 range",
        ),
        (
            HEAD + '[[action]]\nsend = "X"\nvalue = 2.5\n',
            6,
            "Coordinate.value must be an int, not float",
        ),
        (
            HEAD + '[[action]]\nsend = "GRIP"\nvalue = true\n',
            6,
            "Coordinate.value must be an int, not bool",
        ),
        (HEAD + '[[action]]\nsend = "FREEHEAP"\nfree_bytes = -1\n', 6, "outside the uint32 range"),
        (
            HEAD + '[[action]]\nsend = "LOGGER"\ntext = ""\n',
            6,
            "Logger.text has 0 characters, allowed 1..50",
        ),
        (
            HEAD + f'[[action]]\nsend = "TASKLIST"\ntext = "{"t" * 101}"\n',
            6,
            "TaskList.text has 101 characters",
        ),
        (HEAD + '[[action]]\nsend = "LOGGER"\ntext = "h\\u00e9"\n', 6, "Logger.text is not ASCII"),
        (
            HEAD + '[[action]]\nsend = "SPEED"\npercent = 0\n',
            6,
            "Speed.percent: SPEED 0 outside 1..100",
        ),
        (
            HEAD + '[[action]]\nsend = "INSTR"\n\ncommands = [[1, 2, 3]]\n',
            7,
            "commands[0] must be an array of 8 integers",
        ),
        (
            HEAD + '[[action]]\nsend = "INSTR"\ncommands = [[1,2,3,4,5,6,0,8]]\n',
            6,
            "speed 0 outside 1..100",
        ),
        (
            HEAD + '[[action]]\nsend = "INSTR"\ncommands = [[1,2,3,4,5,6,7,1e3]]\n',
            6,
            "commands[0]: ProgramCommand.delay must be an int",
        ),
        (
            HEAD + '[[action]]\nsend = "INSTR"\ncommands = 5\n',
            6,
            "commands must be an array of arrays",
        ),
        (HEAD + '[[action]]\nsend_raw = "c0 3"\n', 5, "send_raw 'c0 3' is not hex bytes"),
        (HEAD + '[[action]]\nsend_raw = " "\n', 5, "send_raw has no bytes"),
        (HEAD + '[[action]]\nuntil = "busy"\n', 5, "until 'busy' is not one of: idle; led on"),
        (HEAD + '[[action]]\nuntil = "reply FOO"\n', 5, "until 'reply FOO' is not one of"),
        (HEAD + '[[action]]\nuntil = "idle"\ntimeout_ms = 0\n', 6, "timeout_ms = 0 is below 1"),
        (HEAD + "[[action]]\nreset_pin = false\n", 5, "reset_pin must be true"),
        (HEAD + "[[action]]\nat_ms = 3\n", 4, "an action needs one of send, send_raw"),
        (
            HEAD + '[[action]]\nsend = "X"\nvalue = 1\nwait_ms = 4\n',
            7,
            "send and wait_ms exclude each other",
        ),
        (
            HEAD + '[[action]]\nat_ms = 1\nafter_ms = 2\nsend = "PWMON"\n',
            6,
            "at_ms and after_ms exclude each other",
        ),
        (HEAD + '[[action]]\nat_ms = -1\nsend = "PWMON"\n', 5, "at_ms = -1 is below 0"),
        (
            HEAD + '[[action]]\nafter_ms = "1"\nsend = "PWMON"\n',
            5,
            "after_ms must be an integer, not a string",
        ),
        (
            HEAD
            + '[[action]]\nat_ms = 50\nsend = "PWMON"\n[[action]]\nat_ms = 40\nsend = "PWMOFF"\n',
            7,
            "time 40 ms is before 50 ms, where the previous action ends",
        ),
        (
            HEAD
            + "[[action]]\nat_ms = 5\nwait_ms = 10\n"
            + '[[action]]\nat_cycle = 1_499_999\nsend = "PWMON"\n',
            7,
            "time cycle 1499999 is before 15 ms",
        ),
        (
            '[scenario]\nname = "t"\nend_ms = 5\n[[action]]\nat_ms = 6\nsend = "PWMON"\n',
            3,
            "end 5 ms is before the last action ends (6 ms)",
        ),
        ('[scenario]\nname = "t"\n', 1, "[scenario] needs an end time: one of end_ms"),
        (
            '[scenario]\nname = "t"\nend_ms = 1\nend_cycle = 3\n',
            4,
            "end_ms and end_cycle exclude each other",
        ),
        ("[scenario]\nend_ms = 1\n", 1, "[scenario] needs a name"),
        ('[scenario]\nname = "a b"\nend_ms = 1\n', 2, "name 'a b': letters, digits"),
        ('[scenario]\nname = "t"\nend_ms = 1\nverbose = 1\n', 4, "verbose must be true or false"),
        ("x = 1\n", 1, "unknown key 'x' in the file"),
        ("[board]\nstart_speed = 5\n", 1, "missing [scenario] table"),
        (
            HEAD + '[board]\nfixmath_profile = "cmsis-quintic"\n',
            5,
            "fixmath_profile 'cmsis-quintic' is not one of cmsis-cubic, cmsis-linear",
        ),
        (
            HEAD + '[board]\natan_profile = "exact"\n',
            5,
            "atan_profile 'exact' is not one of lerp, nolerp",
        ),
        (HEAD + "[board]\nstart_speed = 101\n", 5, "start_speed 101 is outside 1..100"),
        (HEAD + "[board]\nled_period = 0\n", 5, "led_period = 0 is below 1"),
        (HEAD + "[board]\nuart_tx_chunk = 17\n", 5, "uart_tx_chunk 17 exceeds the 16-byte TX FIFO"),
        (
            HEAD + '[wire]\ncrc = "CRC-32"\n',
            5,
            "crc 'CRC-32' is not one of CRC-16/ARC, CRC-16/CCITT-FALSE",
        ),
        (HEAD + '[wire]\nbyteorder = "middle"\n', 5, "byteorder must be 'little' or 'big'"),
        (
            HEAD + "[wire]\nspeed_min = 50\nspeed_max = 10\n",
            4,
            "speed range must be int32 with speed_min <= speed_max",
        ),
        ("action = 3\n" + HEAD, 1, "action must be an array of tables"),
        (HEAD + "action = 3\n", 4, "unknown key 'action' in [scenario]"),
        (HEAD + "[action]\nsend = 1\n", 4, "action must be an array of tables"),
        (HEAD + "scenario2 = 1\n", 4, "unknown key 'scenario2'"),
    ],
)
def test_rejections_name_file_line_and_reason(
    tmp_path: Path, body: str, line: int, reason: str
) -> None:
    error = _error(tmp_path, body)
    assert str(error).startswith(f"{tmp_path / 's.toml'}:{line}: "), str(error)
    assert reason in error.reason, error.reason
    assert error.line == line


def test_the_nth_action_table_gets_its_own_line(tmp_path: Path) -> None:
    body = HEAD + "".join('\n[[action]]\nsend = "PWMON"\n' for _ in range(5))
    body += '\n[[action]]\n  send   =   "PWMOF"\n'
    error = _error(tmp_path, body)
    assert error.line == 21 and "unknown message name 'PWMOF'" in error.reason


def test_sub_tables_are_found_under_their_own_table() -> None:
    text = "[[action]]\n[action.sub]\n[[action]]\na = 1\n[action.sub]\n[x.y]\n"
    lines = SourceMap(text)
    assert [lines.key_line("action", "sub", index) for index in (0, 1)] == [2, 5]
    assert lines.key_line("action", "a", 1) == 4
    assert lines.key_line("action", "b", 1) == 3
    assert lines.key_line("x", "y") == 6
    assert lines.key_line("x", "z") == 1
    assert lines.key_line("", "x") == 1


def test_a_multiline_string_does_not_confuse_the_line_map(tmp_path: Path) -> None:
    body = '[scenario]\nname = "t"\nend_ms = 1\ndescription = """\n[[action]]\nsend = 1\n"""\n'
    body += '\n[[action]]\nsend = "NOPE"\n'
    error = _error(tmp_path, body)
    assert error.line == 10


def test_a_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_scenario(tmp_path / "absent.toml")
    assert str(caught.value).startswith(f"{tmp_path / 'absent.toml'}:1: cannot read: ")


def test_a_scenario_that_is_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_bytes(b'[scenario]\nname = "\xff"\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.line == 2 and caught.value.reason == "not UTF-8 text"


def test_a_missing_program_file(tmp_path: Path) -> None:
    error = _error(tmp_path, HEAD + '\n[[action]]\nsend_program = "nope.txt"\n')
    assert error.line == 6
    assert error.reason.startswith("program file nope.txt: No such file")


def test_a_bad_program_file_names_its_own_line(tmp_path: Path) -> None:
    (tmp_path / "p.txt").write_text("1,2,3,4,5,6,50,0\n1,2,3\n", encoding="ascii")
    error = _error(tmp_path, HEAD + '[[action]]\nsend_program = "p.txt"\n')
    assert error.line == 5
    assert error.reason == f"program file {tmp_path / 'p.txt'}:2: 3 fields, expected 8: " + (
        "x,y,z,alpha,beta,grip,speed,delay"
    )


def test_program_files_are_found_beside_the_scenario(tmp_path: Path) -> None:
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "p.txt").write_text("1,2,3,4,5,6,50,0\n", encoding="ascii")
    path = _write(sub, HEAD + '[[action]]\nsend_program = "p.txt"\n')
    assert len(load_scenario(path).actions) == 1


def test_with_fixmath_changes_only_the_math_profile() -> None:
    scenario = parse_scenario(HEAD + "[board]\nstart_speed = 44\n")
    other = scenario.with_fixmath("cmsis-linear")
    assert other.config.math.sine == "cmsis-linear" and other.config.math.atan == "lerp"
    assert other.config.start_speed == 44
    assert other.with_fixmath(atan="nolerp").config.math.sine == "cmsis-linear"
    with pytest.raises(ValueError, match="sine='x': choose one of cmsis-cubic, cmsis-linear"):
        scenario.with_fixmath("x")
