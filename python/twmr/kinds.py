"""The controller kinds: the one registry of their names.

Every place that names a controller kind (scenario files and their
``controller = ...`` key and option tables, ``twmr simulate --controller``,
sweeps, :meth:`twmr.SimResult.load`, plot colours) reads it here, so a new
kind is one entry in :data:`KINDS` (and its class's ``_kind``).
"""

from __future__ import annotations

import dataclasses

from twmr.baselines import LqrController, MpcController
from twmr.controllers import CascadeController, PfcController, _Controller


@dataclasses.dataclass(frozen=True)
class Kind:
    """One controller kind: its name (as in files and on the command line),
    its class, a label for tables and a plot colour."""

    name: str
    cls: type[_Controller]
    label: str
    color: str


KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind("pfc", PfcController, "PFC (proposed)", "tab:blue"),
        Kind("cascade", CascadeController, "cascade PI/PD", "tab:red"),
        Kind("lqr", LqrController, "LQR", "tab:green"),
        Kind("mpc", MpcController, "MPC", "tab:purple"),
    )
}
"""Every controller kind by name."""

NAMES: tuple[str, ...] = tuple(KINDS)
"""The names of :data:`KINDS`, in order."""

for _k in KINDS.values():
    assert _k.cls._kind == _k.name, _k


def get(name: str) -> Kind:
    """The kind called ``name``.

    Raises
    ------
    twmr.exceptions.ConfigError
        No such kind (the message lists them).
    """
    from twmr.exceptions import ConfigError

    if not isinstance(name, str) or name not in KINDS:
        raise ConfigError(f"unknown controller {name!r}: expected one of {', '.join(NAMES)}")
    return KINDS[name]


def _shared_options() -> frozenset[str]:
    from twmr._rust import core

    names = [{row[0] for row in core.option_schema(k)} for k in NAMES]
    # `preset` is in every table, with other values in each: a kind's own.
    return frozenset(set.intersection(*names) - {"preset"})


SHARED_OPTIONS: frozenset[str] = _shared_options()
"""The options every kind has (sensing, traction, slip, shaping, the monitor,
the observers, the arm and yaw loops, load estimation, ``ts``): the shared
options of the core's tables. A scenario file gives them once, in its
``[controller]`` table, and switching kind keeps them."""


def options_of(name: str) -> frozenset[str]:
    """The option names of the kind called ``name``."""
    from twmr._rust import core

    return frozenset(row[0] for row in core.option_schema(get(name).name))


def check_options(name: str, options: dict[str, object], where: str = "") -> None:
    """Refuse an option the kind called ``name`` does not have.

    Raises
    ------
    twmr.exceptions.ConfigError
        Naming the option, the kind, and the nearest option it has.
    """
    import difflib

    from twmr.exceptions import ConfigError

    have = options_of(name)
    for key in options:
        if key not in have:
            hint = difflib.get_close_matches(key, sorted(have), n=1)
            guess = f" (did you mean `{hint[0]}`?)" if hint else ""
            raise ConfigError(f"{where}{key}: not an option of the {name} controller{guess}")


def as_kind(controller: _Controller, name: str) -> _Controller:
    """A controller of the kind called ``name`` believing what ``controller``
    believes, with its options: the options every kind has (sensing,
    traction, shaping, the monitor, ...) carry over, as ``--controller`` and
    sweeps carry a scenario file's ``[controller]`` table over.

    Raises
    ------
    twmr.exceptions.ConfigError
        An option given to ``controller`` that the kind does not have
        (named): drop it, or give that kind's class its own options.
    """
    k = get(name)
    check_options(k.name, controller.options)
    model = controller.model if controller.explicit_model else None
    return k.cls(model, **controller.options)
