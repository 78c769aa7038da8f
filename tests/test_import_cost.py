"""Issue 13 item 4: the firmware path (board, run, bless, diff, serve, client, play) never
imports numpy, matplotlib or pyvcd; only analysis, plots, VCD export and the user's C do.

Each check runs a fresh interpreter, so that nothing the test session imported counts.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("numpy", "matplotlib", "vcd")
FIRMWARE_PATH = (
    "al5d_fw.board",
    "al5d_fw.scenario",
    "al5d_fw.link.server",
    "al5d_fw.host.client",
    "al5d_fw.host.play",
    "al5d_fw.trace.diff",
    "al5d_fw.cli",
)


def run_python(code: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize("module", FIRMWARE_PATH)
def test_firmware_modules_import_no_heavy_package(module: str) -> None:
    code = f"import sys, {module}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    result = run_python(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [], (
        f"import {module} imported {result.stdout.strip()}; "
        f"see python -X importtime -c 'import {module}'"
    )


BLOCKED = f"""
import sys
for name in {HEAVY!r}:
    sys.modules[name] = None  # importing it now raises ImportError, naming the importer
"""

COMMANDS = (
    BLOCKED
    + r"""
from pathlib import Path
from al5d_fw.cli import main
from al5d_fw.host import Client, play_program
from al5d_fw.host.program_file import load_program
from al5d_fw.link import ServeOptions, Server

out = Path(sys.argv[1])
scenario = out / "pick_and_place.toml"
assert main(["run", "--quiet", str(scenario), "--trace", str(out / "run.trace")]) == 0
assert main(["bless", str(scenario)]) == 0
assert main(["diff", str(out / "run.trace"), str(out / "pick_and_place.trace")]) == 0
options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=20.0)
with Server(options, log=lambda text: None) as server:
    assert server.tcp_address is not None
    with Client(f"socket://127.0.0.1:{server.tcp_address[1]}", timeout=10) as arm:
        assert arm.power_on().ok
        assert arm.x(250).angles is not None  # the inverse kinematics on the scalar port
        assert arm.joint(0, 10).pose is not None  # the forward kinematics
        program = load_program(out / "pick_and_place.txt")
        assert play_program(arm, program, speed=20.0).passes == 1
"""
)


def test_firmware_commands_run_without_heavy_packages(tmp_path: Path) -> None:
    """run, bless, diff, serve with the client and play, with numpy, matplotlib and pyvcd
    made unimportable: any import of them on the way fails the run."""
    for name in ("pick_and_place.toml", "pick_and_place.txt"):
        shutil.copy(ROOT / "golden" / name, tmp_path / name)
    result = run_python(COMMANDS, str(tmp_path))
    assert result.returncode == 0, result.stderr


def test_the_pytest_plugin_imports_the_emulator_only_when_a_fixture_is_used() -> None:
    """The plugin loads in every pytest run where al5d-fw is installed (issue 17)."""
    code = "import sys, al5d_fw.testing.plugin; print('al5d_fw.board' in sys.modules)"
    result = run_python(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["False"]
