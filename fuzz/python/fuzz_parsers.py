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
  is parsed in Rust, which the cargo-fuzz target params_toml covers).

The property: every input either parses or raises a
:class:`twmr.exceptions.TwmrError` (each parser documents ConfigError,
InputError or ParameterError); any other exception, a crash or a hang
(``-timeout``) is a finding. docs/fuzzing.md has the runs and what they
found; tests/test_fuzz_parsers.py runs the same property under hypothesis
in CI.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

import atheris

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


TARGETS = {f.__name__: f for f in (scenario, command_csv, log_csv, sweep, params)}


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
