"""The Python API in a notebook (issue #29 item 9): short ``repr``, ``_repr_html_``, ``to_dict`` /
``to_json`` (the command's ``--json`` document), ``to_pandas`` of the per-row table and a plot.

python-control's ``TimeResponseData`` and cvxpy's results are the model: printing a result shows
what it is in one line, a notebook shows the verdict and a table, and the numbers come out as
plain dicts (Fractions as floats, enums as their values) or as a DataFrame.  pandas is optional:
``to_pandas`` says how to install it when it is missing.

:class:`ResultDisplay` is a mixin without fields; each result class gives its ``--json`` document
(``_document``), its rows (:meth:`ResultDisplay.table`) and its one-line summary.
"""

from __future__ import annotations

import html
import json
import math
from typing import Any

PANDAS_MISSING = (
    "to_pandas() needs pandas, which bearcert does not install: pip install pandas "
    "(or use .table(), a list of flat dicts, or .to_dict())"
)


class ResultDisplay:
    """Mixin for frozen result dataclasses: notebook display and plain-data conversions."""

    def _document(self) -> dict[str, Any]:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """The command's ``--json`` document as plain Python values (what ``json.loads`` of the
        CLI's output gives: Fractions and numpy numbers as floats, enums as their values, NaN as
        None, infinities as "inf" / "-inf")."""
        return json.loads(self.to_json())

    def table(self) -> list[dict[str, Any]]:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError

    def summary(self) -> str:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError

    def to_json(self) -> str:
        """The ``--json`` document of the command, as the CLI prints it (strict JSON)."""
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


def finite(x: Any) -> Any:
    """A float that JSON can hold: NaN and infinities become None (strict JSON)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def html_table(rows: list[dict[str, Any]], limit: int = 50) -> str:
    """An HTML table of flat rows (the first ``limit`` rows; the count of the others)."""
    if not rows:
        return ""
    cols = list(rows[0])
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_cell(r.get(c)))}</td>" for c in cols) + "</tr>"
        for r in rows[:limit]
    )
    more = (
        f"<p>{len(rows) - limit} more rows (.to_pandas() or .table())</p>"
        if len(rows) > limit
        else ""
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>{more}"


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
