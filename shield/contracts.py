"""A stand-in for `nagini_contracts.contracts`, so the generated shield runs without Nagini.

The generated module is run as it was proved, byte for byte; only its contract calls need
a meaning outside the verifier. Python evaluates a contract's argument before the call, so
`Result()` must be something any contract expression accepts: a placeholder whose every
attribute, item, call, comparison and arithmetic is the placeholder again, and which is
true. `Requires`/`Ensures` do nothing, `Pure` leaves the function as it is.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


class _Placeholder:
    __slots__ = ()

    def __getattr__(self, name: str) -> _Placeholder:
        return self

    def __getitem__(self, key: object) -> _Placeholder:
        return self

    def __call__(self, *args: object, **kwargs: object) -> _Placeholder:
        return self

    def __bool__(self) -> bool:
        return True

    def _same(self, other: object) -> _Placeholder:
        return self

    __eq__ = __ne__ = __lt__ = __le__ = __gt__ = __ge__ = _same  # type: ignore[assignment]
    __add__ = __sub__ = __mul__ = __truediv__ = __radd__ = __rsub__ = __rmul__ = _same
    __rtruediv__ = _same

    def __neg__(self) -> _Placeholder:
        return self
    __hash__ = None  # type: ignore[assignment]


RESULT = _Placeholder()


def Result() -> Any:
    return RESULT


def Requires(expr: object) -> None:
    return None


Ensures = Assert = Invariant = Requires


def Implies(a: object, b: object) -> bool:
    return not a or bool(b)


def Pure(f: F) -> F:
    return f


def isNaN(x: float) -> bool:
    return math.isnan(x)


def install() -> None:
    """Register this module as `nagini_contracts.contracts` unless Nagini is importable."""
    try:
        import nagini_contracts.contracts  # noqa: F401

        return
    except ImportError:
        pass
    package = ModuleType("nagini_contracts")
    package.__path__ = []
    package.contracts = sys.modules[__name__]  # type: ignore[attr-defined]
    sys.modules.setdefault("nagini_contracts", package)
    sys.modules.setdefault("nagini_contracts.contracts", sys.modules[__name__])
