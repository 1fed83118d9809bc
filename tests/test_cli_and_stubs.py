"""The ``twmr`` command end to end, and the hand-written stubs against the module."""

import shutil
import subprocess
import sys

import pytest

import twmr


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "twmr", *args], capture_output=True, text=True, timeout=120
    )


def test_params_table_and_toml_round_trip(tmp_path):
    out = run("params")
    assert out.returncode == 0 and "wheel_radius" in out.stdout and "R_w" in out.stdout
    toml = run("params", "--toml")
    path = tmp_path / "robot.toml"
    path.write_text(toml.stdout, encoding="utf-8")
    assert twmr.RobotParams.from_toml(path) == twmr.RobotParams()


def test_equilibrium_reports_the_lean():
    out = run("equilibrium", "--load-mass", "3")
    assert out.returncode == 0
    assert "-18.663 deg" in out.stdout


def test_user_errors_are_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("load_mass = -3\n", encoding="utf-8")
    out = run("equilibrium", "--params", str(bad))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "load_mass" in out.stderr
    assert "Traceback" not in out.stderr
    missing = run("params", "--params", str(tmp_path / "nope.toml"))
    assert missing.returncode == 2 and "nope.toml" in missing.stderr


@pytest.mark.skipif(shutil.which("stubgen") is None, reason="mypy is not installed")
def test_stubs_match_the_extension_module():
    # _core.pyi is hand-written; stubtest imports the compiled module and checks
    # every name, signature and class in the stub against it.
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "twmr._core"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.skipif(shutil.which("stubgen") is None, reason="mypy is not installed")
def test_package_type_checks_strictly():
    # pyproject's [tool.mypy] runs strict mode over python/twmr.
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-m", "mypy"], capture_output=True, text=True, timeout=300, cwd=root
    )
    assert out.returncode == 0, out.stdout + out.stderr
