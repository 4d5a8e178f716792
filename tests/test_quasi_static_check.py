"""[model] quasi_static = true: the engine checks the kinetic / internal energy ratio where it
matters -- from the internal energy's reaching 20 % of its maximum, through its peak and over the
post-peak branch (there against the peak value) -- and warns (with the cause and the fix) when the
loading is too fast. The start of a ramp, where the internal energy is still tiny, is not judged."""
import json

import numpy as np

from gdem_fracture.quasi_static import kinetic_ratio_max, quasi_static_check as _quasi_static_check
from gdem_fracture.run import run_scenario
from gdem_fracture.scene import ModelSpec
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _series(kinetic_scale, post_peak=0.0, early=0.0):
    """Internal energy rising to a peak at t = 0.5, then falling to 1/e of it (bonds dissipating);
    kinetic energy kinetic_scale x the internal energy, plus ``early`` x the internal energy while
    it is below 10 % of its peak (the start of a ramp), plus ``post_peak`` x the peak after t = 0.6."""
    t = np.linspace(0.0, 1.0, 201)
    internal = np.sin(np.pi * t) ** 2 * (t < 0.5) + (t >= 0.5) * np.exp(-2.0 * (t - 0.5))
    kinetic = kinetic_scale * internal + early * internal * (internal < 0.1) * (t < 0.5) + post_peak * (t > 0.6)
    zero = np.zeros_like(t)
    return {"time": t, "tet_strain": 0.7 * internal, "bond": 0.3 * internal, "contact": zero, "kinetic": kinetic}


def test_slow_loading_passes():
    r = _quasi_static_check(_series(0.01), ModelSpec(quasi_static=True))
    assert r["ok"] and r["message"] == "kinetic ratio within the limit"
    assert abs(r["kinetic_ratio_prepeak"] - 0.01) < 1e-9 and abs(r["kinetic_ratio_at_peak"] - 0.01) < 1e-9
    assert r["peak_time_s"] == 0.5 and r["limit"] == 0.05


def test_the_start_of_a_ramp_is_not_judged():
    """300 % kinetic / internal energy while the internal energy is under 10 % of its peak (a
    velocity ramp's first microseconds): not a sign that the peak is dynamic."""
    s = _series(0.01, early=3.0)
    r = _quasi_static_check(s, ModelSpec(quasi_static=True))
    assert r["ok"] and r["kinetic_ratio"] < 0.011
    internal = s["tet_strain"] + s["bond"]
    assert r["from_time_s"] == s["time"][np.argmax(internal >= 0.2)]  # from 20 % of the peak on


def test_fast_loading_is_flagged_with_cause_and_fix():
    r = _quasi_static_check(_series(0.2), ModelSpec(quasi_static=True, kinetic_ratio_limit=0.05))
    assert not r["ok"] and abs(r["kinetic_ratio_prepeak"] - 0.2) < 1e-9
    assert "too fast" in r["message"] and "Fix:" in r["message"]
    assert "before the internal energy's peak" in r["message"]


def test_the_post_peak_branch_is_judged_against_the_peak_internal_energy():
    # 3 % of the peak after it: within 5 %, although it is up to 8 % of the fallen internal energy
    s = _series(0.01, post_peak=0.03)
    r = _quasi_static_check(s, ModelSpec(quasi_static=True))
    t_first = s["time"][s["time"] > 0.6][0]  # the largest: the first record of the extra kinetic energy
    assert r["ok"] and abs(r["kinetic_ratio_postpeak"] - (0.03 + 0.01 * np.exp(-2.0 * (t_first - 0.5)))) < 1e-9
    # a dynamic snap-back after the peak: 30 % of the peak energy is flagged, and said to be after it
    r = _quasi_static_check(_series(0.01, post_peak=0.3), ModelSpec(quasi_static=True))
    assert not r["ok"] and r["kinetic_ratio_postpeak"] > 0.3 and r["at_time_s"] > 0.6
    assert "after the internal energy's peak (t = 0.5 s)" in r["message"]
    assert r["kinetic_ratio"] == max(r["kinetic_ratio_prepeak"], r["kinetic_ratio_at_peak"], r["kinetic_ratio_postpeak"])


def test_kinetic_ratio_max_is_the_checks_measure():
    s = _series(0.01, early=3.0, post_peak=0.3)
    assert kinetic_ratio_max(s) == _quasi_static_check(s, ModelSpec(quasi_static=True))["kinetic_ratio"]
    zero = {k: np.zeros(3) for k in ("time", "tet_strain", "bond", "contact", "kinetic")}
    assert kinetic_ratio_max(zero) is None and _quasi_static_check(zero, ModelSpec(quasi_static=True))["ok"]


def test_a_dynamic_run_declared_quasi_static_warns(tmp_path):
    lines = []
    summ = run_scenario(ROOT / "scenarios" / "thesis_rod_longitudinal.toml",
                        ["model.quasi_static=true", "time.end=1.0e-4", "output.plots=false"],
                        out=tmp_path / "run", log=lines.append)
    qs = json.loads((tmp_path / "run" / "summary.json").read_text())["quasi_static_check"]
    assert qs == summ["quasi_static_check"] and not qs["ok"]
    assert qs["kinetic_ratio"] > 0.5  # a wave: kinetic and strain energy are comparable
    assert any(s.startswith("gdem: warning: kinetic energy reached") for s in lines)


def test_no_check_unless_declared(tmp_path):
    summ = run_scenario(ROOT / "scenarios" / "thesis_rod_longitudinal.toml", ["time.end=2.0e-5", "output.plots=false"],
                        out=tmp_path / "run", log=lambda *a: None)
    assert summ["quasi_static_check"] is None
