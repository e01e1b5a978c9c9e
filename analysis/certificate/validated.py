"""The validated convergence certificate (issue #12): placeholder wired into certify."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ValidatedCertificate:
    ok: bool
    summary: str
    followers: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"ok": self.ok, "summary": self.summary}


def validated_group(model, rows):
    return [], ValidatedCertificate(False, "not available for this motion")
