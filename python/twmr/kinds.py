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
