"""The proofs cache (proofs_check/cache.py, issue #27): stored results come back equal and marked,
a corrupt or tampered entry is never used, the key follows the code, the suite's default is off."""

from __future__ import annotations

import json

import pytest
from bearcert.cli import main
from bearcert.proofs_check import cache as pc
from bearcert.proofs_check.runner import load_claims, run_checks

FAST = ["proj.identities", "lemma1.pe_direction"]  # two quick claims of one module


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("BEARCERT_NO_CACHE", raising=False)
    return tmp_path / "bearcert" / "proofs"


def _strip(d: dict) -> dict:
    d = dict(d)
    d.pop("cached", None)
    return d


def test_suite_runs_without_the_cache() -> None:
    import os

    assert os.environ.get("BEARCERT_NO_CACHE") == "1" and pc.disabled_by_env()


def test_roundtrip_equal_and_marked(cache_home) -> None:
    first = run_checks(FAST, cache=True)
    assert not any(isinstance(r, pc.CachedResult) for r in first)
    assert len(list(cache_home.glob("*.json"))) == 2
    second = run_checks(FAST, cache=True)
    assert all(isinstance(r, pc.CachedResult) and r.cached for r in second)
    for a, b in zip(first, second, strict=True):
        assert _strip(b.as_dict()) == json.loads(json.dumps(a.as_dict()))
        assert b.as_dict()["cached"] is True
    assert not list(cache_home.glob(".tmp-*"))  # atomic writes leave no temporary file


def test_no_cache_by_default_and_by_env(cache_home, monkeypatch) -> None:
    run_checks(FAST)  # library default: no cache
    assert not cache_home.exists()
    monkeypatch.setenv("BEARCERT_NO_CACHE", "1")
    run_checks(FAST, cache=True)
    assert not cache_home.exists()


def _entry(cache_home):
    (path,) = [p for p in cache_home.glob("*.json")]
    return path, json.loads(path.read_text())


@pytest.mark.parametrize("damage", ["garbage", "truncated", "status", "status+checksum", "key"])
def test_damaged_entry_is_ignored_and_replaced(cache_home, damage: str) -> None:
    (fresh,) = run_checks(FAST[:1], cache=True)
    path, entry = _entry(cache_home)
    text = path.read_text()
    if damage == "garbage":
        path.write_bytes(b"\x00\xffnot json")
    elif damage == "truncated":
        path.write_text(text[: len(text) // 2])
    elif damage == "key":
        entry["key"] = "0" * 64
        path.write_text(json.dumps(entry))
    else:  # a result flipped to 'refuted' without (then with) a matching checksum
        entry["payload"]["outcome"]["status"] = "refuted"
        if damage == "status+checksum":  # the Outcome's own consistency check still refuses it
            entry["sha256"] = pc.hashlib.sha256(
                pc._canonical(entry["payload"]).encode()
            ).hexdigest()
        path.write_text(json.dumps(entry))
    (again,) = run_checks(FAST[:1], cache=True)
    assert not isinstance(again, pc.CachedResult)  # checked again, not trusted
    assert again.as_dict()["status"] == fresh.as_dict()["status"] == "proven"
    (third,) = run_checks(FAST[:1], cache=True)  # the entry was rewritten, valid
    assert isinstance(third, pc.CachedResult)


def test_key_follows_versions_and_sources(monkeypatch, tmp_path) -> None:
    reg = load_claims()
    a = pc.ProofCache(tmp_path)
    k1 = a.key(reg["proj.identities"])
    assert k1 != a.key(reg["lemma1.pe_direction"])  # the claim id is in the key
    real = pc._versions
    monkeypatch.setattr(pc, "_versions", lambda: {**real(), "bearcert": "9.9.9"})
    assert pc.ProofCache(tmp_path).key(reg["proj.identities"]) != k1
    monkeypatch.setattr(pc, "_versions", real)
    sha = pc._sha
    # a changed byte in the claim's module file changes the key
    target = pc._claim_files(reg["proj.identities"].run.__module__)[0]
    monkeypatch.setattr(pc, "_sha", lambda p: "x" + sha(p) if p == target else sha(p))
    assert pc.ProofCache(tmp_path).key(reg["proj.identities"]) != k1


def test_validated_claims_key_covers_the_cascade_module() -> None:
    reg = load_claims()
    cid = next(c for c, chk in reg.items() if chk.run.__module__.endswith(".validated"))
    names = {p.name for p in pc._claim_files(reg[cid].run.__module__)}
    assert {"validated.py", "cascade.py"} <= names


def test_cli_marks_cached_results(cache_home, capsys) -> None:
    assert main(["proofs", "--only", *FAST, "--quiet"]) == 0
    assert "cached:" not in capsys.readouterr().out
    assert main(["proofs", "--only", *FAST, "--quiet"]) == 0
    assert "cached: 2 of 2 results (all)" in capsys.readouterr().out
    assert main(["proofs", "--only", *FAST, "--quiet", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(c["cached"] is True for c in out["claims"])
    assert main(["proofs", "--only", *FAST, "--quiet", "--no-cache", "--json"]) == 0
    assert not any("cached" in c for c in json.loads(capsys.readouterr().out)["claims"])


def test_a_citing_claim_is_keyed_on_the_cited_claims_sources() -> None:
    """A claim that cites another (steps.cites) must be re-checked when the cited claim's module
    changes: the cited module is among the files its cache key hashes (an independent scan of the
    source for cites(..., "id") here, not the cache's own import scan)."""
    import re
    import sys
    from pathlib import Path

    reg = load_claims()
    pat = re.compile(r'cites\(\s*(?:"[^"]*"|\w+)\s*,\s*"([\w.]+)"')
    checked = 0
    for mod in sorted({c.run.__module__ for c in reg.values()}):
        text = Path(sys.modules[mod].__file__).read_text(encoding="utf-8")
        keyed = {p.name for p in pc._claim_files(mod)}
        for cid in pat.findall(text):
            cited = sys.modules[reg[cid].run.__module__].__file__.rsplit("/", 1)[-1]
            assert cited in keyed, (mod, cid, cited)
            checked += 1
    assert checked >= 10  # the composed claims, thm1.convergence, the corollary


def test_export_after_a_cached_run_in_the_same_process_has_its_certificates(
    cache_home, tmp_path
) -> None:
    """A cache hit is remembered for citing claims, but it carries no certificate objects: an
    export later in the same process checks the claim again (the full suite once exported
    proj.identities without its 'identities' certificate after a cached run)."""
    run_checks(FAST, cache=True)
    second = run_checks(FAST, cache=True)
    assert all(isinstance(r, pc.CachedResult) for r in second)  # the memo now holds cache hits
    out = tmp_path / "certs"
    assert main(["proofs", "--quiet", "--only", *FAST, "--export", str(out)]) == 0
    rec = json.loads((out / "proj.identities.json").read_text())
    kinds = {st.get("certificate", {}).get("kind") for st in rec["steps"]}
    assert "identities" in kinds, kinds
