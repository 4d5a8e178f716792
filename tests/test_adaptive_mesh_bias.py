"""Mesh bias of the adaptive mode (issue 14): a mode-I crack that should run straight
(scenarios/notched_plate_tension_adaptive.toml; the study on three seeds is
benchmarks/adaptive_mesh_bias.py, docs/adaptive-mesh-bias.md)."""
import math
from pathlib import Path

import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.analysis.crack_path import path_measures, separated_faces
from gdem_fracture.model_builder import build_model

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "notched_plate_tension_adaptive.toml"


def test_the_path_measures_of_a_known_zigzag():
    """Points on a line at 5 deg through (0, 0.1) with a +-a zig-zag about it: the roughness is a,
    the angle 5 deg, the largest deviation the line's end offset plus a; points behind the origin
    are left out."""
    a, h = 0.02, 0.05
    s = np.linspace(0.0, 1.0, 201)
    zig = a * np.where(np.arange(s.size) % 2 == 0, 1.0, -1.0)
    th = math.radians(5.0)
    y = 0.1 + math.tan(th) * s + zig / math.cos(th)  # offsets a normal to the line, a / cos(th) across x
    xy = np.stack([np.concatenate([s, [-0.5]]), np.concatenate([y, [7.0]])], axis=1)
    m = path_measures(xy, (0.0, 0.0), (1.0, 0.0), ligament=2.0, h=h)
    assert m["n_faces"] == s.size  # the point behind the origin is not counted
    assert m["angle_deg"] == pytest.approx(5.0, abs=0.01)
    assert m["roughness_rms_m"] == pytest.approx(a / math.cos(th), rel=1e-3)  # measured across the given line
    assert m["deviation_max_m"] == pytest.approx(y.max(), rel=1e-12)
    assert m["span"] == pytest.approx(0.5) and m["roughness_rms_over_h"] == pytest.approx(m["roughness_rms_m"] / h)
    # from the line through (0, 0.1): the offset 0.1 is gone, not the slope nor the zig-zag
    other = path_measures(xy, (0.0, 0.1), (1.0, 0.0), ligament=2.0, h=h)
    assert other["deviation_max_m"] == pytest.approx(y.max() - 0.1, rel=1e-12)
    assert other["roughness_rms_m"] == pytest.approx(m["roughness_rms_m"], rel=1e-9)


def test_a_coarse_single_edge_notched_plate_cracks_straight_through_its_ligament(tmp_path):
    """The scenario on 2 mm elements: the separated faces reach the far edge, within two elements
    of the notch's centre line, their line within 5 deg of it."""
    sets = ["output.plots=false", "mesh.element_size=0.002", "output.field_interval=0"]
    sim = gf.Simulation.from_toml(SCENARIO, sets)
    res = sim.run(out=tmp_path / "run", progress=False)
    s = res.summary
    assert abs(s["energy_balance_error"]) < 1e-2
    system = build_model(sim.scene).system
    faces = separated_faces(tmp_path / "run", system)
    m = path_measures(system.face_centroid[faces, :2], (0.015, 0.0), (1.0, 0.0), 0.045, 0.002)
    assert m["span"] > 0.9, m
    assert m["deviation_max_over_h"] < 2.0, m
    assert abs(m["angle_deg"]) < 5.0, m
    assert 0.0 < m["roughness_rms_over_h"] < 1.0, m
