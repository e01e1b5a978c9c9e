"""bearcert: machine-checked stability certificates for bearing-based leader-follower formations.

After Tang, Cunha, Hamel and Silvestre, "Formation control of a leader-follower structure in
three dimensional space using bearing measurements".  Typical use::

    import bearcert

    spec = bearcert.load_spec("formation.toml")          # or TOML text, or Spec.from_dict(...)
    cert = bearcert.certify(spec)
    cert                                                 # <Certificate name: CERTIFIED (exit 0), ...>
    cert.to_pandas()                                     # one row per follower (needs pandas)
    cert.to_dict()                                       # the ``certify --json`` document
    faster = bearcert.certify(spec.with_gains(kp=2, kd=6))

The package is laid out as the pipeline runs: ``bearcert.model`` (the paper's objects, no text or
JSON), ``bearcert.certificate`` (stages from one model to typed results and a verdict),
``bearcert.output`` (text, JSON, Markdown, figures) and ``bearcert.cli``; the symbolic side is
``bearcert.proofs_check``.  Public names are imported lazily, so ``bearcert --help`` stays fast.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_PUBLIC = {
    "load_spec": ("spec", "load_spec"),
    "parse_spec": ("spec", "parse_spec"),
    "Spec": ("spec", "Spec"),
    "Agent": ("spec", "Agent"),
    "MotionSpec": ("spec", "MotionSpec"),
    "Motion": ("spec", "MotionSpec"),  # the former name of MotionSpec (kept for scripts)
    "certify": ("certificate.certify", "certify"),
    "Certificate": ("certificate.results", "Certificate"),
    "Hypothesis": ("certificate.results", "Hypothesis"),
    "HypothesisKind": ("certificate.results", "HypothesisKind"),
    "FollowerRow": ("certificate.results", "FollowerRow"),
    "RateRow": ("certificate.results", "RateRow"),
    "RestsOn": ("certificate.results", "RestsOn"),
    "Route": ("status", "Route"),
    "Formation": ("model.formation", "Formation"),
    "Verdict": ("status", "Verdict"),
    "Status": ("status", "Status"),
    "Evidence": ("status", "Evidence"),
    "BearcertError": ("errors", "BearcertError"),
    "SpecError": ("errors", "SpecError"),
    "CannotProveError": ("errors", "CannotProveError"),
    "examples": ("examples", None),
    "tune": ("certificate.tune", "tune"),
    "TuneResult": ("certificate.tune", "TuneResult"),
    "sweep": ("certificate.sweep", "sweep"),
    "SweepResult": ("certificate.sweep", "SweepResult"),
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(f"module 'bearcert' has no attribute {name!r}")
    from importlib import import_module

    module, attr = _PUBLIC[name]
    mod = import_module(f"{__name__}.{module}")
    if module.startswith("certificate."):
        # the composition root: imports go output -> certificate, so the notebook methods of the
        # results (repr, HTML, to_dict, to_pandas, plot) are attached here (issue #29 item 9)
        import_module(f"{__name__}.output.notebook").install()
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
