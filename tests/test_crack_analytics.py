"""Crack analytics (issue 15, item 3): gdem_fracture.analysis.cracks on synthetic failure logs
with known answers, the Rayleigh speed against published values, and end to end on a short run
of the coarse DCB (its crack runs along the interface, +x) and the command on a folder.

The synthetic cracks are lines of face centroids every h/2 (h = 1 mm) through a 2 mm thick plate
(3 layers in z), each centroid moved off the line by up to +-0.1 h and its failure time by up to
+0.2 h / v (so the tip speed has noise of about 5 % over the 4 h smoothing window). A crack whose
far part nucleated ahead and was linked later by a ligament (issue 15: the Kalthoff-Winkler cracks
of seed 0, seed 2 and the fine plate) must be measured whole, with one coalescence event.
"""
import json
import math
from pathlib import Path

import numba
import numpy as np
import pytest

from gdem_fracture.analysis import cracks as ca

ROOT = Path(__file__).resolve().parents[1]
H = 1e-3
PLATE = np.array([[-0.1, -0.1, 0.0], [0.1, 0.1, 0.002]])  # thinnest in z: the default plane is xy


def line_crack(start, angle_deg, speed, t0, length, seed=0, h=H):
    """(centroids (n, 3), times (n,)) of a straight through-thickness crack."""
    rng = np.random.default_rng(seed)
    s = np.arange(0.0, length, h / 2)
    d = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    normal = np.array([-d[1], d[0]])
    xyz, t = [], []
    for z in np.linspace(0.0, 0.002, 3):
        xy = np.asarray(start, float) + s[:, None] * d + rng.uniform(-0.1, 0.1, s.size)[:, None] * h * normal
        xyz.append(np.c_[xy, np.full(s.size, z)])
        t.append(t0 + s / speed + rng.uniform(0.0, 0.2, s.size) * h / speed)
    return np.vstack(xyz), np.concatenate(t)


def log_of(*cracks):
    xyz = np.vstack([c[0] for c in cracks])
    t = np.concatenate([c[1] for c in cracks])
    return ca.FailureLog(t, xyz, np.full(len(t), H), bounds=PLATE)


ALU = {"young_modulus": 72.0e9, "poisson_ratio": 0.25, "density": 2700.0}


def test_a_straight_crack_at_a_known_angle_and_speed_is_recovered():
    block, series = ca.analyse(log_of(line_crack((0.0, 0.0), 30.0, 1500.0, 1e-5, 0.05)), material=ALU)
    assert block["plane"] == "xy" and block["n_cracks"] == 1 and block["n_small_clusters"] == 0
    c = block["cracks"][0]
    assert c["angle_deg"] == pytest.approx(30.0, abs=1.0)  # measured 30.02
    assert block["crack_angle_deg"] == [c["angle_deg"]]  # no notch direction: the in-plane angle
    assert c["initiation_time_s"] == pytest.approx(1e-5, abs=0.2 * H / 1500.0)
    np.testing.assert_allclose(c["initiation_point_m"][:2], 0.0, atol=0.2 * H)
    assert c["length_final_m"] == pytest.approx(0.05, abs=H)
    v = series["cracks"][0]["speed"]["speed_m_s"]
    assert np.nanmedian(v) == pytest.approx(1500.0, rel=0.02)  # measured 1499
    assert block["crack_speed_max_m_s"] == pytest.approx(1500.0, rel=0.05)  # measured 1556 (the time noise)
    assert c["speed_mean_m_s"] == pytest.approx(1500.0, rel=0.02)
    assert c["n_branching_events"] == 0 and block["n_branching_events"] == 0
    cR = block["rayleigh_speed_m_s"]
    assert cR == pytest.approx(0.9194 * block["shear_speed_m_s"], rel=1e-4)
    assert block["crack_speed_max_over_rayleigh"] == pytest.approx(block["crack_speed_max_m_s"] / cR)


def test_two_cracks_from_two_notches_are_two_cracks_with_their_own_angles():
    left = line_crack((-0.05, 0.0), 60.0, 800.0, 1e-5, 0.03, seed=1)
    right = line_crack((0.05, 0.0), 120.0, 900.0, 2e-5, 0.03, seed=2)
    block, _ = ca.analyse(log_of(right, left), notch_direction=(0.0, 1.0, 0.0))  # the log in any order
    assert block["n_cracks"] == 2
    a, b = block["cracks"]  # in the order they started
    assert a["initiation_time_s"] < b["initiation_time_s"]
    assert a["initiation_point_m"][0] == pytest.approx(-0.05, abs=H)
    assert (a["angle_deg"], b["angle_deg"]) == (pytest.approx(60.0, abs=1.0), pytest.approx(120.0, abs=1.0))
    # to the notch direction (+y), signed about +z: -30 and +30 deg
    assert block["crack_angle_deg"] == [pytest.approx(-30.0, abs=1.0), pytest.approx(30.0, abs=1.0)]
    assert a["speed_max_m_s"] == pytest.approx(800.0, rel=0.05)
    assert b["speed_max_m_s"] == pytest.approx(900.0, rel=0.05)
    assert block["crack_speed_max_m_s"] == b["speed_max_m_s"]
    assert block["n_branching_events"] == 0


def test_faces_failed_before_the_crack_reached_them_do_not_move_its_start_or_speed():
    """A random-strength run: 10 % of the path's faces fail early, at random times before the tip
    comes. They belong to the crack and to its length (the crack is all its faces), but not to its
    start; a lone one does not move its tip for the speed, a group of them beyond the tip is a
    part that nucleated ahead (here a chance one: 4 adjacent weak faces 45.5-48 mm out)."""
    xyz, t = line_crack((0.0, 0.0), 30.0, 1500.0, 1e-5, 0.05)
    rng = np.random.default_rng(9)
    early = rng.random(t.size) < 0.10
    t[early] = rng.uniform(0.0, t[early])
    block, series = ca.analyse(ca.FailureLog(t, xyz, np.full(t.size, H), bounds=PLATE))
    assert block["n_cracks"] == 1
    c = block["cracks"][0]
    assert c["n_faces"] == t.size and c["n_grown_faces"] < t.size - early.sum() // 2  # measured 278 of 300
    assert np.hypot(*c["initiation_point_m"][:2]) < 1.5 * H  # measured 1.0 mm from the true start
    assert c["length_final_m"] == pytest.approx(0.0495 - np.hypot(*c["initiation_point_m"][:2]), abs=0.2 * H)
    assert c["angle_deg"] == pytest.approx(30.0, abs=1.0)
    assert np.nanmedian(series["cracks"][0]["speed"]["speed_m_s"]) == pytest.approx(1500.0, rel=0.02)
    assert c["speed_max_m_s"] < 1.25 * 1500.0  # measured 1741: the maximum of a noisier secant
    assert c["n_branching_events"] == 0
    # every event: a group of >= 2 faces that reached more than a link distance (1.5 h) past the tip
    assert c["n_coalescence_events"] == len(c["coalescence_events"]) >= 1  # measured 4 (three pairs, the four)
    for e in c["coalescence_events"]:
        assert e["n_faces"] >= 2 and e["part_radius_m"][1] - e["length_before_m"] > 1.5 * H
        assert e["nucleation_time_s"] < e["time_s"] and e["length_jump_m"] > 0
    four = [e for e in c["coalescence_events"] if e["n_faces"] == 4]
    assert len(four) == 1 and four[0]["part_radius_m"][1] == pytest.approx(0.048, abs=0.5 * H)


@pytest.mark.parametrize("half_angle", [15.0, 30.0])
def test_a_crack_that_branches_into_two_reports_one_event_at_the_branch(half_angle):
    v, at = 1000.0, 0.03  # the stem runs 30 mm at 1000 m/s: branches at 30 us
    stem = line_crack((0.0, 0.0), 0.0, v, 0.0, at, seed=3)
    up = line_crack((at, 0.0), half_angle, v, at / v, 0.03, seed=4)
    down = line_crack((at, 0.0), -half_angle, v, at / v, 0.03, seed=5)
    block, series = ca.analyse(log_of(stem, up, down))
    assert block["n_cracks"] == 1
    c = block["cracks"][0]
    assert c["n_branching_events"] == 1, c["branching_events"]
    e = c["branching_events"][0]
    assert (e["fronts_before"], e["fronts"]) == (1, 2)
    assert e["time_s"] == pytest.approx(30e-6, abs=1e-6)  # measured 30.5 us (detected at 34.6 / 32.5 us)
    assert e["point_m"][0] == pytest.approx(at, abs=1.5 * H) and abs(e["point_m"][1]) < H
    assert e["detected_time_s"] >= e["time_s"]
    assert c["angle_deg"] == pytest.approx(0.0, abs=1.0)  # the branches are symmetric
    assert series["cracks"][0]["fronts_per_shell"].max() == 2


def test_a_crack_running_both_ways_from_its_start_is_not_a_branching():
    block, _ = ca.analyse(log_of(line_crack((0.0, 0.0), 0.0, 1000.0, 0.0, 0.03, seed=6),
                                 line_crack((0.0, 0.0), 180.0, 1000.0, 0.0, 0.03, seed=7)))
    assert block["n_cracks"] == 1 and block["n_branching_events"] == 0


def test_a_plain_crack_at_a_known_speed_gives_that_speed_exactly():
    """No noise: faces every h/2 at t = s / v in 3 layers; every secant is w / (w / v)."""
    v = 1234.0
    s = np.arange(0.0, 0.04, H / 2)
    xyz = np.vstack([np.c_[s, np.zeros_like(s), np.full_like(s, z)] for z in (0.0, 0.001, 0.002)])
    t = np.tile(s / v, 3)
    block, series = ca.analyse(ca.FailureLog(t, xyz, np.full(t.size, H), bounds=PLATE))
    c = block["cracks"][0]
    assert block["n_cracks"] == 1 and c["n_grown_faces"] == c["n_faces"] == t.size
    assert c["n_coalescence_events"] == 0 and block["n_coalescence_events"] == 0
    assert c["length_final_m"] == pytest.approx(s[-1], rel=1e-12)
    speed = series["cracks"][0]["speed"]
    assert speed["speed_m_s"].size > 100 and np.all(speed["stretch"] == 0)
    np.testing.assert_allclose(speed["speed_m_s"], v, rtol=1e-9)
    assert c["speed_max_m_s"] == pytest.approx(v, rel=1e-9) and c["speed_mean_m_s"] == pytest.approx(v, rel=1e-9)
    assert [st["kind"] for st in series["cracks"][0]["stretches"]] == ["front"]


def ligament_crack(angle=20.0, seed=10):
    """A straight crack at ``angle``: the main part runs 0-30 mm at 1000 m/s (0-30 us) and stops; a
    part nucleates ahead at 36 mm at 28 us and grows both ways, forward at 800 m/s to 60 mm (58 us)
    and back at 500 m/s to 33 mm (34 us); the ligament between them, 30-33 mm, breaks at once at
    36 us. (centroids, times, the unit direction)"""
    d = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    main = line_crack((0.0, 0.0), angle, 1000.0, 0.0, 0.030, seed=seed)
    fwd = line_crack(0.036 * d, angle, 800.0, 28e-6, 0.024, seed=seed + 1)
    back = line_crack(0.0355 * d, angle + 180.0, 500.0, 28e-6 + 0.0005 / 500.0, 0.0025, seed=seed + 2)
    lig = line_crack(0.030 * d, angle, 1000.0, 0.0, 0.003, seed=seed + 3)
    lig = (lig[0], np.full(lig[1].size, 36e-6))  # the ligament: one step
    xyz = np.vstack([main[0], fwd[0], back[0], lig[0]])
    t = np.concatenate([main[1], fwd[1], back[1], lig[1]])
    return xyz, t, d


def test_a_crack_linked_past_a_late_ligament_is_measured_whole_with_one_coalescence():
    xyz, t, d = ligament_crack()
    block, series = ca.analyse(ca.FailureLog(t, xyz, np.full(t.size, H), bounds=PLATE))
    assert block["n_cracks"] == 1
    c, ser = block["cracks"][0], series["cracks"][0]
    assert c["n_faces"] == t.size
    # the far part's faces failed before the ligament: before 36 us, 33-41.6 mm (the faces failed
    # ahead); everything after grew from the crack
    ahead = (t < 36e-6) & (xyz[:, :2] @ d > 0.0325)
    assert c["n_grown_faces"] == t.size - ahead.sum()
    # the whole crack: its length, its direction
    assert c["length_final_m"] == pytest.approx(0.0595, abs=0.3 * H)
    assert c["angle_deg"] == pytest.approx(20.0, abs=0.5)
    assert c["initiation_time_s"] == pytest.approx(0.0, abs=1e-7)
    # one coalescence: the part that nucleated at 36 mm at 28 us joined at 36 us
    assert c["n_coalescence_events"] == 1 and block["n_coalescence_events"] == 1
    e = c["coalescence_events"][0]
    assert e["time_s"] == pytest.approx(36e-6, abs=1e-9)
    assert e["nucleation_time_s"] == pytest.approx(28e-6, abs=0.2 * H / 800.0)
    assert np.asarray(e["nucleation_point_m"][:2]) @ d == pytest.approx(0.036, abs=0.3 * H)
    # how far ahead: the main tip was at 27.5 mm then (the faces at 28 mm fail just after 28 us)
    assert e["ahead_m"] == pytest.approx(0.036 - 0.0275, abs=0.3 * H)
    assert e["gap_m"] == pytest.approx(0.0335 - 0.0295, abs=0.3 * H)  # part at 33.5 mm, tip at 29.5
    # where it linked: the ligament's faces next to the part (the ligament runs 30-32.5 mm)
    assert np.asarray(e["point_m"][:2]) @ d == pytest.approx(0.0325, abs=0.5 * H)
    assert e["radius_m"] == pytest.approx(0.0325, abs=0.5 * H)
    assert e["n_faces"] == ahead.sum()
    assert e["length_before_m"] == pytest.approx(0.0295, abs=0.2 * H)
    assert e["length_after_m"] == pytest.approx(0.036 + 800.0 * 8e-6, abs=0.6 * H)  # the far end at 36 us
    assert e["length_jump_m"] == pytest.approx(e["length_after_m"] - e["length_before_m"])
    assert e["speed_max_m_s"] == pytest.approx(800.0, rel=0.06)  # its ends before the link: 800 (far), 500 (near)
    # the length over time: all faces joined by then, the jump at 36 us
    L = ser["length"]
    assert np.all(np.diff(L["length_m"]) >= 0) and L["length_m"][-1] == pytest.approx(c["length_final_m"])
    before = L["length_m"][L["time_s"] < 36e-6]
    assert before.max() == pytest.approx(e["length_before_m"])
    # the tip speed over the continuous stretches: the front to the link; the front from the part's
    # far end (from its nucleation, through the link, on); the part's near end, growing back
    kinds = [(st["kind"], st["event"]) for st in ser["stretches"]]
    assert kinds == [("front", None), ("front", 0), ("ahead_near_end", 0)]
    st = ser["stretches"]
    assert st[0]["end_time_s"] < 36e-6 and st[1]["start_time_s"] == pytest.approx(28e-6, abs=0.2 * H / 800.0)
    sp = ser["speed"]
    assert np.isfinite(sp["speed_m_s"][sp["stretch"] >= 0]).all()  # no window across the jump
    for m, want in enumerate((1000.0, 800.0, 500.0)):
        v = sp["speed_m_s"][sp["stretch"] == m]
        assert v.size and np.median(v) == pytest.approx(want, rel=0.03), (m, np.median(v))
        # no fake speed at the jump (a window across it would give > 2x); the maximum has the
        # lattice's noise: a window end just past a row of faces shortens it by h/2 of 4 h (+14 %)
        assert v.max() < 1.2 * want, (m, v.max())
    assert c["speed_max_m_s"] == pytest.approx(1000.0, rel=0.06)  # measured 1035
    # between two stretches a NaN row, so that a plain line plot does not join them
    sep = sp["stretch"] == -1
    assert sep.sum() == 2 and np.isnan(sp["time_s"][sep]).all() and np.isnan(sp["speed_m_s"][sep]).all()


def test_the_old_time_ordered_walk_stopped_at_a_late_ligament_and_the_join_times_do_not():
    """Faces in a row (linked to their neighbours), failed at 0, 5, 2, 6, 7 us: the third failed
    before the second linked it (it joins at 5 us), the fourth grew from it (joined when it failed)."""
    xyz = np.c_[np.arange(5) * H, np.zeros(5), np.zeros(5)]
    t = np.array([0.0, 5.0, 2.0, 6.0, 7.0]) * 1e-6
    o = np.argsort(t, kind="stable")
    pairs = ca.link_pairs(xyz[o], np.full(5, H))
    tj = ca.join_times(t[o], pairs, 0)
    np.testing.assert_allclose(tj[np.argsort(o)], np.array([0.0, 5.0, 5.0, 6.0, 7.0]) * 1e-6)
    grown, root = ca.grown_faces(t[o], pairs, initiation_faces=1)
    assert root == 0 and grown[np.argsort(o)].tolist() == [True, True, False, True, True]
    # a face linked to nothing joins never
    assert np.isinf(ca.join_times(np.array([0.0, 1.0]), np.zeros((0, 2), np.int64), 0)[1])
    # the minimax is vectorised over a tree of 20 000 faces in a row, failed in random order
    n = 20000
    rng = np.random.default_rng(1)
    tt = np.sort(rng.random(n))
    pos = rng.permutation(n)  # face k sits at x = pos[k]
    chain = np.sort(np.c_[np.argsort(pos)[:-1], np.argsort(pos)[1:]], axis=1)
    root = int(np.argsort(pos)[0])
    tj = ca.join_times(tt, chain, root)
    # along the row from its end, the join time is the running maximum of the failure times
    np.testing.assert_array_equal(tj[np.argsort(pos)], np.maximum.accumulate(tt[np.argsort(pos)]))


def test_faces_are_linked_within_1_5_face_sizes_and_optionally_in_time():
    xyz = np.array([[0, 0, 0], [1.4, 0, 0], [2.8, 0, 0], [4.4, 0, 0]]) * H
    t = np.array([0.0, 1.0, 2.0, 3.0]) * 1e-6
    h = np.full(4, H)
    assert ca.cluster_faces(xyz, t, h).tolist() == [0, 0, 0, 1]  # 1.6 h apart: not linked
    assert ca.cluster_faces(xyz, t, h, link_time=0.5e-6).tolist() == [0, 1, 2, 3]
    # the larger of two face sizes sets the link distance
    assert ca.cluster_faces(xyz, t, np.array([H, H, H, 1.1 * H])).tolist() == [0, 0, 0, 0]
    # face size of the face two tets share: sqrt(2 A)
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]], float) * 2e-3
    tets = np.array([[0, 1, 2, 3], [0, 2, 1, 4], [1, 2, 3, 4]])
    hs = ca.face_sizes(pts, tets, np.array([0, 0]), np.array([1, 2]))
    assert hs[0] == pytest.approx(2e-3) and hs[1] == pytest.approx(math.sqrt(4e-6 * math.sqrt(3)))


def test_the_plane_is_named_or_normal_to_the_thinnest_extent():
    assert ca.plane_axes(None, PLATE)[0] == "xy"
    assert ca.plane_axes(None, np.array([[0, 0, 0], [1.0, 0.1, 0.5]]))[0] == "xz"
    name, axes = ca.plane_axes("zx")
    np.testing.assert_allclose(axes, [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    _, axes = ca.plane_axes((0.0, 0.0, 2.0))
    np.testing.assert_allclose(axes[2], [0, 0, 1])
    assert abs(np.linalg.det(axes) - 1.0) < 1e-12
    with pytest.raises(ValueError, match="two of the axes"):
        ca.plane_axes("xx")


def test_rayleigh_speed_against_the_published_ratio_and_viktorov():
    E, rho = 1.0, 1.0
    for nu, ratio in ((0.25, 0.9194), (0.0, 0.8740), (0.3, 0.9274), (0.4999, 0.9553)):  # published roots
        cS = math.sqrt(E / (2 * (1 + nu)) / rho)
        assert ca.rayleigh_speed(E, nu, rho) / cS == pytest.approx(ratio, abs=1e-4), nu
    nus = np.linspace(0.0, 0.499, 51)
    exact = np.array([ca.rayleigh_speed(E, nu, rho) / math.sqrt(E / (2 * (1 + nu)) / rho) for nu in nus])
    # Viktorov (1967): (0.87 + 1.12 nu) / (1 + nu) within 0.5 % for all nu
    assert np.max(np.abs((0.87 + 1.12 * nus) / (1 + nus) / exact - 1)) < 0.005
    # the form of the brief, (0.862 + 1.14 nu) / (1 + nu): within 0.5 % from nu = 0.15 (1.4 % at nu = 0)
    dev = np.abs((0.862 + 1.14 * nus) / (1 + nus) / exact - 1)
    assert np.max(dev[nus >= 0.15]) < 0.005 and dev[0] > 0.01
    # the block's speeds for a material
    s = ca.material_speeds({"young_modulus": 72.8e9, "poisson_ratio": 0.33, "density": 2789.0})
    assert s["rayleigh_speed_m_s"] == pytest.approx(2920.0, abs=1.0)


# ----------------------------------------------------------------------------- a real run
@pytest.fixture(scope="module")
def dcb_run(tmp_path_factory):
    """The coarse DCB with weak interface bonds to 0.1 ms (as tests/test_results_format_doc.py):
    12 interface bonds ahead of the pre-crack tip (x = 30 mm) fail from 68 us on."""
    from gdem_fracture.run import run_scenario

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    out = tmp_path_factory.mktemp("dcb_weak")
    try:
        summary = run_scenario(ROOT / "scenarios" / "dcb_mode1_coarse.toml",
                               ["time.end=1e-4", "output.field_interval=5e-5", "output.plots=false",
                                "bond.strength_normal=1e5", "bond.strength_shear=2e5", "bond.G_Ic=0.01",
                                "bond.G_IIc=0.04", "loads.0.time_function.duration=1e-5",
                                "loads.1.time_function.duration=1e-5"],
                               out=out, progress=False, log=lambda *a: None)
    finally:
        numba.set_num_threads(n)
    return out, summary


def test_the_run_summary_holds_a_crack_along_the_dcb_axis(dcb_run):
    out, summary = dcb_run
    assert summary["status"] == "finished" and summary["n_bonds_deleted"] > 5
    fr = summary["fracture"]
    assert fr["kind"] == "dcb" and "peak_load_N" in fr  # the fracture report's block is kept
    ca_block = fr["crack_analytics"]
    assert json.loads((out / "summary.json").read_text())["fracture"]["crack_analytics"] == ca_block
    assert ca_block["source"] == "deletions" and ca_block["n_failed_faces"] == summary["n_bonds_deleted"]
    assert ca_block["plane"] == "xy" and ca_block["notch_direction"] == [1.0, 0.0, 0.0]  # the dcb generator's
    assert ca_block["n_cracks"] == 1
    c = ca_block["cracks"][0]
    assert abs(ca_block["crack_angle_deg"][0]) < 2.0  # along +x: measured 0.0
    assert 0.030 <= c["initiation_point_m"][0] <= 0.034 and c["initiation_point_m"][1] == pytest.approx(0.006)
    assert c["length_final_m"] > 0.008  # measured 10.0 mm
    # E = 3 GPa, nu = 0.35, rho = 1190: c_R = 903.5 m/s; the crack runs at ~0.36 c_R
    assert ca_block["rayleigh_speed_m_s"] == pytest.approx(903.5, abs=0.5)
    assert 0.0 < ca_block["crack_speed_max_m_s"] < ca_block["rayleigh_speed_m_s"]
    assert ca_block["figures"] == [] and not (out / "crack_map.png").exists()  # plots = false
    full = json.loads((out / ca.REPORT_NAME).read_text())
    assert full["series"][0]["length"]["length_m"][-1] == pytest.approx(c["length_final_m"])


def test_the_command_reruns_on_the_folder_and_refuses_bad_folders_in_one_line(dcb_run, tmp_path, capsys):
    out, summary = dcb_run
    assert ca.main([str(out), "--plane", "xz", "--notch-direction", "none"]) == 0
    assert "cracks: 1 from" in capsys.readouterr().out
    block = json.loads((out / "summary.json").read_text())["fracture"]["crack_analytics"]
    assert block["plane"] == "xz" and block["notch_direction"] is None
    assert abs(block["crack_angle_deg"][0]) < 2.0  # from +x in the xz plane: still along x
    assert (out / "crack_map.png").stat().st_size > 5000 and (out / "crack_speed.png").stat().st_size > 5000
    assert json.loads((out / "summary.json").read_text())["fracture"]["peak_load_N"] == summary["fracture"]["peak_load_N"]
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "results.h5").write_text("not hdf5")
    for folder, expect in ((tmp_path / "nope", "no such run folder"), (tmp_path / "empty", "no results.h5"),
                           (tmp_path / "broken", "cannot read results.h5")):
        assert ca.main([str(folder)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("gdem: error: ") and expect in err and err.count("\n") == 1, err
    assert ca.main([str(out), "--plane", "xx"]) == 2
    assert "two of the axes" in capsys.readouterr().err


def test_every_key_of_the_block_is_in_the_results_format_doc(dcb_run):
    out, summary = dcb_run
    doc = (ROOT / "docs" / "results-format.md").read_text()
    section = doc[doc.index("## The crack analytics in summary.json"):doc.index("## Notation")]
    block = summary["fracture"]["crack_analytics"]
    keys = set(block) | set(block["cracks"][0]) | set(block["method"])
    missing = sorted(k for k in keys if f"`{k}`" not in section)
    assert not missing, f"docs/results-format.md does not list {missing}"
