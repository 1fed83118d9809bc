"""The text parsers under mutation: every input parses or raises a twmr error.

The scenario-file, command-CSV, log, sweep and parameter readers are Python
(the TOML of a parameter file is parsed in Rust, fuzzed by cargo-fuzz's
``params_toml`` target). Here hypothesis mutates real inputs (the examples,
a short log) with the edits a fuzzer makes: spans deleted, duplicated or
truncated, tokens inserted (``nan``, ``inf``, ``1e400``, huge integers,
brackets, quotes, TOML tables, CSV separators, bytes that are not UTF-8),
and writes the result to a file. The property, from each reader's
docstring: the reader returns, or raises a :class:`twmr.exceptions.TwmrError`
(ConfigError, InputError or ParameterError); never another exception, which
would reach a user as a traceback instead of one line naming the file.

Coverage-guided runs of the same property (atheris) are in
fuzz/python/fuzz_parsers.py, with their figures in docs/fuzzing.md; the
inputs that they found are the regression cases at the end of this file.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twmr
from twmr import batch, config, log
from twmr.exceptions import ConfigError, TwmrError
from twmr.scenario import Samples

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SEEDS = ROOT / "fuzz" / "seeds"

TOKENS = [
    b"nan",
    b"inf",
    b"-inf",
    b"1e400",
    b"-1e-400",
    b"99999999999999999999999",
    b"0",
    b"-1",
    b"1e-320",
    b"true",
    b'""',
    b'"x"',
    b"[]",
    b"[[",
    b"]",
    b"{}",
    b"=",
    b",",
    b",,",
    b"\n",
    b"#",
    b"[robot]",
    b"[command]",
    b"[[events]]",
    b'kind = "csv"',
    b'file = "command.csv"',
    b'file = "robot.toml"',
    b'file = "missing.csv"',
    b"\xff",
    b"\xe6",
    b"\xc3(",
    b"\x00",
    b"\xef\xbb\xbf",
    # Files a reader must not follow or read (special files, and from a
    # result's stored scenario any file at all), sizes past the limits.
    b'file = "/dev/zero"',
    b'file = "/etc/passwd"',
    b'file = "."',
    b"[" * 40,
    b"a." * 40 + b"b = 1",
    b"9" * 400,
    b"n_sines = 100000000",
    b"samples = 1000000000000",
    b"seed = 18446744073709551616",
]


def seeds(*paths: Path) -> list[bytes]:
    return [p.read_bytes() for p in paths]


@st.composite
def mutated(draw: st.DrawFn, corpus: list[bytes]) -> bytes:
    """A seed with up to 6 fuzzer-style edits (each at a drawn position)."""
    data = bytearray(draw(st.sampled_from(corpus)))
    for _ in range(draw(st.integers(0, 6))):
        n = len(data)
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 40)))
        op = draw(st.sampled_from(["delete", "insert", "replace", "duplicate", "truncate"]))
        token = draw(st.sampled_from(TOKENS) | st.binary(max_size=4))
        if op == "delete":
            del data[i:j]
        elif op == "insert":
            data[i:i] = token
        elif op == "replace":
            data[i:j] = token
        elif op == "duplicate":
            data[i:i] = data[i:j]
        else:
            del data[i:]
    return bytes(data)


def only_twmr_errors(read: object, path: Path) -> None:
    with warnings.catch_warnings():
        # An event after the end of a run and the like warn by design.
        warnings.simplefilter("ignore")
        try:
            read(path)  # type: ignore[operator]
        except TwmrError:
            pass


# Each reader gets the same budget; at about 1-5 ms an example the five run
# in a few seconds in all.
FUZZ = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    # What a scenario file may name: a robot file and a command CSV.
    shutil.copy(EXAMPLES / "robot.toml", tmp_path / "robot.toml")
    shutil.copy(EXAMPLES / "command.csv", tmp_path / "command.csv")
    return tmp_path


SCENARIOS = seeds(*sorted(EXAMPLES.glob("*.toml")))


@FUZZ
@given(data=mutated(SCENARIOS))
def test_scenario_files(folder: Path, data: bytes) -> None:
    p = folder / "input.toml"
    p.write_bytes(data)
    only_twmr_errors(config.load, p)


@FUZZ
@given(
    data=mutated(seeds(*sorted((SEEDS / "py_command_csv").iterdir()))),
    columns=st.sampled_from([(0, 1), (1, 0), (-1, 0), (5, 1), ("t", "d"), ("time", "d")]),
    interpolation=st.sampled_from(["pchip", "linear", "spline"]),
)
def test_command_csv(
    tmp_path: Path, data: bytes, columns: tuple[str | int, str | int], interpolation: str
) -> None:
    p = tmp_path / "command.csv"
    p.write_bytes(data)

    def read(path: Path) -> None:
        Samples.from_csv(
            path, interpolation=interpolation, time_column=columns[0], position_column=columns[1]
        )

    only_twmr_errors(read, p)


@FUZZ
@given(data=mutated(seeds(*sorted((SEEDS / "py_log_csv").iterdir()))))
def test_log_csv(tmp_path: Path, data: bytes) -> None:
    p = tmp_path / "log.csv"
    p.write_bytes(data)
    only_twmr_errors(log.read_log, p)


@FUZZ
@given(data=mutated(seeds(EXAMPLES / "sweep.toml")))
def test_sweep_file(tmp_path: Path, data: bytes) -> None:
    p = tmp_path / "sweep.toml"
    p.write_bytes(data)
    only_twmr_errors(batch.load_sweep, p)


@FUZZ
@given(data=mutated(seeds(*sorted((SEEDS / "params_toml").iterdir()))))
def test_parameter_file(tmp_path: Path, data: bytes) -> None:
    p = tmp_path / "robot.toml"
    p.write_bytes(data)
    only_twmr_errors(twmr.RobotParams.from_toml, p)


@FUZZ
@given(data=mutated(SCENARIOS))
def test_result_archives(folder: Path, data: bytes) -> None:
    # A result whose stored scenario is a mutated scenario file: it loads or
    # raises a twmr error, and loading reads no file but the archive (the
    # stored scenario may name robot.toml and command.csv, which exist here).
    import io
    import json
    import os
    import sys
    import zipfile

    import numpy as np

    members = _result_members()
    meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
    # File names made absolute, so that a reader that followed them would
    # find robot.toml and command.csv (a relative name resolves nowhere).
    meta["scenario"] = data.replace(b'file = "', f'file = "{folder}/'.encode()).decode(
        "utf-8", "replace"
    )
    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps(meta)), allow_pickle=False)
    p = folder / "r.npz"
    with zipfile.ZipFile(p, "w") as z:
        for n, b in {**members, "meta.npy": buf.getvalue()}.items():
            z.writestr(n, b)
    opened: list[str] = []
    _OPENED.append(opened)
    if len(_OPENED) == 1:
        sys.addaudithook(_audit)
    try:
        only_twmr_errors(twmr.SimResult.load, p)
    finally:
        _OPENED.remove(opened)
    assert all(os.path.basename(f) == "r.npz" for f in opened), opened


_OPENED: list[list[str]] = []
_MEMBERS: dict[str, bytes] = {}


def _audit(event: str, args: tuple[object, ...]) -> None:
    if _OPENED and event == "open" and args and isinstance(args[0], str):
        _OPENED[-1].append(args[0])


def _result_members() -> dict[str, bytes]:
    import tempfile
    import zipfile

    if not _MEMBERS:
        r = twmr.simulate(twmr.Scenario(command=twmr.Hold(), duration=0.01))
        with tempfile.TemporaryDirectory() as d, zipfile.ZipFile(r.save(Path(d) / "g.npz")) as z:
            _MEMBERS.update({n: z.read(n) for n in z.namelist()})
    return dict(_MEMBERS)


# ---------------------------------------------------------------- found by fuzzing
# Each reader raised a bare UnicodeDecodeError (a ValueError, but not a twmr
# error, and a traceback rather than one line naming the file) on a file that
# is not UTF-8: atheris found it for read_log with the single byte 0xe6 and
# for load_sweep with b"]\xdf\n"; the scenario and parameter readers had the
# same `read_text` without the handler.
@pytest.mark.parametrize(
    ("read", "name"),
    [
        (log.read_log, "log.csv"),
        (batch.load_sweep, "sweep.toml"),
        (config.load, "scenario.toml"),
        (twmr.RobotParams.from_toml, "robot.toml"),
        (Samples.from_csv, "command.csv"),
    ],
)
@pytest.mark.parametrize("data", [b"\xe6", b"]\xdf\n"])
def test_non_utf8_file_is_a_config_error(
    tmp_path: Path, read: object, name: str, data: bytes
) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(ConfigError, match=name):
        read(p)  # type: ignore[operator]


def test_docs_name_every_fuzz_target() -> None:
    """docs/fuzzing.md lists every cargo-fuzz target of fuzz/Cargo.toml and
    every atheris target of fuzz/python/fuzz_parsers.py, and CI runs every
    cargo-fuzz target (it loops over `cargo fuzz list`)."""
    import re
    import tomllib

    doc = (ROOT / "docs" / "fuzzing.md").read_text(encoding="utf-8")
    manifest = tomllib.loads((ROOT / "fuzz" / "Cargo.toml").read_text(encoding="utf-8"))
    rust = [b["name"] for b in manifest["bin"]]
    assert sorted(rust) == sorted(p.stem for p in (ROOT / "fuzz" / "fuzz_targets").glob("*.rs"))
    harness = (ROOT / "fuzz" / "python" / "fuzz_parsers.py").read_text(encoding="utf-8")
    m = re.search(r"for f in \(([^)]*)\)", harness)
    assert m is not None
    python = [n.strip() for n in m.group(1).split(",") if n.strip()]
    assert len(rust) == 5 and len(python) == 7
    for name in rust + python:
        assert f"| `{name}` |" in doc, name
    assert "$(cargo fuzz list)" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
