"""The C examples (examples/c/paper.c, samples.c, imu.c) against the Python
package.

The example runs the paper scenario through the C ABI (crates/twmr-ffi): the
controller ticks and the plant's RK4 substeps are the same Rust functions, in
the same order, as the simulator behind ``twmr.simulate``, so its torques must
equal Python's bit for bit, not merely closely. The test builds the static
library (one ``cargo build``, a no-op when CI has built it already), compiles
the example with gcc as C99 with ``-Wall -Wextra -Werror``, runs it, and
compares. Without gcc or cargo it skips, except under CI (``CI`` set), where
it fails instead: the check must not silently vanish there.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import twmr
from twmr import kinds, scenarios
from twmr.sensing import Imu

ROOT = Path(__file__).resolve().parents[1]
# Every controller kind: the C library's list is the core's, as Python's is.
CONTROLLERS = {name: kind.cls for name, kind in kinds.KINDS.items()}


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{tool} is required in CI for the C example")
        pytest.skip(f"{tool} not found")
    return path


@pytest.fixture(scope="module")
def static_library() -> Path:
    cargo = _need("cargo")
    # The workspace's release build, as CI's: the same features, so a no-op
    # after it (`-p twmr-ffi` alone would unify other features and compile
    # the core again).
    build = [cargo, "build", "--release", "-q", "--workspace"]
    subprocess.run(build, cwd=ROOT, check=True)
    meta = subprocess.run(
        [cargo, "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "release" / "libtwmr.a"


def _compile(
    name: str, lib: Path, tmp_path_factory: pytest.TempPathFactory, source: Path | None = None
) -> Path:
    gcc = _need("gcc")
    exe = tmp_path_factory.mktemp("c") / name
    subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-I",
            str(ROOT / "crates/twmr-ffi/include"),
            str(source or ROOT / f"examples/c/{name}.c"),
            str(lib),
            "-lm",
            "-lpthread",
            "-ldl",
            "-o",
            str(exe),
        ],
        check=True,
    )
    return exe


@pytest.fixture(scope="module")
def paper_binary(static_library: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _compile("paper", static_library, tmp_path_factory)


@pytest.fixture(scope="module")
def samples_binary(static_library: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _compile("samples", static_library, tmp_path_factory)


@pytest.fixture(scope="module")
def imu_binary(static_library: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _compile("imu", static_library, tmp_path_factory)


def _metric(out: str, name: str) -> float:
    m = re.search(rf"^{name}\s+(\S+)", out, re.MULTILINE)
    assert m is not None, out
    return float(m.group(1))


def _c_torques(
    binary: Path, kind: str, tmp_path: Path, options: dict[str, object] | None = None
) -> tuple[str, np.ndarray]:
    """Run the C program with controller ``kind`` and ``options`` (as its
    NAME=VALUE arguments); its output and torques."""
    torques = tmp_path / "tau.bin"
    args = [f"{k}={_c_value(v)}" for k, v in (options or {}).items()]
    run = subprocess.run(
        [str(binary), kind, str(torques), *args], check=True, capture_output=True, text=True
    )
    return run.stdout, np.fromfile(torques, dtype=np.float64).reshape(-1, 3)


def _c_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return ",".join(repr(float(x)) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


def _run_and_compare(
    binary: Path,
    kind: str,
    scenario: twmr.Scenario,
    tmp_path: Path,
    options: dict[str, object] | None = None,
) -> tuple[str, twmr.SimResult]:
    """Run the C program with controller ``kind`` and ``options`` and Python
    on ``scenario`` with the same keywords; assert that the torques are equal
    bit for bit (21 s at 1 kHz), and return the program's output and
    Python's run."""
    stdout, c_tau = _c_torques(binary, kind, tmp_path, options)
    res = twmr.simulate(scenario, CONTROLLERS[kind](**(options or {})))
    assert c_tau.shape == res.tau.shape == (21000, 3)
    # Bit for bit: compare the IEEE-754 patterns, not values within a tolerance.
    same = c_tau.view(np.uint64) == np.ascontiguousarray(res.tau).view(np.uint64)
    assert same.all(), f"first difference at tick {np.argwhere(~same.all(axis=1))[0][0]}"
    return stdout, res


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_c_example_torques_are_bit_identical_to_python(
    paper_binary: Path, tmp_path: Path, kind: str
) -> None:
    # The paper scenario: 3 kg load the controller's model lacks, 1 s hold,
    # trapezoid (50), 21 s at 1 kHz.
    stdout, res = _run_and_compare(paper_binary, kind, scenarios.paper(), tmp_path)
    # The printed metrics are Python's: identical states give the same RMS
    # error up to the order of summation (numpy sums pairwise), far below the
    # 6 printed decimals.
    m = res.metrics()
    assert re.search(r"^rms_position_error\s+\d+\.\d{6} m$", stdout, re.MULTILINE)
    assert abs(_metric(stdout, "rms_position_error") - m["rms_position_error"]) <= 5e-7
    assert abs(_metric(stdout, "max_position_error") - m["max_position_error"]) <= 5e-7
    assert _metric(stdout, "fallen") == m["fallen"]


@pytest.mark.parametrize(
    ("kind", "options"),
    [
        ("pfc", {"preset": "offset_free"}),
        ("pfc", {"preset": "ideal", "t_clrt": 0.5, "preview": False, "n_h": 2}),
        ("pfc", {"output_weights": (1.0, 0.3), "speed_estimate": "encoders"}),
        ("cascade", {"preset": "tuned"}),
        ("lqr", {"preset": "ideal", "q_integral": 2.0}),
        ("mpc", {"horizon": 10, "block": 30}),
    ],
)
def test_c_options_by_name_are_pythons_keywords_bit_for_bit(
    paper_binary: Path, tmp_path: Path, kind: str, options: dict[str, object]
) -> None:
    # The C program sets each NAME=VALUE through the setter of the option's
    # kind (twmr_controller_option_kind), in the order given (the preset
    # first): the controller Python builds from the same keywords.
    _, res = _run_and_compare(paper_binary, kind, scenarios.paper(), tmp_path, options)
    default = twmr.simulate(scenarios.paper(), CONTROLLERS[kind]())
    assert not np.array_equal(res.tau, default.tau), "the options changed nothing"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["pfc", "-", "no_such_option=1"], "no controller kind or option has this name"),
        (["pfc", "-", "t_clrt=fast"], "the option takes another kind of value"),
        (["pfc", "-", "preset=robust"], "out of range"),
        (["pfc", "-", "load_update_period=5"], "applies only with another option"),
        (["pfc", "-", "t_clrt"], "expected NAME=VALUE"),
        (["no_such_kind"], "usage:"),
    ],
)
def test_c_example_refuses_bad_options_with_the_status_message(
    paper_binary: Path, args: list[str], message: str
) -> None:
    run = subprocess.run([str(paper_binary), *args], capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    assert message in run.stderr
    if args[0] == "no_such_kind":
        # The usage line lists the library's kinds: the core's.
        assert "|".join(kinds.NAMES) in run.stderr


def _paper_waypoints() -> twmr.Samples:
    # examples/c/samples.c's command: the trapezoid (50) after a 1 s hold at
    # t = 0, 1, ..., 21 s, written with the C program's formulas (every value
    # a multiple of 1/4, exact in binary, so both sides have the same
    # doubles), and a yaw of 0.4 rad from 7 s to 11 s; a cubic spline.
    t = [float(i) for i in range(22)]
    d = []
    for ti in t:
        tau = ti - 1.0
        if tau <= 0.0:
            d.append(0.0)
        elif tau <= 5.0:
            d.append(0.75 * tau * tau)
        elif tau <= 10.0:
            d.append(18.75 + 7.5 * (tau - 5.0))
        elif tau <= 15.0:
            s = tau - 10.0
            d.append(56.25 + 7.5 * s - 0.75 * s * s)
        else:
            d.append(75.0)
    phi = [0.4 if 7 <= i <= 11 else 0.0 for i in range(22)]
    return twmr.Samples(t=tuple(t), d=tuple(d), interpolation="spline", phi=tuple(phi))


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_c_sampled_command_without_heap_is_bit_identical_to_python_samples(
    samples_binary: Path, tmp_path: Path, kind: str
) -> None:
    # The C program fits the waypoints into its own static knot array and the
    # controller reads them from there (no heap); Python's `Samples` command
    # is fitted into a shared heap buffer. Both paths run the same fit and the
    # same evaluation (crates/twmr-core/src/command.rs), so the closed loops
    # are the same floating-point computation: torques equal to the bit.
    scenario = dataclasses.replace(scenarios.paper(), command=_paper_waypoints())
    stdout, res = _run_and_compare(samples_binary, kind, scenario, tmp_path)
    # The run turned (the yaw profile was followed: the wheels differ) and the
    # printed RMS error is Python's, to its 6 decimals.
    assert np.abs(res.tau[:, 0] - res.tau[:, 1]).max() > 1e-3
    m = res.metrics()
    assert abs(_metric(stdout, "rms_position_error") - m["rms_position_error"]) <= 5e-7
    assert _metric(stdout, "fallen") == m["fallen"]


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_c_raw_imu_example_is_pythons_raw_imu_run(
    imu_binary: Path, tmp_path: Path, kind: str
) -> None:
    # examples/c/imu.c hands the controller the encoders' channels and a raw
    # IMU with a 0.02 rad/s gyro bias through twmr_controller_tick_imu,
    # computing the IMU's channels as the simulator's raw IMU does
    # (twmr.sensing.Imu(), on the axle). The controller is the same code;
    # the one difference is sin and cos of the true pitch in the IMU model,
    # the C library's in the example and the libm crate's in twmr (the
    # ABI's tick_imu itself is bit-identical to the simulator's:
    # crates/twmr-ffi/tests/abi.rs feeds it the core's sensor model).
    stdout, c_tau = _c_torques(imu_binary, kind, tmp_path)
    scenario = dataclasses.replace(scenarios.paper(), imu=Imu(), gyro_bias=0.02)
    res = twmr.simulate(scenario, CONTROLLERS[kind]())
    assert c_tau.shape == res.tau.shape == (21000, 3)
    # Not bit for bit: the two sines differ in the last bit for some
    # pitches, from the first ticks on. In the stable closed loop those
    # differences stay at the rounding level (about 1e-12 N m at most over
    # the run for every kind); 1e-9 N m leaves room for the platform's
    # sin/cos, and a real difference (a channel swapped or a sign) is
    # orders of magnitude larger.
    assert np.abs(c_tau - res.tau).max() < 1e-9
    m = res.metrics()
    assert abs(_metric(stdout, "rms_position_error") - m["rms_position_error"]) <= 5e-7
    assert _metric(stdout, "fallen") == m["fallen"] == 0
    # The controller found the gyro's bias.
    assert abs(_metric(stdout, "gyro_bias_estimate") - 0.02) < 1e-3


def test_the_storage_sizes_the_docs_give_are_the_librarys(
    static_library: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    # docs/c_abi.md and BENCHMARKS.md tell a firmware author how many bytes
    # each kind needs (`twmr_controller_size_for`); they must be what the
    # library returns, which moves whenever a kind's state grows.
    src = tmp_path_factory.mktemp("sizes") / "sizes.c"
    kinds_ = list(CONTROLLERS)
    src.write_text(
        '#include <stdio.h>\n#include "twmr.h"\nint main(void) {\n'
        + "".join(
            f'    printf("{k} %lu\\n", (unsigned long)twmr_controller_size_for("{k}"));\n'
            for k in kinds_
        )
        + "    return 0;\n}\n"
    )
    exe = _compile("sizes", static_library, tmp_path_factory, source=src)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    sizes = {k: int(v) for k, v in (line.split() for line in out.splitlines())}
    doc = " ".join((ROOT / "docs/c_abi.md").read_text(encoding="utf-8").split())
    for k, label in (("pfc", "PFC"), ("cascade", "cascade"), ("lqr", "LQR"), ("mpc", "MPC")):
        assert f"{sizes[k]:,} for the {label}" in doc, (k, sizes[k])
    bench = " ".join((ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").split())
    assert f"{sizes['pfc']:,} bytes for the PFC, {sizes['mpc']:,} for the MPC" in bench
