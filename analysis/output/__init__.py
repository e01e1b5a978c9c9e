"""Everything a person or a script reads: plain text (``text``), JSON documents (``jsonout``),
Markdown reports (``report``), figures (``figures``) and atomic file writes (``io``)."""
