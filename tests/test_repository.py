"""The repository's promises: README commands, CI script, packaging, CLI basics."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import al5d_fw
from al5d_fw.cli import main

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> list[str]:
    """The shell commands of the README's first code blocks, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return [block.strip() for block in re.findall(r"```sh\n(.*?)```", text, flags=re.DOTALL)]


def test_readme_opens_with_setup_and_test_commands() -> None:
    run_cmd, test_cmd = readme_commands()[:2]
    assert "pip install -e ." in run_cmd and "al5d-fw" in run_cmd
    assert 'pip install -e ".[dev]"' in test_cmd and "pytest" in test_cmd


SHELL_BLOCK = re.compile(r"^( *)```sh\n(.*?)^\1```", flags=re.DOTALL | re.MULTILINE)
ACTIVATION = re.compile(r"(?:source|\.) \.venv/bin/activate(?:\s|$)")
BARE_COMMAND = re.compile(r"(?:^|&&|\|\||[;|&(])\s*al5d-fw(?:\s|$)")
"""``al5d-fw`` where a command starts: a line, or after ``&&``, ``||``, ``;``, ``|``, ``&``."""


def shell_lines(text: str) -> list[tuple[int, str]]:
    """Each line of the ``sh`` blocks of a Markdown text (indented ones in lists too), with
    its offset in the text, its comment (`` # ...``) dropped."""
    lines = []
    for block in SHELL_BLOCK.finditer(text):
        offset = block.start(2)
        for line in block.group(2).splitlines(keepends=True):
            lines.append((offset, re.split(r"(?:^|\s)#", line, maxsplit=1)[0].strip()))
            offset += len(line)
    return lines


def bare_commands_before_activation(text: str) -> list[str]:
    """The shell lines that run a bare ``al5d-fw`` (``command not found`` without the
    virtual environment on PATH) before a line that activates it (``source
    .venv/bin/activate``)."""
    lines = shell_lines(text)
    activated = next((at for at, line in lines if ACTIVATION.match(line)), len(text))
    return [line for at, line in lines if at < activated and BARE_COMMAND.search(line)]


def test_the_bare_command_check_sees_what_a_new_shell_would_not_find() -> None:
    text = (
        "Set up:\n\n```sh\npython3 -m venv .venv && .venv/bin/pip install -e .\n```\n\n"
        "- a list item:\n\n  ```sh\n  al5d-fw run   # in a list\n  ```\n\n"
        "```sh\n.venv/bin/al5d-fw run && al5d-fw diff A B\nmake  # al5d-fw in a comment\n"
        "```\n\n```sh\nsource .venv/bin/activate\nal5d-fw run\n```\n"
    )
    assert bare_commands_before_activation(text) == [
        "al5d-fw run",
        ".venv/bin/al5d-fw run && al5d-fw diff A B",
    ]
    assert bare_commands_before_activation(text.replace("source .venv", ". .venv")) == [
        "al5d-fw run",
        ".venv/bin/al5d-fw run && al5d-fw diff A B",
    ]
    assert bare_commands_before_activation(text.replace("source .venv/bin/activate", "")) == [
        "al5d-fw run",
        ".venv/bin/al5d-fw run && al5d-fw diff A B",
        "al5d-fw run",
    ]


def test_readme_commands_work_verbatim_after_the_quick_start() -> None:
    """Followed from the top in a new shell: a bare ``al5d-fw`` only once the README has
    said to activate the environment, and that after the two set-up commands."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert bare_commands_before_activation(text) == []
    lines = shell_lines(text)
    activation = [at for at, line in lines if ACTIVATION.match(line)]
    assert activation, "the README never says to activate .venv, yet uses a bare al5d-fw"
    setup_end = text.index(readme_commands()[1])
    assert activation[0] > setup_end


def test_ci_runs_exactly_the_readme_test_command() -> None:
    ci_lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert readme_commands()[1] in ci_lines
    assert "set -euo pipefail" in ci_lines


def test_pyproject_declares_what_the_issue_asks() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    project = meta["project"]
    assert project["name"] == "al5d-fw"
    assert project["requires-python"] == ">=3.11"
    assert project["scripts"]["al5d-fw"] == "al5d_fw.cli:main"
    deps = " ".join(project["dependencies"])
    assert "numpy" in deps and "pyserial" in deps
    test_extra = " ".join(project["optional-dependencies"]["test"])
    for name in ("pytest", "hypothesis", "pytest-benchmark", "cmsisdsp"):
        assert name in test_extra
    testing_extra = " ".join(project["optional-dependencies"]["testing"])
    assert "pytest" in testing_extra and "hypothesis" in testing_extra
    assert project["entry-points"]["pytest11"] == {"al5d_fw": "al5d_fw.testing.plugin"}


def test_package_ships_py_typed() -> None:
    assert (Path(al5d_fw.__file__).parent / "py.typed").is_file()


def test_version_flag(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"al5d-fw {al5d_fw.__version__}"


def test_no_command_prints_usage_and_fails(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage: al5d-fw" in capsys.readouterr().err


def test_unknown_command_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["frobnicate"])
    assert exc.value.code == 2
    assert "invalid choice: 'frobnicate'" in capsys.readouterr().err


def test_console_script_runs_as_a_module() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "al5d_fw", "--version"], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0
    assert done.stdout.startswith("al5d-fw ")


def test_closed_stdout_pipe_ends_quietly(tmp_path: Path) -> None:
    """``al5d-fw ... | head -1``: no traceback when the reader goes away early."""
    recording = tmp_path / "busy.json"
    recording.write_text(
        '{"scenario": {"tasks": [{"name": "A", "priority": 1, "stack_words": 64, '
        '"ops": [{"op": "delay", "ticks": 1}], "at_end": "loop"}], "run_ticks": 20000}}',
        encoding="utf-8",
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "al5d_fw", "rtos-replay", str(recording)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.readline().startswith(b'{"ev": "init"')
    proc.stdout.close()
    stderr = proc.stderr.read()
    assert proc.wait(timeout=60) == 141
    assert b"Traceback" not in stderr


def test_a_fault_of_the_emulated_firmware_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from al5d_fw.rtos.calls import ZeroTimeLoopError
    from al5d_fw.scenario import runner

    def livelock(*args: object, **kwargs: object) -> None:
        raise ZeroTimeLoopError("task AUTO runs without consuming time at tick 7")

    monkeypatch.setattr(runner, "run_scenario", livelock)
    monkeypatch.setattr("al5d_fw.scenario.run_scenario", livelock)
    assert main(["run", "--quiet"]) == 3
    err = capsys.readouterr().err
    assert err == (
        "al5d-fw: the emulated firmware stopped: task AUTO runs without consuming time at tick 7\n"
    )
