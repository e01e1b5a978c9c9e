"""Small HTML helpers of the notebook views (strict-JSON floats, flat HTML tables), shared by
notebook.py and certview.py without an import cycle (issue #23)."""

from __future__ import annotations

import html
import math
from typing import Any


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
