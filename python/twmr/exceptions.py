"""The exceptions twmr raises.

Every error derives from :class:`TwmrError`; each member also subclasses the
builtin that fits (``ValueError`` or ``TypeError``), so ``except ValueError``
works as expected.

- :class:`ParameterError` (ValueError): a robot parameter is unknown or out of range.
- :class:`InputError` (ValueError): an argument has the wrong shape, a non-finite
  entry or a bad value.
- :class:`InputTypeError` (TypeError): an argument has the wrong type.
- :class:`ConfigError` (ValueError): TOML text or an option name is invalid.
- :class:`NumericalError` (ValueError): the computation has no solution.
"""

from twmr._core import (
    ConfigError,
    InputError,
    InputTypeError,
    NumericalError,
    ParameterError,
    TwmrError,
)

__all__ = [
    "ConfigError",
    "InputError",
    "InputTypeError",
    "NumericalError",
    "ParameterError",
    "TwmrError",
]
