"""The exceptions of inshape: every one carries the stable ``code`` and the
``hint`` the command-line tool shows, and ``str()`` is the CLI's message."""

import builtins
from typing import TYPE_CHECKING, Optional

if TYPE_CHECKING:
    from . import Design

__all__ = [
    "Error",
    "SpecError",
    "InputError",
    "SolveError",
    "TimeoutError",
    "NotCertified",
    "UsageError",
]


class Error(Exception):
    """Base of inshape's errors.

    ``code`` is stable (e.g. ``"inshape::spec::unknown_key"``); ``hint`` says
    how to fix the problem.
    """

    code: str = ""
    hint: str = ""


class SpecError(Error, ValueError):
    """The spec is invalid (also a ValueError).

    ``key`` is the key path (e.g. ``"mode[0].damping"``) or None; ``file``,
    ``line`` and ``column`` (1-based) locate it in the TOML text or file it
    came from (None for a dict spec, whose keys say where).
    """

    key: Optional[str] = None
    file: Optional[str] = None
    line: Optional[int] = None
    column: Optional[int] = None


class InputError(Error, ValueError):
    """A recording or spectrum (a file or arrays) that cannot be used for tuning
    (also a ValueError).

    ``file`` names the file (or ``"<arrays>"``), ``line`` and ``column``
    (1-based) locate the problem in it where there is a place to point at;
    each is None otherwise.
    """

    file: Optional[str] = None
    line: Optional[int] = None
    column: Optional[int] = None


class SolveError(Error):
    """The solver found no acceptable shaper (e.g. not converged, infeasible bands)."""


class TimeoutError(SolveError, builtins.TimeoutError):
    """The solve did not finish within its time limit (also a builtin TimeoutError)."""


class NotCertified(Error):
    """A shaper was produced but fails its certificate; ``design`` holds it for inspection."""

    design: Optional["Design"] = None


class UsageError(Error, ValueError):
    """An argument of the right type but an unusable value, whichever function
    it is given to: ``limit`` for ZVD, a damping outside [0, 1), a NaN in an
    array, arrays of different lengths (also a ValueError)."""


# Shown as inshape.SpecError etc. in tracebacks.
for _cls in (Error, SpecError, InputError, SolveError, TimeoutError, NotCertified, UsageError):
    _cls.__module__ = "inshape"
del _cls
