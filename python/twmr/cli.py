"""The ``twmr`` command.

``twmr params [--toml] [--params FILE]``
    Print the robot parameters (the reference robot by default) as a table with
    the paper's symbols, or as TOML.
``twmr equilibrium [--load-mass KG] [--arm-angle DEG] [--params FILE]``
    Print the balanced posture, the holding torques and the open-loop poles of
    the linearization about it.
``twmr reproduce [--out DIR] [--doc FILE] [--quiet]``
    Run the paper's experiments and the variants of the reproduction report;
    write the figures (Fig. 7-10 and the PFC as printed), ``metrics.csv`` and
    ``summary.md`` into DIR (default ``results``); with ``--doc``, rewrite the
    tables of that Markdown file.

User mistakes (a bad file, an out-of-range value) print one line on stderr and
exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams
from twmr.plant import Plant


def _load(path: str | None) -> RobotParams:
    return RobotParams() if path is None else RobotParams.from_toml(path)


def _params(args: argparse.Namespace) -> None:
    p = _load(args.params)
    if args.toml:
        sys.stdout.write(p.to_toml())
        return
    values = p.to_dict()
    print(f"{'name':<28} {'symbol':<12} {'value':<24} unit")
    for name, symbol, unit in RobotParams.symbols():
        v = values[name]
        shown = ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"
        print(f"{name:<28} {symbol:<12} {shown:<24} {unit}")


def _equilibrium(args: argparse.Namespace) -> None:
    plant = Plant(_load(args.params))
    x0, tau0 = plant.equilibrium(load_mass=args.load_mass, arm_angle=math.radians(args.arm_angle))
    a, _ = plant.linearize(x0, tau0)
    poles = np.linalg.eigvals(a)
    load = plant.params.load_mass if args.load_mass is None else args.load_mass
    print(f"load mass            {load:g} kg, arm at {args.arm_angle:g} deg from vertical")
    print(f"pitch theta_p        {math.degrees(x0[2]):.3f} deg")
    print(f"arm angle theta_a    {math.degrees(x0[3]):.3f} deg (relative to the body)")
    print(f"holding torque tau_a {tau0[2]:.4f} N m (motor side); wheels 0 N m")
    print(f"a1, b1               {plant.a1:.4f} N m, {plant.b1(x0[2], x0[3]):.4f} N m")
    shown = ", ".join(f"{z.real:+.3f}{z.imag:+.3f}j" for z in sorted(poles, key=lambda z: -z.real))
    print(f"open-loop poles      {shown} (1/s)")


def _reproduce(args: argparse.Namespace) -> None:
    from twmr import reproduce

    def say(message: str) -> None:
        if not args.quiet:
            print(message, file=sys.stderr)

    say(f"twmr reproduce: simulating {len(reproduce.EXPERIMENTS)} runs ...")
    results = reproduce.run()
    say(f"twmr reproduce: writing figures and tables to {args.out}/ ...")
    try:
        paths = reproduce.write(args.out, results)
    except OSError as e:
        raise ConfigError(f"cannot write to {args.out}: {e.strerror}") from None
    if args.doc:
        reproduce.update_doc(args.doc, results)
        paths.append(Path(args.doc))
    for p in paths:
        print(p)
    m = results["pfc"].metrics()
    say(
        f"PFC: RMS error {m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m; "
        f"cascade: RMS {results['cascade'].metrics()['rms_position_error']:.3f} m"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``twmr`` console script; returns the exit status."""
    parser = argparse.ArgumentParser(prog="twmr", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("params", help="print the robot parameters")
    p.add_argument("--toml", action="store_true", help="print TOML instead of a table")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML)")
    p.set_defaults(run=_params)
    e = sub.add_parser("equilibrium", help="balanced posture and open-loop poles")
    e.add_argument("--load-mass", type=float, default=None, metavar="KG")
    e.add_argument("--arm-angle", type=float, default=90.0, metavar="DEG")
    e.add_argument("--params", metavar="FILE", help="robot parameters (TOML)")
    e.set_defaults(run=_equilibrium)
    r = sub.add_parser("reproduce", help="run the paper's experiments, write figures and tables")
    r.add_argument("--out", default="results", metavar="DIR", help="output folder (results)")
    r.add_argument("--doc", metavar="FILE", help="also rewrite the tables of this Markdown file")
    r.add_argument("--quiet", action="store_true", help="no progress messages")
    r.set_defaults(run=_reproduce)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except TwmrError as err:
        print(f"twmr {args.command}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
