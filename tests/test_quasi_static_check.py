"""[model] quasi_static = true: the engine checks the kinetic / internal energy ratio before the
internal energy peaks and warns (with the cause and the fix) when the loading is too fast."""
import json

import numpy as np

from gdem_fracture.quasi_static import quasi_static_check as _quasi_static_check
from gdem_fracture.run import run_scenario
from gdem_fracture.scene import ModelSpec
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _series(kinetic_scale):
    t = np.linspace(0.0, 1.0, 201)
    internal = np.sin(np.pi * t) ** 2 * (t < 0.5) + (t >= 0.5) * np.exp(-(t - 0.5))  # peak at t = 0.5
    kinetic = kinetic_scale * internal + 0.3 * (t > 0.6)  # the snap-back after the peak is not counted
    zero = np.zeros_like(t)
    return {"time": t, "tet_strain": 0.7 * internal, "bond": 0.3 * internal, "contact": zero, "kinetic": kinetic}


def test_slow_loading_passes_and_the_post_peak_snap_back_is_not_counted():
    r = _quasi_static_check(_series(0.01), ModelSpec(quasi_static=True))
    assert r["ok"] and abs(r["kinetic_ratio_prepeak"] - 0.01) < 1e-9


def test_fast_loading_is_flagged_with_cause_and_fix():
    r = _quasi_static_check(_series(0.2), ModelSpec(quasi_static=True, kinetic_ratio_limit=0.05))
    assert not r["ok"] and abs(r["kinetic_ratio_prepeak"] - 0.2) < 1e-9
    assert "too fast" in r["message"] and "Fix:" in r["message"]


def test_a_dynamic_run_declared_quasi_static_warns(tmp_path):
    lines = []
    summ = run_scenario(ROOT / "scenarios" / "thesis_rod_longitudinal.toml",
                        ["model.quasi_static=true", "time.end=1.0e-4", "output.plots=false"],
                        out=tmp_path / "run", log=lines.append)
    qs = json.loads((tmp_path / "run" / "summary.json").read_text())["quasi_static_check"]
    assert qs == summ["quasi_static_check"] and not qs["ok"]
    assert qs["kinetic_ratio_prepeak"] > 0.5  # a wave: kinetic and strain energy are comparable
    assert any(s.startswith("gdem: warning: kinetic energy reached") for s in lines)


def test_no_check_unless_declared(tmp_path):
    summ = run_scenario(ROOT / "scenarios" / "thesis_rod_longitudinal.toml", ["time.end=2.0e-5", "output.plots=false"],
                        out=tmp_path / "run", log=lambda *a: None)
    assert summ["quasi_static_check"] is None
