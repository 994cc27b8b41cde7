"""The verify harness: records, pass/fail against the tolerance, report files."""

from __future__ import annotations

import json

import pytest

from geosim.verify import cases as vc
from geosim.verify.run import run_cases, write_report


@pytest.fixture
def registry(monkeypatch):
    reg: dict = {}
    monkeypatch.setattr(vc, "REGISTRY", reg)
    monkeypatch.setattr("geosim.verify.run.REGISTRY", reg)

    def run(n):
        # A midpoint-rule integral of x^2 on [0, 1]: error -1/(12 n^2) relative to 1/3.
        h = 1.0 / n
        value = sum(((i + 0.5) * h) ** 2 * h for i in range(n))
        return {"value": value, "reference": 1 / 3, "error": value * 3 - 1, "steps": n,
                "wall": 1e-3, "inputs": {"n": n}}

    vc.register(vc.Case("midpoint", "exact integral 1/3", run, [2, 8], [2, 8, 32], 8, 0.01))
    vc.register(vc.Case("broken", "none", lambda n: 1 / 0, [1], [1], None, 0.1))
    return reg


def test_records_hold_what_recomputes_the_reference(registry, tmp_path):
    recs = run_cases(quick=True, say=lambda *_: None)
    mid = [r for r in recs if r["case"] == "midpoint"]
    assert [r["resolution"] for r in mid] == [2, 8]
    assert mid[1]["passed"] is True and mid[0]["passed"] is None  # tolerance at target only
    assert mid[1]["inputs"] == {"n": 8}
    broken = [r for r in recs if r["case"] == "broken"][0]
    assert broken["passed"] is False and "ZeroDivisionError" in broken["error"]
    paths = write_report(recs, tmp_path, quick=True)
    doc = json.loads(paths["json"].read_text())
    assert len(doc["records"]) == 3 and doc["quick"] is True
    assert "midpoint" in paths["md"].read_text()
    assert paths["png"].read_bytes()[:4] == b"\x89PNG"


def test_midpoint_error_is_what_the_rule_predicts(registry):
    recs = run_cases(quick=False, only=["midpoint"], say=lambda *_: None)
    for r in recs:
        n = r["resolution"]
        assert r["relative_error"] == pytest.approx(-1 / (4 * n * n), rel=1e-9)
