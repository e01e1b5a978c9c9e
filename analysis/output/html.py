"""The HTML page of a Markdown report (``certify --html``, issue #29 item 6).

The Markdown report escapes Markdown's special characters in data with a backslash
(:func:`bearcert.output.report.md`); python-markdown unescapes only its own set, so the page is
rendered with that set extended by the characters the report escapes (``<``, ``>``, ``~``, ``|``):
``kp = 1 \\< 4/m`` shows as ``kp = 1 < 4/m`` and HTML's own escaping takes over.  The sensing
graph is the PNG the report already has; the Mermaid block is dropped from the page, or rendered
by mermaid.js (loaded from its CDN) when ``mermaid=True``.  Figures found beside the report are
inlined as data URIs, so the page is one self-contained file.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

# characters the report's md() escapes that python-markdown does not unescape by default
_EXTRA_ESCAPES = ["<", ">", "~", "|"]
_MERMAID = re.compile(r"```mermaid\n(.*?)```\n?", re.S)
MERMAID_JS = "https://cdn.jsdelivr.net/npm/mermaid@10/dist/mermaid.min.js"
_STYLE = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
    "img{max-width:100%}"
)


def _inline_figures(text: str, folder: Path) -> str:
    def inline(m: re.Match) -> str:
        p = Path(folder) / m.group(2)
        if not p.is_file():
            return m.group(0)
        data = base64.b64encode(p.read_bytes()).decode("ascii")
        return f"![{m.group(1)}](data:image/png;base64,{data})"

    return re.sub(r"!\[([^\]]*)\]\(([^)]+\.png)\)", inline, text)


def markdown_to_html(
    text: str, title: str, folder: Path | None = None, mermaid: bool = False
) -> str:
    """A self-contained HTML page of a Markdown report (python-markdown, tables extension)."""
    import markdown

    blocks: list[str] = []

    def take(m: re.Match) -> str:
        if not mermaid:
            return ""
        blocks.append(m.group(1))
        return f"\n\nMERMAIDBLOCK{len(blocks) - 1}\n\n"

    text = _MERMAID.sub(take, text)
    if folder is not None:
        text = _inline_figures(text, folder)
    conv = markdown.Markdown(extensions=["tables", "fenced_code"])
    conv.ESCAPED_CHARS = list(conv.ESCAPED_CHARS) + _EXTRA_ESCAPES
    body = conv.convert(text)
    for k, src in enumerate(blocks):
        body = body.replace(
            f"<p>MERMAIDBLOCK{k}</p>", f'<pre class="mermaid">\n{html.escape(src)}</pre>'
        )
    script = (
        f'<script src="{MERMAID_JS}"></script>'
        "<script>mermaid.initialize({startOnLoad: true});</script>"
        if blocks
        else ""
    )
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style>{script}"
        f"</head><body>\n{body}\n</body></html>\n"
    )
