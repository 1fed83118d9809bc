"""Coverage-guided fuzzing of twmr's Python parsers with atheris.

The scenario-file and CSV parsers are Python (cargo-fuzz cannot reach
them), so atheris (libFuzzer for Python) drives them::

    pip install atheris
    python fuzz/python/fuzz_parsers.py TARGET [libFuzzer options] [CORPUS ...]

TARGET is one of:

- ``scenario``: :func:`twmr.config.load` on a file with these bytes (a
  scenario file; ``robot.file`` / ``command.file`` resolve in its folder,
  which holds examples/robot.toml and examples/command.csv, so the fuzzer
  can reach them by name);
- ``command_csv``: :meth:`twmr.scenario.Samples.from_csv` on a file with
  these bytes (columns by index or by a header name chosen by the fuzzer);
- ``log_csv``: :func:`twmr.log.read_log` on a file with these bytes;
- ``sweep``: :func:`twmr.batch.load_sweep` on a file with these bytes;
- ``params``: :meth:`twmr.RobotParams.from_toml` on a file with these
  bytes (the Python side: reading, the plausibility check; the TOML itself
  is parsed in Rust, which the cargo-fuzz target params_toml covers);
- ``result``: :meth:`twmr.SimResult.load` on a crafted archive: a real
  result's members with the stored scenario text (which may name files:
  the fuzzer can reach ``robot.toml``, ``command.csv``, a FIFO and
  ``/dev/zero`` by name) and the metadata's JSON fields replaced by fuzzed
  text, and any member's bytes cut or replaced. Beyond the property below,
  loading must open no file but the archive (an audit hook watches);
- ``options``: every controller kind's options given values the fuzzer
  builds from bools, complex numbers, numpy scalars and 0-d arrays of every
  dtype, huge and negative integers, NaN, infinities, text and containers;
  a refusal must name the option.

The property: every input either parses or raises a
:class:`twmr.exceptions.TwmrError` (each parser documents ConfigError,
InputError or ParameterError); any other exception, a crash or a hang
(``-timeout``) is a finding. docs/fuzzing.md has the runs and what they
found; tests/test_fuzz_parsers.py runs the same property under hypothesis
in CI.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path

import atheris
import numpy as np

with atheris.instrument_imports(include=["twmr"]):
    import twmr
    from twmr import batch, config, log
    from twmr.exceptions import TwmrError
    from twmr.scenario import Samples

ROOT = Path(__file__).resolve().parents[2]
WORK = Path(tempfile.mkdtemp(prefix="twmr-fuzz-"))
shutil.copy(ROOT / "examples" / "robot.toml", WORK / "robot.toml")
shutil.copy(ROOT / "examples" / "command.csv", WORK / "command.csv")
COLUMNS: list[str | int] = [0, 1, 2, -1, "t", "d", "time", "position"]


def _write(data: bytes, suffix: str = ".csv") -> Path:
    path = WORK / f"input{suffix}"
    path.write_bytes(data)
    return path


def scenario(data: bytes) -> None:
    config.load(_write(data, ".toml"))


def command_csv(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    tc = COLUMNS[fdp.ConsumeIntInRange(0, len(COLUMNS) - 1)]
    pc = COLUMNS[fdp.ConsumeIntInRange(0, len(COLUMNS) - 1)]
    mode = ("pchip", "linear", "spline")[fdp.ConsumeIntInRange(0, 2)]
    path = _write(fdp.ConsumeBytes(fdp.remaining_bytes()))
    Samples.from_csv(path, interpolation=mode, time_column=tc, position_column=pc)


def log_csv(data: bytes) -> None:
    log.read_log(_write(data))


def sweep(data: bytes) -> None:
    batch.load_sweep(_write(data, ".toml"))


def params(data: bytes) -> None:
    twmr.RobotParams.from_toml(_write(data, ".toml"))


_GOOD: dict[str, bytes] = {}
_OPENED: list[str] = []
_WATCH = [False]


def _audit(event: str, args: tuple[object, ...]) -> None:
    if _WATCH[0] and event == "open" and args and isinstance(args[0], (str, bytes)):
        _OPENED.append(os.fsdecode(args[0]))


def _members() -> dict[str, bytes]:
    """The members of a real result's npz (made once)."""
    if not _GOOD:
        r = twmr.simulate(twmr.Scenario(command=twmr.Hold(), duration=0.01))
        with zipfile.ZipFile(r.save(WORK / "good.npz")) as z:
            _GOOD.update({n: z.read(n) for n in z.namelist()})
        os.mkfifo(WORK / "fifo")
        sys.addaudithook(_audit)
    return dict(_GOOD)


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


_FIELDS = ["scenario", "fallen", "status", "controller_options", "controller_model", "format"]


def result(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    members = _members()
    meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
    mode = fdp.ConsumeIntInRange(0, 2)
    if mode == 0:  # the stored scenario, as text (file references included)
        meta["scenario"] = fdp.ConsumeUnicodeNoSurrogates(fdp.ConsumeIntInRange(0, 4000))
    elif mode == 1:  # a metadata field, as JSON text
        field = _FIELDS[fdp.ConsumeIntInRange(0, len(_FIELDS) - 1)]
        try:
            meta[field] = json.loads(fdp.ConsumeUnicodeNoSurrogates(200))
        except ValueError:
            return
    else:  # a member's bytes
        names = sorted(members)
        name = names[fdp.ConsumeIntInRange(0, len(names) - 1)]
        members[name] = fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, 2000))
    if mode != 2:
        members["meta.npy"] = _npy(np.array(json.dumps(meta)))
    path = WORK / "input.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for n, b in members.items():
            z.writestr(n, b)
    _OPENED.clear()
    _WATCH[0] = True
    try:
        twmr.SimResult.load(path)
    finally:
        _WATCH[0] = False
        others = [p for p in _OPENED if Path(p).name != "input.npz"]
        if others:
            raise AssertionError(f"SimResult.load opened {others}")


_KINDS = [(k, row[0]) for k in twmr.kinds.NAMES for row in twmr._core.option_schema(k)]
_ODD: list[object] = [
    True,
    False,
    np.bool_(True),
    1j,
    np.complex128(1),
    "1",
    b"1",
    None,
    [],
    {},
    10**400,
    -(10**400),
    2**64,
    -1,
    float("nan"),
    float("inf"),
]
_DTYPES = ["bool", "int8", "uint64", "float32", "float64", "complex64", "U3", "object"]


def options(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    kind, name = _KINDS[fdp.ConsumeIntInRange(0, len(_KINDS) - 1)]
    pick = fdp.ConsumeIntInRange(0, 4)
    value: object
    if pick == 0:
        value = _ODD[fdp.ConsumeIntInRange(0, len(_ODD) - 1)]
    elif pick == 1:
        value = np.array(fdp.ConsumeIntInRange(-5, 5)).astype(
            _DTYPES[fdp.ConsumeIntInRange(0, len(_DTYPES) - 1)]
        )
    elif pick == 2:
        value = fdp.ConsumeRegularFloat() if fdp.ConsumeBool() else fdp.ConsumeFloat()
    elif pick == 3:
        value = fdp.ConsumeInt(fdp.ConsumeIntInRange(1, 80))
    else:
        value = [fdp.ConsumeFloat(), fdp.ConsumeFloat()][: fdp.ConsumeIntInRange(0, 2)]
    try:
        twmr.kinds.get(kind).cls(**{name: value})
    except TwmrError as e:
        if name not in str(e) or "\n" in str(e):
            raise AssertionError(f"{kind} option {name}={value!r}: {e}") from None
        raise


TARGETS = {f.__name__: f for f in (scenario, command_csv, log_csv, sweep, params, result, options)}


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in TARGETS:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(TARGETS)}}} [libFuzzer options]")
    target = TARGETS[sys.argv[1]]

    def one(data: bytes) -> None:
        with warnings.catch_warnings():
            # A scenario's warnings (an event after the end, ...) are
            # documented behaviour, not findings.
            warnings.simplefilter("ignore")
            try:
                target(data)
            except TwmrError:
                pass

    atheris.Setup([sys.argv[0], *sys.argv[2:]], one)
    try:
        atheris.Fuzz()
    finally:
        shutil.rmtree(WORK, ignore_errors=True)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()
