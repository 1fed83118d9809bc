"""The log subcommands of the ``twmr`` command: ``replay``, ``identify``, ``design``.

``twmr replay LOG --controller KIND [--model FILE] [--scenario FILE] [--set K=V ...] [--csv OUT]``
    Feed a log's measurements through a fresh controller and print how its
    torques compare with the logged ones (``bit-identical`` for a log twmr
    wrote of the same controller). Options and model: the log's own (twmr
    logs record them) unless ``--scenario`` (its ``[model]`` and
    ``[KIND]`` tables) or ``--model`` is given; ``--set`` overrides single
    options (TOML values: ``--set n_h=3 --set preview=false``).
``twmr identify LOG [--out robot.toml] [--prior FILE] [--window S] [--pitch-from angle|gyro]``
    Identify the base parameters, print them with their standard errors and
    what the log cannot identify, and write a RobotParams file.
``twmr design ROBOT.toml [--load-mass KG] [--objective offset|speed] [--b3-error F]``
    Print the recommended PFC design for that robot as a ``[pfc]`` table for
    a scenario file, with its margins.
"""

from __future__ import annotations

import argparse
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

from twmr import kinds
from twmr._checks import check_toml
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams


def _controller(kind: str, model: RobotParams | None, options: dict[str, Any]) -> Any:
    return kinds.get(kind).cls(model, **options)


def _set_options(pairs: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set: expected KEY=VALUE, got {pair!r}")
        text = f"v = {value.strip()}"
        check_toml(text, f"--set {key.strip()}")
        try:
            out[key.strip()] = tomllib.loads(text)["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()  # a bare string such as paper_45
    return out


def _replay(args: argparse.Namespace) -> None:
    from twmr.log import read_log
    from twmr.replay import replay

    lg = read_log(args.log)
    # The metadata's types are checked by read_log.
    meta = lg.meta.get("controller") or {}
    model: RobotParams | None = None
    options: dict[str, Any] = {}
    if meta.get("kind") == args.controller:
        options = dict(meta.get("options") or {})
        if meta.get("model") is not None:
            try:
                model = RobotParams(**meta["model"])
            except TwmrError as e:
                raise ConfigError(
                    f"{args.log}: the log's metadata `controller.model`: {e}"
                ) from None
    if args.scenario:
        from twmr import config

        spec = config.load(args.scenario)
        model = spec.model
        options = spec.controller_options(args.controller)
    if args.model:
        model = RobotParams.from_toml(Path(args.model))
    options.update(_set_options(args.set or []))
    result = replay(lg, _controller(args.controller, model, options))
    print(f"{'log':<22} {args.log} ({len(lg)} rows, {lg.t[-1] - lg.t[0]:g} s)")
    print(f"{'controller':<22} {result.controller}")
    if result.identical():
        print(f"{'torques':<22} bit-identical to the log")
    else:
        mx, rms = result.max_abs_difference(), result.rms_difference()
        for i, n in enumerate(("tau_r", "tau_l", "tau_a")):
            print(f"{n + ' difference':<22} max {mx[i]:.4g} N m, RMS {rms[i]:.4g} N m")
    if args.csv:
        print(result.to_csv(args.csv))


def _identify(args: argparse.Namespace) -> None:
    from twmr.identification import BASE_DOC, ExcitationWarning, identify
    from twmr.log import read_log

    lg = read_log(args.log)
    prior = RobotParams.from_toml(Path(args.prior)) if args.prior else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExcitationWarning)
        window = {} if args.window is None else {"window": args.window}
        ident = identify(lg, prior=prior, pitch_from=args.pitch_from, **window)
    true = lg.robot() if args.compare else None
    head = f"{'base parameter':<16} {'identified':>12} {'std error':>10}"
    if true is not None:
        head += f" {'true':>12} {'error':>8}"
    print(head + "  unit")
    for row in ident.table(true):
        if row["identified"] or row["name"] in ident.at_zero:
            shown = f"{row['value']:12.6g} {row['stderr']:10.2g}"
        else:
            shown = f"{row['value']:12.6g} {'(prior)':>10}"
        line = f"{row['name']:<16} {shown}"
        if true is not None:
            err = row["error"]
            line += f" {row['true']:12.6g} " + (
                f"{100 * err:7.2f}%" if math.isfinite(err) else f"{'-':>8}"
            )
        print(line + f"  {BASE_DOC[row['name']][1]}")
    print(f"{'samples':<16} {ident.samples} (condition number {ident.condition_number:.3g})")
    print(
        f"{'residual RMS':<16} "
        + ", ".join(f"{v:.3g}" for v in ident.residual_rms)
        + " (d: N; yaw, pitch, arm: N m)"
    )
    print(f"{'from the prior':<16} {', '.join(ident.not_identifiable)}")
    for w in caught:
        print(f"warning: {w.message}")
    if args.out:
        out = Path(args.out)
        try:
            out.write_text(
                f"# identified by twmr identify from {args.log}\n" + ident.robot.to_toml(),
                encoding="utf-8",
            )
        except OSError as e:
            raise ConfigError(f"{out}: cannot write the robot: {e.strerror}") from None
        print(out)


def _design(args: argparse.Namespace) -> None:
    from twmr.analysis import recommend_design

    # An identified robot may break a triangle inequality where the log left
    # a split to the prior (twmr identify warns); its design is still asked for.
    robot = RobotParams.from_toml(Path(args.robot), allow_implausible=True)
    d = recommend_design(
        robot, load_mass=args.load_mass, objective=args.objective, b3_error=args.b3_error
    )
    o = d["options"]
    load = robot.load_mass if args.load_mass is None else args.load_mass
    print(f"# PFC for {args.robot} (load {load:g} kg): twmr.analysis.recommend_design,")
    print(f"# objective {args.objective!r}, B3 errors within +-{100 * args.b3_error:g} %.")
    print(f'# Paste into a scenario file; the controller\'s robot: [model] file = "{args.robot}"')
    print("[pfc]")
    print(f"n_h = {o['n_h']}")
    print(f"n_b = {o['n_b']}")
    print(f"t_clrt = {o['t_clrt']:g}")
    print(f"output_weights = [{', '.join(f'{w:g}' for w in o['output_weights'])}]")
    print(f"b3_scale = {o['b3_scale']:g}")
    print("# margins:")
    print(
        f"#   decay rate {d['decay_rate']:.3f} 1/s (nominal), {d['worst_decay_rate']:.3f} 1/s "
        "(worst B3 error)"
    )
    print(
        f"#   spectral radius per tick {d['radius_plant']:.5f} (nominal), "
        f"{d['radius_worst']:.5f} (worst)"
    )
    print(f"#   steady position offset {d['offset']:.4f} m per m/s^2 of model error")
    print(f"#   {d['candidates']} designs on the grid met the margin")


def add_parsers(sub: Any) -> None:
    """Add ``replay``, ``identify`` and ``design`` to the ``twmr`` subparsers."""
    p = sub.add_parser("replay", help="replay a log through a controller")
    p.add_argument("log", metavar="LOG", help="a log (CSV or .parquet; docs/log_format.md)")
    p.add_argument("--controller", choices=kinds.NAMES, required=True, help="controller kind")
    p.add_argument("--model", metavar="FILE", help="the controller's robot (RobotParams TOML)")
    p.add_argument("--scenario", metavar="FILE", help="take [model] and the options from a file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="a controller option")
    p.add_argument("--csv", metavar="CSV", help="write logged and replayed torques")
    p.set_defaults(run=_replay)
    i = sub.add_parser("identify", help="identify the robot's parameters from a log")
    i.add_argument("log", metavar="LOG")
    i.add_argument("--out", metavar="TOML", help="write the identified robot (RobotParams)")
    i.add_argument("--prior", metavar="FILE", help="prior robot: geometry and what is fixed")
    i.add_argument(
        "--window", type=float, default=None, metavar="S", help="filter window (s; default 0.15)"
    )
    i.add_argument("--pitch-from", choices=["angle", "gyro"], default="angle")
    i.add_argument(
        "--compare", action="store_true", help="compare with the true robot of a simulated log"
    )
    i.set_defaults(run=_identify)
    d = sub.add_parser("design", help="recommended PFC design for a robot file")
    d.add_argument("robot", metavar="ROBOT.toml")
    d.add_argument("--load-mass", type=float, default=None, metavar="KG")
    d.add_argument("--objective", choices=["offset", "speed"], default="offset")
    d.add_argument("--b3-error", type=float, default=0.10, metavar="F")
    d.set_defaults(run=_design)
