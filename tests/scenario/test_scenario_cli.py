"""``al5d-fw run`` and ``al5d-fw bless``: exit codes, messages, files."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from al5d_fw.cli import main
from al5d_fw.trace import TraceReader

GOLDEN = Path(__file__).resolve().parent.parent.parent / "golden"

SHORT = """\
[scenario]
name = "short"
end_after_ms = 20

[[action]]
send = "PWMON"

[[action]]
until = "idle"
timeout_ms = 3000

[[action]]
send = "X"
value = {x}

[[action]]
until = "idle"
"""


def _scenario(folder: Path, x: int = 250, name: str = "short") -> Path:
    path = folder / f"{name}.toml"
    path.write_text(SHORT.format(x=x).replace('"short"', f'"{name}"'), encoding="utf-8")
    return path


def test_run_without_a_scenario_plays_the_demo(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].startswith("scenario demo: ") and "ms of virtual time" in lines[0]
    assert lines[1].startswith("events: ") and "tx " in lines[1]
    assert lines[2].startswith("replies: ") and "TASKLIST 1" in lines[2]
    assert lines[3] == "resets: 0"
    assert lines[-1].startswith("wall time: ")
    assert err == ""


def test_run_writes_the_trace_with_the_chosen_profiles(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario, trace = _scenario(tmp_path), tmp_path / "out.trace.gz"
    argv = ["run", str(scenario), "--trace", str(trace), "--fixmath-profile", "cmsis-linear"]
    assert main([*argv, "--atan-profile", "nolerp", "--verbose"]) == 0
    with TraceReader(trace) as reader:
        assert reader.header.fixmath == "cmsis-linear/nolerp"
        assert reader.header.verbose and reader.header.scenario == "short"
        assert any(event.kind == "k.switch" for event in reader)
    assert f"trace: {trace}" in capsys.readouterr().out


def test_run_quiet_prints_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(_scenario(tmp_path)), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_run_a_bad_scenario_exits_2_with_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path)
    path.write_text(path.read_text().replace('send = "X"', 'send = "XX"'))
    assert main(["run", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"al5d-fw run: {path}:13: unknown message name 'XX'\n"


@pytest.mark.parametrize(
    ("argv_tail", "message"),
    [
        (["absent.toml"], "al5d-fw run: absent.toml:1: cannot read: No such file or directory"),
        (["{s}", "--trace", "{d}/no/such/dir/t.trace"], "al5d-fw run: "),
    ],
)
def test_run_reports_files_it_cannot_read_or_write(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv_tail: list[str], message: str
) -> None:
    scenario = _scenario(tmp_path)
    argv = [arg.format(s=scenario, d=tmp_path) for arg in argv_tail]
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and "Traceback" not in err
    assert not (tmp_path / "no").exists()


def test_run_refuses_a_directory_as_the_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario, folder = _scenario(tmp_path), tmp_path / "adir"
    folder.mkdir()
    assert main(["run", str(scenario), "--quiet", "--trace", str(folder)]) == 2
    assert capsys.readouterr().err == f"al5d-fw run: {folder}: Is a directory\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "short.toml"]
    assert list(folder.iterdir()) == []


def test_run_refuses_to_write_the_trace_over_its_scenario(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _scenario(tmp_path)
    text = scenario.read_text()
    monkeypatch.chdir(tmp_path)
    for target in ("short.toml", str(scenario), "../" + tmp_path.name + "/short.toml"):
        assert main(["run", "short.toml", "--quiet", "--trace", target]) == 2
        message = f"al5d-fw run: {target}: is the scenario file itself; write the trace elsewhere"
        assert capsys.readouterr().err == message + "\n"
    assert scenario.read_text() == text
    assert [p.name for p in tmp_path.iterdir()] == ["short.toml"]


def test_run_refuses_an_unknown_profile(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "--fixmath-profile", "cmsis-quintic"])
    assert exc.value.code == 2
    assert "invalid choice: 'cmsis-quintic'" in capsys.readouterr().err


def test_run_a_runtime_error_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "t.toml"
    path.write_text('[scenario]\nname = "t"\nend_ms = 5\n[[action]]\nuntil = "led on"\n')
    trace = tmp_path / "t.trace"
    assert main(["run", str(path), "--trace", str(trace)]) == 2
    err = capsys.readouterr().err
    assert (
        err == f"al5d-fw run: {path}:4: until led on: not reached within 10000 ms (at 10000 ms)\n"
    )
    assert not trace.exists()


def test_bless_says_new_unchanged_and_changed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path)
    trace = tmp_path / "short.trace"
    assert main(["bless", str(path)]) == 0
    assert capsys.readouterr().out == f"{path}: new\n"
    first = trace.read_bytes()
    assert main(["bless", str(path)]) == 0
    assert capsys.readouterr().out == f"{path}: unchanged\n"
    assert trace.read_bytes() == first
    _scenario(tmp_path, x=260)
    assert main(["bless", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{path}: changed (") and " lines differ, first at tick 40)" in out
    assert trace.read_bytes() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml", "short.trace"]


def test_bless_counts_the_differing_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path)
    trace = tmp_path / "short.trace"
    assert main(["bless", str(path)]) == 0
    lines = trace.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if " tx " in line)
    lines[index] = lines[index].replace("tx byte=0x", "tx byte=0x1")
    lines.insert(index, lines[index - 1])
    trace.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["bless", str(path)]) == 0
    tick = lines[index].split()[0]
    assert capsys.readouterr().out == f"{path}: changed (3 lines differ, first at tick {tick})\n"


def test_bless_notices_a_header_only_change(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path)
    assert main(["bless", str(path)]) == 0
    trace = tmp_path / "short.trace"
    text = trace.read_text().replace("# firmware: al5d-fw ", "# firmware: al5d-fw old ")
    trace.write_text(text)
    capsys.readouterr()
    assert main(["bless", str(path)]) == 0
    assert capsys.readouterr().out == f"{path}: changed (header only)\n"
    assert "old" not in trace.read_text()


def test_bless_a_bad_scenario_exits_2_and_blesses_the_others(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = _scenario(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nname = "bad"\nend_ms = 5\nspeed = 3\n')
    assert main(["bless", str(bad), str(good)]) == 2
    out, err = capsys.readouterr()
    assert err == f"al5d-fw bless: {bad}:4: unknown key 'speed' in [scenario] " + (
        "(allowed: name, description, verbose, end_ms, end_after_ms, end_cycle, "
        "max_virtual_time_h)\n"
    )
    assert out == f"{good}: new\n"
    assert not (tmp_path / "bad.trace").exists()


def test_bless_all_takes_golden_under_the_current_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    golden = tmp_path / "golden"
    golden.mkdir()
    shutil.copy(GOLDEN / "startpos.toml", golden)
    shutil.copy(GOLDEN / "startpos.trace", golden)
    _scenario(golden, name="extra")
    monkeypatch.chdir(tmp_path)
    assert main(["bless", "--all"]) == 0
    out = capsys.readouterr().out
    assert out == "golden/extra.toml: new\ngolden/startpos.toml: unchanged\n"


def test_bless_with_nothing_to_do_exits_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bless"]) == 2
    assert "nothing to bless (no SCENARIO given" in capsys.readouterr().err
    monkeypatch.chdir(tmp_path)
    assert main(["bless", "--all"]) == 2
    assert "nothing to bless (no golden/*.toml here" in capsys.readouterr().err


def test_bless_refuses_a_scenario_not_named_toml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    toml = _scenario(tmp_path)
    named_trace = toml.rename(tmp_path / "s.trace")
    text = named_trace.read_text()
    assert main(["bless", str(named_trace)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == (
        f"al5d-fw bless: {named_trace}: not a scenario: the name must end .toml "
        "(its golden: .trace)\n"
    )
    assert named_trace.read_text() == text
    assert [p.name for p in tmp_path.iterdir()] == ["s.trace"]


def test_bless_does_not_replace_a_file_that_is_not_a_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other, good = _scenario(tmp_path, name="other"), _scenario(tmp_path)
    notes = tmp_path / "other.trace"
    notes.write_text("my notes, not a trace\n")
    assert main(["bless", str(other), str(good)]) == 2
    out, err = capsys.readouterr()
    assert err == (
        f"al5d-fw bless: {notes}: exists and is not an al5d-fw trace; bless will not replace it\n"
    )
    assert out == f"{good}: new\n"
    assert notes.read_text() == "my notes, not a trace\n"
    names = ["other.toml", "other.trace", "short.toml", "short.trace"]
    assert sorted(p.name for p in tmp_path.iterdir()) == names


def test_bless_replaces_a_damaged_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _scenario(tmp_path)
    trace = tmp_path / "short.trace"
    assert main(["bless", str(path)]) == 0
    good = trace.read_bytes()
    trace.write_bytes(good[: len(good) // 2])
    capsys.readouterr()
    assert main(["bless", str(path)]) == 0
    assert capsys.readouterr().out.startswith(f"{path}: changed (old trace unreadable: ")
    assert trace.read_bytes() == good
