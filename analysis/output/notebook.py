"""The Python API in a notebook (issue #29 item 9): short ``repr``, ``_repr_html_``, ``to_dict`` /
``to_json`` (the command's ``--json`` document), ``table`` / ``to_pandas`` of the per-row table and
``plot``, for :class:`~bearcert.certificate.certify.Certificate`,
:class:`~bearcert.certificate.tune.TuneResult` and :class:`~bearcert.certificate.sweep.SweepResult`.

python-control's ``TimeResponseData`` and cvxpy's results are the model: printing a result shows
what it is in one line, a notebook shows the verdict and a table, and the numbers come out as plain
dicts (exactly the CLI's ``--json``: Fractions as floats, enums as their values, NaN as None,
infinities as "inf") or as a DataFrame.  pandas is optional: ``to_pandas`` says how to install it.

Imports go one way (output -> certificate), so the result classes do not import their views:
:func:`install` attaches these methods to them.  The package root calls it whenever it loads a
public name from ``bearcert.certificate`` (``bearcert.certify``, ``bearcert.Certificate``, ...);
code that imports the certificate modules directly calls ``bearcert.output.notebook.install()``.
"""

from __future__ import annotations

import html
import json
from typing import TYPE_CHECKING, Any

from .htmltable import _cell, finite, html_table  # noqa: F401  (re-exported: certview, tests)

PANDAS_MISSING = (
    "to_pandas() needs pandas, which bearcert does not install: pip install pandas "
    "(or use .table(), a list of flat dicts, or .to_dict())"
)


class ResultDisplay:
    """The methods :func:`install` gives a result class; ``_document``, ``table`` and
    ``summary`` come from the class's view (:data:`VIEWS`)."""

    if TYPE_CHECKING:  # supplied by the view (install); declared for the type checker only

        def _document(self) -> Any: ...
        def summary(self) -> str: ...
        def table(self) -> list[dict[str, Any]]: ...

    def to_dict(self) -> dict[str, Any]:
        """The command's ``--json`` document as plain Python values (``json.loads`` of it)."""
        return json.loads(self.to_json())

    def to_json(self) -> str:
        """The command's ``--json`` document, as the CLI prints it (strict JSON)."""
        from .io import to_json
        from .jsonout import jsonable

        return to_json(jsonable(self._document()))

    def to_pandas(self):
        """The rows of :meth:`table` as a ``pandas.DataFrame`` (pandas is optional)."""
        try:
            import pandas as pd
        except ImportError as exc:
            raise ImportError(PANDAS_MISSING) from exc
        return pd.DataFrame(self.table())

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.summary()}>"

    def _repr_html_(self) -> str:
        return (
            f"<div><p><code>{html.escape(type(self).__name__)}</code> "
            f"{html.escape(self.summary())}</p>{html_table(self.table())}</div>"
        )


def _certificate_view() -> dict[str, Any]:
    from .certview import certificate_html, certificate_summary, follower_table, plot_certificate
    from .jsonout import certificate_json

    def plot(self, ax=None):
        """Simulated errors under the validated envelopes (returns the matplotlib Axes)."""
        return plot_certificate(self, ax)

    def table(self) -> list[dict[str, Any]]:
        """One flat row per follower: rates by every route, times to converge."""
        return follower_table(self)

    return {
        "_document": certificate_json,
        "table": table,
        "summary": certificate_summary,
        "_repr_html_": certificate_html,
        "plot": plot,
    }


def _tune_view() -> dict[str, Any]:
    from .design import tune_json

    def table(self) -> list[dict[str, Any]]:
        """One flat row per follower: gains and exact local rates before and after."""
        return [
            {"id": f.agent, "m": f.m, "kp_before": float(f.kp_before),
             "kd_before": float(f.kd_before), "rate_exact_local_before": f.rate_before,
             "kp_after": float(f.kp), "kd_after": float(f.kd), "rate_exact_local_after": f.rate}
            for f in self.followers
        ]  # fmt: skip

    def summary(self) -> str:
        """One line: the slowest exact local rate before -> after, and whether it is checked."""
        checked = "certified by the validated route" if self.certified else "UNCHECKED"
        return (
            f"{self.spec.name}: slowest exact local rate {self.rate_before:.4g} -> "
            f"{self.rate_after:.4g} 1/s, tuned gains {checked}"
        )

    return {"_document": tune_json, "table": table, "summary": summary}


def _sweep_view() -> dict[str, Any]:
    import dataclasses

    from ..certificate.sweep import verdict_name
    from .design import sweep_json

    def table(self) -> list[dict[str, Any]]:
        """One flat row per point (the columns of sweep.csv)."""
        return [
            {**dataclasses.asdict(p), "verdict": verdict_name(p.verdict)} for p in self.points
        ]

    def summary(self) -> str:
        """One line: the number of points and of points per verdict."""
        counts = ", ".join(f"{v} {n}" for v, n in reversed(self.counts.items()) if n)
        n = len(self.points)
        return f"{self.spec.name}: {n} point{'' if n == 1 else 's'} ({counts})"

    return {"_document": sweep_json, "table": table, "summary": summary}


_INSTALLED = False


def install() -> None:
    """Attach the notebook methods to the result classes (idempotent)."""
    global _INSTALLED
    if _INSTALLED:
        return
    from ..certificate.certify import Certificate
    from ..certificate.sweep import SweepResult
    from ..certificate.tune import TuneResult

    common = {k: v for k, v in vars(ResultDisplay).items() if not k.startswith("__") or k == "__repr__"}
    common = {k: v for k, v in common.items() if callable(v)}
    for cls, view in ((Certificate, _certificate_view), (TuneResult, _tune_view),
                      (SweepResult, _sweep_view)):  # fmt: skip
        for name, fn in {**common, **view()}.items():
            setattr(cls, name, fn)
    _INSTALLED = True
