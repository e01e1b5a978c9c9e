"""A cache of ``bearcert proofs`` results in the user cache directory (issue #27).

A claim's outcome depends only on its source and on the code it runs, so a result computed once is
stored under a key made of

* the bearcert version, the Python version and the versions of sympy, mpmath, python-flint, numpy
  and scipy;
* the sha256 of the claim's module file, of the claim modules it imports (``from .x import``),
  and of the proofs_check core files (every module of ``proofs_check/`` outside ``claims/``, and
  ``claims/_symbols.py``, ``claims/__init__.py``);
* the claim id.

Entries live in ``$XDG_CACHE_HOME/bearcert/proofs`` (default ``~/.cache/bearcert/proofs``), one
JSON file per key, written atomically (a temporary file in the same directory, then
``os.replace``).  An entry is used only when it parses, names the same key and claim, its payload
hashes to the checksum stored with it, and the outcome rebuilds into a valid
:class:`~bearcert.proofs_check.core.Outcome` (whose constructor re-checks that the status agrees
with the steps); anything else is a miss and the claim is checked again.  Results read from the
cache are :class:`CachedResult` (``cached`` is True, also in ``--json``), and ``bearcert proofs``
says how many came from it.

The cache is off when the environment variable ``BEARCERT_NO_CACHE`` is set to a non-empty value
other than ``0`` (the test suite sets it, so that it checks the proofs for real) and with
``bearcert proofs --no-cache``; library calls of :func:`~bearcert.proofs_check.runner.run_checks`
use it only when asked (``cache=True``).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .core import Outcome, Step
from .registry import Check, Result

FORMAT = 1
_PKG = Path(__file__).resolve().parent
_LIBS = ("sympy", "mpmath", "python-flint", "numpy", "scipy")


@dataclass(frozen=True)
class CachedResult(Result):
    """A :class:`Result` read from the cache: ``seconds`` is the time of the run that stored it."""

    cached: bool = True

    def as_dict(self) -> dict:
        out = super().as_dict()
        out["cached"] = True
        return out


def disabled_by_env() -> bool:
    v = os.environ.get("BEARCERT_NO_CACHE", "")
    return v not in ("", "0")


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "bearcert" / "proofs"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    out = {"bearcert": __version__, "python": ".".join(map(str, sys.version_info[:3]))}
    for lib in _LIBS:
        try:
            out[lib] = version(lib)
        except PackageNotFoundError:
            out[lib] = "absent"
    return out


def _core_files() -> list[Path]:
    files = sorted(_PKG.glob("*.py"))
    files += [_PKG / "claims" / "_symbols.py", _PKG / "claims" / "__init__.py"]
    return [p for p in files if p.is_file()]


_SIBLING = re.compile(r"^\s*from \.(\w+) import", re.MULTILINE)


def _claim_files(module: str) -> list[Path]:
    """The claim's module file and the claim modules it imports (transitively)."""
    mod = sys.modules.get(module)
    start = Path(getattr(mod, "__file__", "") or "")
    if not start.is_file():
        raise FileNotFoundError(module)
    seen: list[Path] = []
    todo = [start]
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.append(p)
        for name in _SIBLING.findall(p.read_text(encoding="utf-8")):
            q = p.parent / f"{name}.py"
            if q.is_file() and q.name != "_symbols.py":
                todo.append(q)
    return sorted(seen)


def _outcome_to_json(o: Outcome) -> dict[str, Any]:
    return {
        "status": o.status,
        "detail": o.detail,
        "counterexample": o.counterexample,
        "correction": o.correction,
        "correction_status": o.correction_status,
        "data": o.data,
        "steps": [
            {
                "name": s.name,
                "status": s.status,
                "evidence": s.evidence,
                "detail": s.detail,
                "counterexample": s.counterexample,
                "role": s.role,
            }
            for s in o.steps
        ],
    }


def _outcome_from_json(d: dict[str, Any]) -> Outcome:
    steps = tuple(
        Step(
            str(s["name"]),
            str(s["status"]),
            str(s["evidence"]),
            str(s["detail"]),
            s["counterexample"],
            str(s["role"]),
        )
        for s in d["steps"]
    )
    return Outcome(
        str(d["status"]),
        str(d["detail"]),
        d["counterexample"],
        d["correction"],
        d["correction_status"],
        dict(d["data"]),
        steps,
    )


def _canonical(payload: Any) -> str:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=True)


class ProofCache:
    """Get and put claim results (see the module docstring)."""

    def __init__(self, root: Path | None = None) -> None:
        self.root = root or cache_dir()
        self._base = _canonical(
            {"format": FORMAT, "versions": _versions(), "core": [_sha(p) for p in _core_files()]}
        )
        self._keys: dict[str, str] = {}
        self.hits = 0
        self.misses = 0

    def key(self, check: Check) -> str:
        k = self._keys.get(check.id)
        if k is None:
            files = [_sha(p) for p in _claim_files(check.run.__module__)]
            material = self._base + _canonical({"id": check.id, "claim": files})
            k = hashlib.sha256(material.encode()).hexdigest()
            self._keys[check.id] = k
        return k

    def _path(self, key: str) -> Path:
        return self.root / f"{key}.json"

    def get(self, check: Check) -> CachedResult | None:
        """The stored result of ``check``, or None (no entry, or one that is not trusted)."""
        key = self.key(check)
        try:
            entry = json.loads(self._path(key).read_text(encoding="utf-8"))
            payload = entry["payload"]
            ok = (
                entry.get("format") == FORMAT
                and entry.get("key") == key
                and payload.get("id") == check.id
                and entry.get("sha256") == hashlib.sha256(_canonical(payload).encode()).hexdigest()
            )
            if not ok:
                raise ValueError("entry does not match its key or checksum")
            outcome = _outcome_from_json(payload["outcome"])
            seconds = float(payload["seconds"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            self.misses += 1
            return None
        self.hits += 1
        return CachedResult(check, outcome, None, seconds)

    def put(self, check: Check, outcome: Outcome, seconds: float) -> None:
        """Store a result (errors are never stored); a cache that cannot be written is skipped."""
        key = self.key(check)
        payload = {"id": check.id, "seconds": seconds, "outcome": _outcome_to_json(outcome)}
        try:
            text = _canonical(payload)
        except (TypeError, ValueError):  # data that JSON cannot hold: not cached
            return
        if json.loads(text) != payload:  # only what JSON gives back exactly (no tuple, no NaN)
            return
        entry = {
            "format": FORMAT,
            "key": key,
            "sha256": hashlib.sha256(text.encode()).hexdigest(),
            "payload": payload,
        }
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.root, prefix=".tmp-", suffix=".json")
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as f:
                    f.write(json.dumps(entry, sort_keys=True, allow_nan=True))
                os.replace(tmp, self._path(key))
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError:
            return
