"""benchmarks/error_vs_time.py: one short rod run through the benchmark's row / table / doc code,
and the choice between a run's fracture block and its results (no long run)."""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def evt():
    spec = importlib.util.spec_from_file_location("error_vs_time", ROOT / "benchmarks" / "error_vs_time.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # (its dataclass looks its module up)
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.modules.pop(spec.name, None)


def test_short_rod_row_table_and_doc(evt, tmp_path):
    # the rod in continuum mode to 150 us: 300 steps, the pulse past mid-rod (arrival ~131 us)
    case = evt.Case("rod", "continuum", "thesis_rod_longitudinal.toml",
                    {"model.kind": "continuum", "time.end": 1.5e-4})
    row = evt.run_case(case, tmp_path, log=lambda m: None)
    assert row["steps"] == 300 and row["tets"] > 1000 and row["dofs"] > 0 and row["wall_s"] > 0
    assert (tmp_path / case.slug / "summary.json").is_file()
    assert math.isfinite(row["l2_velocity_rel"]) and row["error"] == abs(row["l2_velocity_rel"])
    assert abs(row["arrival_time_rel"]) < 0.05
    # a particle row as the wall-time base, a row not run
    rows = [dict(row, model="particles", wall_s=2 * row["wall_s"]), row,
            evt.run_case(evt.Case("dcb", "continuum", None, note="cannot crack"), tmp_path)]
    md = evt.markdown(rows).splitlines()
    assert md[0].startswith("| benchmark | model | run |") and len(md) == 2 + 3
    assert "| 2.0 |" in md[3] and "--set model.kind=continuum" in md[3]
    assert "cannot crack" in md[4]
    text = evt.plain(rows)
    assert "L2 +" in text and "cannot crack" in text
    doc = tmp_path / "doc.md"
    evt.write_doc(doc, rows, "python benchmarks/error_vs_time.py --only rod", "2026-01-01 00:00 UTC",
                  ("0.1", "0.2"), 12.0, quick=False)
    lines = doc.read_text().splitlines()
    assert lines[0].startswith("# ") and "`python benchmarks/error_vs_time.py --only rod`" in lines[2]
    assert "numba thread" in lines[4]


def test_fracture_block_preferred_and_headline_errors(evt):
    pts = [{"measured": 800.0}, {"measured": 590.0}]
    s = {"fracture": {"load_error_0365": 0.03, "load_error_0607": -0.04, "peak_load_N": 810.0,
                      "reference_points": pts}}
    r = evt.petersson_row_errors("/nonexistent", s)  # the block: the folder is not read
    assert r["source"] == "summary" and r["error"] == pytest.approx(0.04) and r["load_0365_N"] == 800.0
    s = {"fracture": {"peak_error": 0.012, "propagation_exponent": -0.47, "peak_load_N": 11.4,
                      "cbt_peak_load_N": 11.29, "propagation_load_error_mean": 0.02}}
    r = evt.dcb_row_errors("/nonexistent", s)
    assert r["source"] == "summary" and r["exponent_error"] == pytest.approx(0.06) and r["error"] == pytest.approx(0.06)
    with pytest.raises(OSError):  # no block (an adaptive run's crack_analytics only): read from the results
        evt.petersson_row_errors("/nonexistent", {"fracture": {"crack_analytics": {}}})


def test_cases_and_command_line(evt):
    full = {b: evt.cases(b, quick=False) for b in evt.BENCHMARKS}
    quick = {b: evt.cases(b, quick=True) for b in evt.BENCHMARKS}
    for b in evt.BENCHMARKS:
        assert [c.model.split(",")[0] for c in full[b]][:1] == ["particles"]
        for c in full[b] + quick[b]:
            assert c.scenario is None or (ROOT / "scenarios" / c.scenario).is_file()
    assert all("coarse" in c.scenario for c in quick["petersson"][:2])
    assert [c.slug for c in full["dcb"]] == ["dcb-particles", "dcb-adaptive", "dcb-adaptive_1_mm", "dcb-adaptive_0.5_mm",
                                                 "dcb-continuum"]
    assert evt.doc_args(["--only", "rod", "--out", "/x", "--no-write", "--doc=/y.md", "--quick"]) == \
        ["--only", "rod", "--quick"]
