"""Progress bars for long stages (issue #17): tqdm on stderr, off when stderr is not a terminal,
when ``configure(quiet=True)`` was called (the CLI's ``--quiet``), or for short loops.

Model and certificate code wrap their per-follower loops in :func:`bar`; nothing is printed on
stdout, so ``--json`` output is unaffected.  (It lives in model/ because tests/test_layout.py gives a
layer only to the listed base modules.)
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")

MIN_ITEMS = 200  # loops shorter than this never show a bar (they take well under a second)

_state = {"quiet": False, "force": False}


def configure(*, quiet: bool | None = None, force: bool | None = None) -> None:
    """``quiet=True`` turns every bar off; ``force=True`` shows them even without a terminal."""
    if quiet is not None:
        _state["quiet"] = quiet
    if force is not None:
        _state["force"] = force


def enabled(total: int | None) -> bool:
    if _state["quiet"] or (total is not None and total < MIN_ITEMS):
        return False
    if _state["force"]:
        return True
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def bar(items: Iterable[T], desc: str, total: int | None = None) -> Iterator[T] | Iterable[T]:
    """``items`` wrapped in a tqdm bar on stderr when enabled, else ``items`` unchanged."""
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    if not enabled(total):
        return items
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm missing: no bar, never an error
        return items
    return tqdm(items, desc=desc, total=total, file=sys.stderr, leave=False, unit="agent")


class _NoBar:
    def advance_to(self, t: float) -> None:
        pass

    def close(self) -> None:
        pass


class _TimeBar:
    def __init__(self, desc: str, tf: float) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=float(tf),
            desc=desc,
            file=sys.stderr,
            leave=False,
            unit="s",
            bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]",
        )
        self._t = 0.0

    def advance_to(self, t: float) -> None:
        if t > self._t:
            self._bar.update(t - self._t)
            self._t = t

    def close(self) -> None:
        self._bar.close()


def time_bar(desc: str, tf: float, size: int) -> _NoBar | _TimeBar:
    """A bar over simulated time [0, tf] (off like :func:`bar`, but whatever the formation's
    ``size``: a 4-agent cross-check run of 300 s takes tens of seconds too, issue #29 item 15)."""
    del size  # kept in the signature for the callers
    if not enabled(None):
        return _NoBar()
    try:
        return _TimeBar(desc, tf)
    except ImportError:
        return _NoBar()
