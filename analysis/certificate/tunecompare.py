"""Before/after of what ``tune`` changes, by what is certified and what is simulated (issue #29
item 7: a higher exact local rate is not an improvement of what bearcert certifies).

:func:`compare` runs :func:`bearcert.certify` on the original and on the tuned spec, with one
cross-check horizon for both, and lists per follower and for the formation:

* certified -- the validated rate (rigorous, the real closed loop; None where the route did not
  certify), the tightened Theorem 3 rate [thm:ES] (the unforced system), and the certified time to
  0.1% (validated route, or the cascade envelope conditional on hypothesis H: ``certified_from``);
* simulated -- the simulated time to 1% of the cross-check run (simulation evidence);
* the verdict of each spec.

``worse`` names every certified or simulated number that the tuning made worse.
"""

from __future__ import annotations

from dataclasses import dataclass

WORSE_RTOL = 1e-9  # relative change below which a number counts as unchanged


@dataclass(frozen=True)
class SpecNumbers:
    """One spec's certificate numbers, per follower id (None: not certified / not reached)."""

    verdict: str
    rate_validated: dict[int, float | None]
    rate_tightened: dict[int, float | None]
    time_certified: dict[int, float | None]  # to 0.1% of the initial error, s
    certified_from: str
    time_simulated: dict[int, float | None]  # to 1% of the initial error, s (simulation)
    tf: float | None


@dataclass(frozen=True)
class TuneComparison:
    before: SpecNumbers
    after: SpecNumbers

    def rows(self) -> list[dict]:
        """Per follower and ``formation`` (the slowest), before and after."""
        ids = sorted(self.before.rate_tightened)
        out = []
        for i in [*ids, "formation"]:
            row: dict = {"agent": i}
            for name in ("rate_validated", "rate_tightened", "time_certified", "time_simulated"):
                b, a = getattr(self.before, name), getattr(self.after, name)
                if i == "formation":
                    pick = min if name.startswith("rate") else max
                    row[name] = (_slowest(b, pick), _slowest(a, pick))
                else:
                    row[name] = (b.get(i), a.get(i))
            out.append(row)
        return out

    @property
    def worse(self) -> list[str]:
        """Every number the tuning made worse (a lower rate, a longer time, or one lost)."""
        out = []
        for row in self.rows():
            who = "formation" if row["agent"] == "formation" else f"agent {row['agent']}"
            for name, higher_is_better in (("rate_validated", True), ("rate_tightened", True),
                                           ("time_certified", False), ("time_simulated", False)):  # fmt: skip
                b, a = row[name]
                if _is_worse(b, a, higher_is_better):
                    out.append(f"{who}: {LABELS[name]} {_g(b)} -> {_g(a)}")
        return out


LABELS = {
    "rate_validated": "validated rate (1/s)",
    "rate_tightened": "tightened Theorem 3 rate (1/s)",
    "time_certified": "certified time to 0.1% (s)",
    "time_simulated": "simulated time to 1% (s)",
}


def _slowest(values: dict, pick):
    vals = list(values.values())
    return None if not vals or any(v is None for v in vals) else pick(vals)


def _is_worse(b, a, higher_is_better: bool) -> bool:
    if b is None:
        return False  # nothing to lose
    if a is None:
        return True  # certified / reached before, not after
    if higher_is_better:
        return a < b * (1 - WORSE_RTOL)
    return a > b * (1 + WORSE_RTOL)


def _g(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def spec_numbers(cert) -> SpecNumbers:
    """The numbers of one :class:`~bearcert.certificate.certify.Certificate`."""
    from .certtimes import certificate_times

    times = certificate_times(cert)
    by = {f.agent: f for f in times.followers} if times is not None else {}
    ids = [a.id for a in cert.agents]
    return SpecNumbers(
        cert.verdict.value,
        {a.id: a.rate.validated for a in cert.agents},
        {a.id: a.rate.tightened for a in cert.agents},
        {i: by[i].certified.get("0.001") if i in by else None for i in ids},
        times.certified_from if times is not None else "-",
        {i: (by[i].simulated or {}).get("0.01") if i in by else None for i in ids},
        times.tf if times is not None else None,
    )


def compare(res, tf: float | None = None, progress=None) -> TuneComparison:
    """Certify ``res.spec`` and ``res.tuned`` (a :class:`~bearcert.certificate.tune.TuneResult`)
    with the same cross-check horizon (``tf``, default: the one ``certify`` picks for the
    original spec) and return their numbers side by side."""
    from .certify import certify

    say = progress or (lambda _m: None)
    say("certifying the original spec")
    before = certify(res.spec, None, tf)
    tf = tf if tf is not None else float(before.sim.closed.t[-1]) if before.sim else None
    say("certifying the tuned spec")
    after = certify(res.tuned, None, tf)
    return TuneComparison(spec_numbers(before), spec_numbers(after))
