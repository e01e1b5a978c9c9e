"""The status words of the proofs suite, in a module without sympy: ``status.py`` reads them for
``certify`` (:data:`~bearcert.proofs_check.status.KNOWN`), which must not pay sympy's import
(issue #27); :mod:`.core` re-exports them."""

from __future__ import annotations

PROVEN, REFUTED, UNDECIDED, NUMERIC = "proven", "refuted", "undecided", "numeric"
# every machine-checkable step is proven, but at least one step is a written argument (named in
# the claim's summary, e.g. "proven, 1 step by argument: spectral reduction"): never a bare proven
ARGUED = "proven-by-argument"
STATUSES = (PROVEN, ARGUED, REFUTED, UNDECIDED, NUMERIC)
