"""Crack analytics (issue 15, item 3): gdem_fracture.analysis.cracks on synthetic failure logs
with known answers, the Rayleigh speed against published values, and end to end on a short run
of the coarse DCB (its crack runs along the interface, +x) and the command on a folder.

The synthetic cracks are lines of face centroids every h/2 (h = 1 mm) through a 2 mm thick plate
(3 layers in z), each centroid moved off the line by up to +-0.1 h and its failure time by up to
+0.2 h / v (so the tip speed has noise of about 5 % over the 4 h smoothing window).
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
    comes; they belong to the crack but it did not grow into them, and they are left out of its
    initiation, length and speed."""
    xyz, t = line_crack((0.0, 0.0), 30.0, 1500.0, 1e-5, 0.05)
    rng = np.random.default_rng(9)
    early = rng.random(t.size) < 0.10
    t[early] = rng.uniform(0.0, t[early])
    block, series = ca.analyse(ca.FailureLog(t, xyz, np.full(t.size, H), bounds=PLATE))
    assert block["n_cracks"] == 1
    c = block["cracks"][0]
    assert c["n_faces"] == t.size and c["n_grown_faces"] < t.size - early.sum() // 2  # measured 278 of 300
    assert np.hypot(*c["initiation_point_m"][:2]) < 1.5 * H  # measured 1.0 mm from the true start
    assert c["angle_deg"] == pytest.approx(30.0, abs=1.0)
    assert np.nanmedian(series["cracks"][0]["speed"]["speed_m_s"]) == pytest.approx(1500.0, rel=0.02)
    assert c["speed_max_m_s"] < 1.25 * 1500.0  # measured 1741: the maximum of a noisier secant
    assert c["n_branching_events"] == 0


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
