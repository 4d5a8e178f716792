"""The Kalthoff-Winkler edge-notched plate (issue 15, item 4): the ``notched_plate`` generator
(gdem_fracture/mesh/plates.py) and the coarse scenario end to end
(scenarios/kalthoff_winkler_coarse.toml, run as a user runs it: ``gdem run SCENARIO``).

What is asserted of the coarse run (4 mm elements, ~25 s on one core): it finishes, the ledger
closes (< 1 %), a crack starts at each notch tip (within 2 elements) and runs into the plate away
from the impacted segment, their tip speeds are below the Rayleigh speed. The crack angle is only
loosely checked (40-90 deg): 4 mm faces with a 1.5 mm notch do not measure it; the full scenario
(scenarios/kalthoff_winkler.toml, 1.5 mm) is the measurement.
"""
import json
import math
import tomllib
from pathlib import Path

import numba
import numpy as np
import pytest

from gdem_fracture.cli import main as gdem
from gdem_fracture.errors import InputError
from gdem_fracture.mesh import MESH_BUILDERS, check_mesh
from gdem_fracture.mesh.plates import build_notched_plate
from gdem_fracture.scenario.loader import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
COARSE = SCEN / "kalthoff_winkler_coarse.toml"
# the coarse scenario's geometry (the generator's defaults but the mesh)
KW = dict(length=0.1, width=0.2, notch_length=0.05, notch_width=0.0015, notch_spacing=0.05)
SLAB = dict(element_size=0.004, thickness=0.004, layers_through_thickness=1)


@pytest.fixture(scope="module")
def plate():
    return build_notched_plate(**KW, **SLAB, jitter=0.25, seed=0)


# ----------------------------------------------------------------------------- the generator
def test_registered_and_groups_exist(plate):
    assert MESH_BUILDERS["notched_plate"] == ("gdem_fracture.mesh.plates", "build_notched_plate")
    for name, dim in (("impact", 0), ("impact_faces", 2), ("impact_edge", 0), ("left", 2), ("right", 2),
                      ("top", 2), ("bottom", 2), ("front", 2), ("back", 2), ("notch_faces", 2),
                      ("notch_upper_faces", 2), ("notch_lower_faces", 2), ("notch_tips", 0),
                      ("notch_tip_upper", 0), ("notch_tip_lower", 0), ("plate", 3)):
        g = plate.groups[name]
        assert g.dim == dim and len(g.entities) > 0, name
    check_mesh(plate)
    assert (plate.volumes() > 0).all()
    lo, hi = plate.points.min(0), plate.points.max(0)
    assert lo == pytest.approx([0.0, -0.1, 0.0], abs=1e-12) and hi == pytest.approx([0.1, 0.1, 0.004], abs=1e-12)
    # the volume: the plate less the two slots
    assert plate.volumes().sum() == pytest.approx((0.1 * 0.2 - 2 * 0.05 * 0.0015) * 0.004, rel=1e-9)


def test_notch_geometry(plate):
    P, T = plate.points, plate.tets
    c = P[T].mean(axis=1)
    for yc in (0.025, -0.025):  # no tet inside a notch slot
        inside = (c[:, 0] < 0.05) & (np.abs(c[:, 1] - yc) < 0.00075)
        assert not inside.any()
    # the tips where asked: x = notch_length, y at the notch's edges
    for name, yc in (("notch_tip_upper", 0.025), ("notch_tip_lower", -0.025)):
        p = P[plate.groups[name].entities]
        assert np.abs(p[:, 0] - 0.05).max() < 1e-12
        assert np.abs(p[:, 1] - yc).max() <= 0.00075 + 1e-12
        assert {round(v, 9) for v in p[:, 1]} >= {round(yc - 0.00075, 9), round(yc + 0.00075, 9)}
    # notch faces: flanks at y = yc +- w/2 for x <= a, tips at x = a
    f = P[plate.groups["notch_faces"].entities].mean(axis=1)
    flank = np.isclose(np.abs(np.abs(f[:, 1]) - 0.025), 0.00075, atol=1e-12) & (f[:, 0] <= 0.05 + 1e-12)
    tip = np.isclose(f[:, 0], 0.05, atol=1e-12) & (np.abs(np.abs(f[:, 1]) - 0.025) <= 0.00075 + 1e-12)
    assert (flank | tip).all() and tip.any()
    # the impacted segment: x = 0 between the notches
    q = P[plate.groups["impact"].entities]
    assert np.abs(q[:, 0]).max() < 1e-12 and np.abs(q[:, 1]).max() <= 0.025 - 0.00075 + 1e-12
    assert q[:, 1].min() == pytest.approx(-0.02425) and q[:, 1].max() == pytest.approx(0.02425)


def test_seeds_give_different_meshes(plate):
    meshes = [plate] + [build_notched_plate(**KW, **SLAB, jitter=0.25, seed=s) for s in (1, 2)]
    counts = {m.n_tets for m in meshes}
    assert len(counts) == 3, counts  # another topology per seed (the random size field)
    for m in meshes:
        assert (m.volumes() > 0).all()
        assert set(np.round(m.points[:, 2], 12)) == {0.0, 0.004}  # z never moved
        # the outline stays exact: every node of the outline faces on its line
        P = m.points
        for name, axis, values in (("left", 0, (0.0,)), ("right", 0, (0.1,)), ("top", 1, (0.1,)),
                                   ("bottom", 1, (-0.1,)),
                                   ("notch_faces", None, None)):
            idx = np.unique(m.groups[name].entities)
            if axis is not None:
                assert np.abs(P[idx, axis] - values[0]).max() < 1e-12, name
            else:
                on_flank = np.isclose(np.abs(np.abs(P[idx, 1]) - 0.025), 0.00075, atol=1e-12)
                on_tip = np.isclose(P[idx, 0], 0.05, atol=1e-12)
                assert (on_flank | on_tip).all()
    # the same seed: the same mesh; no jitter: the same mesh for every seed
    again = build_notched_plate(**KW, **SLAB, jitter=0.25, seed=0)
    assert np.array_equal(again.points, plate.points) and np.array_equal(again.tets, plate.tets)
    a, b = build_notched_plate(**KW, **SLAB, seed=0), build_notched_plate(**KW, **SLAB, seed=1)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.tets, b.tets)


def test_delaunay_edges_have_no_preferred_direction(plate):
    """The 2-D Delaunay triangulation (not Frontal-Delaunay's aligned lattice): in the crack
    region every 15 deg bin of in-plane edge directions holds 8.3 +- 3 % of the edges."""
    P, f = plate.points, plate.groups["front"].entities
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    d, c = P[e[:, 1]] - P[e[:, 0]], 0.5 * (P[e[:, 1]] + P[e[:, 0]])
    sel = (c[:, 0] > 0.045) & (c[:, 0] < 0.095) & (np.abs(c[:, 1]) > 0.03)
    ang = np.degrees(np.arctan2(d[sel, 1], d[sel, 0])) % 180.0
    h, _ = np.histogram(ang, bins=12, range=(0.0, 180.0))
    share = 100.0 * h / h.sum()
    assert share.min() > 5.3 and share.max() < 11.3, share.round(1)


def test_band_and_3d():
    m = build_notched_plate(**KW, element_size=0.01, band_size=0.004, band_width=0.02, thickness=0.01)
    assert m.n_tets > 0 and (m.volumes() > 0).all()
    c = m.points[m.tets].mean(axis=1)
    e = np.linalg.norm(m.points[m.tets[:, 0]] - m.points[m.tets[:, 1]], axis=1)
    near = np.abs(c[:, 0] - 0.05) < 0.005
    assert np.median(e[near]) < 0.7 * np.median(e[c[:, 0] > 0.09])


def test_bad_inputs():
    with pytest.raises(InputError):
        build_notched_plate(notch_length=0.2)
    with pytest.raises(InputError):
        build_notched_plate(notch_width=0.06)
    with pytest.raises(InputError):
        build_notched_plate(jitter=0.6)


def test_loader_takes_the_builder_keys_and_refuses_unknown_ones():
    doc = tomllib.loads(COARSE.read_text())
    sc = parse_scenario(doc, SCEN)
    assert sc.mesh.generator == "notched_plate"
    assert sc.mesh.builder_args["jitter"] == 0.25 and sc.mesh.builder_args["seed"] == 0
    assert sc.mesh.builder_args["layers_through_thickness"] == 1
    bad = json.loads(json.dumps(doc))
    bad["mesh"]["notch_depth"] = 0.05  # the beam's key, not the plate's
    with pytest.raises(InputError, match="notch_depth"):
        parse_scenario(bad, SCEN)
    bad = json.loads(json.dumps(doc))
    bad["mesh"]["jitter"] = 0.5
    with pytest.raises(InputError, match="jitter"):
        parse_scenario(bad, SCEN)
    assert load_scenario(SCEN / "kalthoff_winkler.toml", ["mesh.seed=2"]).mesh.builder_args["seed"] == 2


# ----------------------------------------------------------------------------- the coarse run
@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        out = tmp_path_factory.mktemp("kalthoff_winkler_coarse")
        assert gdem(["run", str(COARSE), "--out", str(out), "--no-progress"]) == 0
    finally:
        numba.set_num_threads(n)
    return out, json.loads((out / "summary.json").read_text())


def test_coarse_runs_end_to_end(coarse_run):
    out, summ = coarse_run
    assert summ["status"] == "finished"
    assert summ["t_end"] == pytest.approx(9.0e-5)
    assert summ["energy_balance_error"] < 0.01
    assert summ["n_bonds_deleted"] > 0
    assert (out / "crack_map.png").exists()


def test_coarse_cracks_start_at_the_notch_tips(coarse_run):
    _, summ = coarse_run
    ca = summ["fracture"]["crack_analytics"]
    assert "error" not in ca
    assert ca["notch_direction"] == [1.0, 0.0, 0.0] and ca["plane"] == "xy"
    tips = {+1: None, -1: None}
    for c in ca["cracks"]:
        x, y, _ = c["initiation_point_m"]
        for s in tips:
            if abs(x - 0.05) < 0.008 and abs(y - s * 0.025) < 0.008:
                assert tips[s] is None or tips[s]["initiation_time_s"] < c["initiation_time_s"]
                tips[s] = c
    assert tips[+1] is not None and tips[-1] is not None, [c["initiation_point_m"] for c in ca["cracks"]]
    for s, c in tips.items():
        assert c["length_final_m"] > 0.02  # it ran into the plate
        a = c["angle_to_notch_deg"]
        assert math.copysign(1.0, a) == s and 40.0 < abs(a) < 90.0, a  # away from the impacted segment
        assert c["speed_max_over_rayleigh"] < 1.0
    # (not asserted: the cracks the reflected wave opens at the far edge x = 100 mm after ~50 us;
    # their "tip speed" is that of a failure front swept by the wave, it can pass c_R)
