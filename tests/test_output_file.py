"""Issue 19 F7: an error writing an output names the file asked for, never the temporary
one; and :class:`al5d_fw.output_file.OutputFile`, through which every output is written
whole or not at all."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from al5d_fw.cli import main
from al5d_fw.output_file import OutputFile, write_output
from al5d_fw.trace import TraceHeader, TraceReader, TraceWriter

COMMAND = str(Path(sys.executable).with_name("al5d-fw"))

SHORT = """\
[scenario]
name = "short"
end_after_ms = 50

[[action]]
send = "PWMON"
"""


def _names(folder: Path) -> list[str]:
    return sorted(path.name for path in folder.iterdir())


def test_run_into_a_missing_directory_names_the_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nonexistent" / "x.trace"
    assert main(["run", "--quiet", "--trace", str(out)]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw run: {out}: No such file or directory\n")


def test_run_with_health_json_into_a_missing_directory_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "nonexistent" / "health.json"
    assert main(["run", "--quiet", "--health-json", str(report)]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw run: {report}: No such file or directory\n")


@pytest.mark.skipif(sys.platform == "win32", reason="resource limits: POSIX")
def test_bless_that_cannot_write_names_the_golden(tmp_path: Path) -> None:
    """No file may grow (RLIMIT_FSIZE 0, which binds root too): the golden cannot be
    written, and the message names it."""
    import resource

    golden = tmp_path / "golden"
    golden.mkdir()
    (golden / "short.toml").write_text(SHORT)

    def no_file_may_grow() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    done = subprocess.run(
        [COMMAND, "bless", "golden/short.toml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        preexec_fn=no_file_may_grow,
    )
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr == "al5d-fw bless: golden/short.trace: File too large\n"
    assert _names(golden) == ["short.toml"]  # no temporary file left


def test_bless_over_a_directory_names_the_golden(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The rename over the golden fails (it is a directory: binds root too); the message
    names the golden, not the temporary file, and no temporary file is left."""
    golden = tmp_path / "golden"
    golden.mkdir()
    (golden / "short.toml").write_text(SHORT)
    (golden / "short.trace").mkdir()
    (golden / "short.trace" / "keep").write_text("x")
    monkeypatch.chdir(tmp_path)
    assert main(["bless", "golden/short.toml"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("al5d-fw bless: golden/short.trace: "), err
    assert _names(golden) == ["short.toml", "short.trace"]


def test_a_trace_with_a_long_name_can_be_written(tmp_path: Path) -> None:
    """The temporary name stays within the 255-byte limit for any name that does."""
    out = tmp_path / ("t" * 249 + ".trace")
    header = TraceHeader(firmware="f", fixmath="m", scenario="s", verbose=False)
    with TraceWriter(out, header):
        pass
    with TraceReader(out) as reader:
        assert reader.header.scenario == "s"
    assert _names(tmp_path) == [out.name]


# ---------------------------------------------------------------- OutputFile


def test_the_output_appears_whole_at_the_commit(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old\n")
    with OutputFile(target) as output:
        output.open("w", encoding="utf-8").write("new\n")
        assert target.read_text() == "old\n"
        assert _names(tmp_path) == sorted([output.temp.name, "out.txt"])
        assert output.temp.name.startswith(".out.txt.")
    assert target.read_text() == "new\n"
    assert _names(tmp_path) == ["out.txt"]
    assert target.stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize("stop", [KeyboardInterrupt, ValueError])
def test_an_exception_leaves_the_old_file_and_no_temporary_one(
    tmp_path: Path, stop: type[BaseException]
) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    def write_half() -> None:
        with OutputFile(target) as output:
            output.open().write(b"half")
            raise stop

    with pytest.raises(stop):
        write_half()
    assert target.read_bytes() == b"old"
    assert _names(tmp_path) == ["out.bin"]


def test_a_discarded_output_leaves_the_target_alone(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    with OutputFile(target) as output:
        output.open().write(b"unused")
        output.discard()
    assert _names(tmp_path) == []


def test_errors_name_the_target(tmp_path: Path) -> None:
    missing = tmp_path / "no" / "out.txt"
    with pytest.raises(FileNotFoundError) as caught:
        OutputFile(missing)
    assert caught.value.filename == str(missing)
    with pytest.raises(IsADirectoryError) as caught_dir:
        OutputFile(tmp_path)
    assert caught_dir.value.filename == str(tmp_path)
    target = tmp_path / "out.txt"
    output = OutputFile(target)
    target.mkdir()  # the target has become a directory meanwhile: the rename fails
    with pytest.raises(IsADirectoryError) as caught_rename:
        output.commit()
    assert caught_rename.value.filename == str(target)
    assert caught_rename.value.filename2 is None
    assert _names(tmp_path) == ["out.txt"]  # the directory only


def test_an_error_naming_the_temporary_file_is_renamed_to_the_target(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with pytest.raises(PermissionError) as caught, OutputFile(target) as output:
        raise PermissionError(13, "Permission denied", str(output.temp))
    assert str(caught.value) == f"[Errno 13] Permission denied: '{target}'"
    assert _names(tmp_path) == []


def test_write_output_writes_text_and_bytes(tmp_path: Path) -> None:
    write_output(tmp_path / "a.txt", "é\n")
    write_output(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "a.txt").read_bytes() == "é\n".encode()
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert _names(tmp_path) == ["a.txt", "b.bin"]
