"""Exceptions with structure: every user-facing error names the field and what was wrong."""

from __future__ import annotations


class BearcertError(Exception):
    """Base class of every error bearcert raises on purpose."""


class SpecError(BearcertError, ValueError):
    """A formation spec (or a command-line value) is invalid.

    Parameters
    ----------
    field : str
        Where the problem is, e.g. ``agent[3].kd`` or ``motion.rotation.axis``.
    problem : str
        What is wrong, e.g. ``must be > 0, got -1``.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class BearingUndefinedError(BearcertError):
    """Two agents that are joined by an edge are at the same point (a bearing is undefined)."""

    def __init__(self, i: int, j: int, t: float, what: str = "desired") -> None:
        self.i, self.j, self.t, self.what = i, j, t, what
        super().__init__(
            f"{what} bearing g_{i}{j} is undefined at t = {t:.6g}: agents {i} and {j} coincide"
        )
