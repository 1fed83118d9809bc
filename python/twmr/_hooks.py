"""Methods of a lower layer whose work is done by a higher one.

The package is layered, each module importing only the layers below it
(``[tool.importlinter]`` in ``pyproject.toml`` lists them; ``lint-imports``
checks it in CI, function-local imports included). A few convenience methods
of the data classes need a higher layer: ``SimResult.save`` / ``load`` /
``to_csv`` / ``to_pandas`` (:mod:`twmr.result_io`), ``SimResult.to_log``
(:mod:`twmr.log`), ``SimResult.plot`` / ``plot_path`` (:mod:`twmr.plotting`),
``SimResult.animate`` (:mod:`twmr.animation`) and ``Scenario.to_toml``
(:mod:`twmr.config`). Instead of importing that layer, the lower module
declares a :class:`Hook` with the method's signature and the method calls it;
the higher module, when it is imported, registers the function that does the
work with :meth:`Hook.implement` (mypy checks that its signature is the
hook's).

``import twmr`` imports every module that implements a hook, and Python runs
``twmr/__init__.py`` before any ``twmr.<module>``, so a hook is implemented
before user code can call it; ``tests/test_layers.py`` checks that every
hook is.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Generic, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")


class Hook(Generic[P, R]):
    """A function declared in a lower layer and implemented in a higher one.

    Parameters
    ----------
    name : str
        What calls it, e.g. ``"SimResult.save"`` (for messages).
    provider : str
        The module that implements it, e.g. ``"twmr.result_io"``.
    """

    every: ClassVar[list[Hook[..., Any]]] = []
    """Every hook declared (``tests/test_layers.py`` checks each is implemented)."""

    def __init__(self, name: str, provider: str) -> None:
        self.name = name
        self.provider = provider
        self._impl: Callable[P, R] | None = None
        Hook.every.append(self)

    @property
    def implemented(self) -> bool:
        """Whether the provider has registered its function."""
        return self._impl is not None

    def implement(self, impl: Callable[P, R]) -> Callable[P, R]:
        """Register ``impl`` as the hook's function (usable as a decorator;
        returns ``impl``). Importing the provider again (a reload) replaces it."""
        self._impl = impl
        return impl

    def __call__(self, *args: P.args, **kwargs: P.kwargs) -> R:
        if self._impl is None:
            raise RuntimeError(
                f"{self.name} is implemented in {self.provider}, which is not imported "
                "(`import twmr` imports it)"
            )
        return self._impl(*args, **kwargs)
