"""The fracture report of adaptive runs (``model.kind = "adaptive"``), end to end: ``gdem run``
writes the same ``fracture`` block as for a particle run (load-deflection errors against
Petersson's points and the implicit same-law reference, the DCB's corrected-beam-theory peak),
the figures and the renders of the cohesive faces, and the energy checks of the cohesive faces
(their law state from the last checkpoint) instead of the deleted bonds'.

Two runs: the coarse adaptive Petersson beam as shipped (~12 s alone on one thread; no node
pair separates in it) and a short, coarse adaptive DCB (mesh 2 mm, stopped at 11 ms, no
figures: a few faces separate, for the separated pairs' energy). Numbers checked against what
the test computes itself from results.h5 and checkpoint.h5.
"""
import json
import math
from pathlib import Path

import h5py
import numba
import numpy as np
import pytest

from gdem_fracture.cli import main as gdem
from gdem_fracture.report.fracture import describe, fracture_summary, report

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def one_thread():
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


def _gdem_run(scenario, out, *overrides):
    args = ["run", str(scenario), "--out", str(out), "--no-progress"]
    for o in overrides:
        args += ["--set", o]
    assert gdem(args) == 0
    summ = json.loads((out / "summary.json").read_text())
    return out, summ, summ["fracture"]


@pytest.fixture(scope="module")
def beam(tmp_path_factory, one_thread):
    return _gdem_run(SCEN / "petersson_beam_adaptive_coarse.toml", tmp_path_factory.mktemp("adaptive_beam"))


@pytest.fixture(scope="module")
def dcb(tmp_path_factory, one_thread):
    return _gdem_run(SCEN / "dcb_mode1_adaptive.toml", tmp_path_factory.mktemp("adaptive_dcb"),
                     "mesh.element_size=0.002", "time.end=0.011", "output.plots=false")


def _curve(out, load, gauge_name, direction):
    """(load along ``direction``, gauge) from results.h5, read here independently of the report."""
    with h5py.File(out / "results.h5", "r") as f:
        s = f["series"]
        names = [str(n) for n in s["reactions"].attrs["names"]]
        P = s["reactions"][:, names.index(load), :] @ np.asarray(direction, float)
        gnames = [str(n) for n in s["gauges"].attrs["names"]]
        return P, s["gauges"][:, gnames.index(gauge_name)]


def _first_crossing(x, y, x_at):
    k = int(np.flatnonzero(x >= x_at)[0])
    return y[k - 1] + (y[k] - y[k - 1]) * (x_at - x[k - 1]) / (x[k] - x[k - 1])


# ----------------------------------------------------------------------------- notched beam
def test_adaptive_beam_load_errors_are_those_of_its_load_curve(beam):
    out, summ, res = beam
    assert summ["status"] == "finished" and summ["mode"] == "adaptive"
    assert "error" not in res, res.get("error")
    assert res["kind"] == "notched_beam" and res["mode"] == "adaptive"
    P, dfl = _curve(out, "load", "deflection", (0.0, -1.0, 0.0))
    for key, d, ref in (("load_error_0365", 0.365e-3, 774.0), ("load_error_0607", 0.607e-3, 598.0)):
        assert math.isfinite(res[key])
        assert res[key] == pytest.approx(_first_crossing(dfl, P, d) / ref - 1.0, rel=1e-12, abs=1e-12)
    assert res["peak_load_N"] == pytest.approx(P.max(), rel=1e-12)
    # a coarse, fast run (measured +8.7 % / +0.6 %): within the coarse particle scenario's 15 %
    assert abs(res["load_error_0365"]) < 0.15 and abs(res["load_error_0607"]) < 0.15
    assert res["floor"]["tolerance"] == 0.05 and res["floor"]["met"] == all(
        abs(e["relative_error"]) <= 0.05 for e in res["reference_points"])


def test_adaptive_beam_has_the_particle_reports_keys_and_the_implicit_reference(beam):
    _, _, res = beam
    for key in ("reference_points", "published_reference", "deflection_at_peak_m", "kinetic_ratio_prepeak",
                "kinetic_ratio_at_points", "dissipated_over_GF_ligament", "dissipated_over_GF_ligament_off_hinge",
                "crack_started_at", "crack_length_final_m", "crack_on_ligament_fraction", "ligament_energy_share",
                "softening_front_m", "most_damaged_ligament_bond_height_m", "damage_decreases_up_the_ligament",
                "cmod_at_peak_m", "run_vs_cohesive_reference_0365", "run_vs_cohesive_reference_0607"):
        assert key in res, key
    assert "n_deleted" not in res and "deleted_energy_ratio" not in res
    assert res["law"] == "exponential_extrinsic" and res["G_F"] == 137.0 and res["f_t"] == 3.3e6
    cp = res["crack_path"]
    assert cp["group"] == "ligament" and cp["faces_on_path"] > 0 and cp["path_parameters_uniform"]
    assert cp["insertable_faces_on_path"] == cp["faces_on_path"] and cp["insertable_faces_off_path"] == 0
    ref = res["cohesive_reference"]
    assert ref["available"] and ref["softening"] == "exponential"
    assert res["run_vs_cohesive_reference_peak"] == pytest.approx(res["peak_load_N"] / ref["peak_load_N"] - 1.0)
    assert abs(res["run_vs_cohesive_reference_peak"]) < 0.2  # measured +11.8 % (fast loading)
    # the crack starts at the notch tip and runs up the ligament (insertion log)
    assert res["crack_log"] == "insertion log"
    assert res["crack_on_ligament_fraction"] == 1.0
    assert res["crack_start_distance_to_notch_tip_m"] < 0.0125
    assert 0.0 < res["crack_length_final_m"] <= 0.1


def test_adaptive_beam_face_energy_matches_the_ledger_and_the_log(beam):
    out, summ, res = beam
    with h5py.File(out / "results.h5", "r") as f:
        ledger = float(f["series/dissipated"][-1])
        n_log = len(f["insertions/time"])
    assert res["n_inserted"] == n_log == summ["adaptive"]["inserted_faces"] > 0
    assert res["face_state_from"] == "checkpoint"
    assert res["faces_dissipated_J"] == pytest.approx(ledger, rel=1e-9)
    assert res["cohesive_dissipated_J"] == pytest.approx(ledger, rel=1e-9)  # no pre-crack: every face counted
    assert res["cohesive_faces"] == n_log and res["cohesive_pairs"] == 3 * n_log
    # G_c x area bounds what the cohesive pairs can have dissipated; none separated in this run
    assert 0.0 < res["cohesive_dissipated_J"] <= res["G_c_x_cohesive_area_J"]
    assert res["G_c_x_cohesive_area_J"] == pytest.approx(137.0 * res["cohesive_area_m2"])
    assert res["n_separated_pairs"] == 0 and res["separated_energy_ratio"] is None
    assert res["ligament_energy_share"] == pytest.approx(1.0)


def test_adaptive_beam_figures_and_renders(beam):
    import matplotlib.image as mpimg

    out, _, res = beam
    assert "render_error" not in res and "render_crack_faces_error" not in res, res
    for name in ("load_deflection.png", "energies.png", "crack_length.png", "damage.png", "crack_faces.png"):
        assert name in res["figures"]
        data = (out / name).read_bytes()
        assert data[:8] == PNG_SIGNATURE and len(data) > 5000, name
    for name in ("damage.png", "crack_faces.png"):  # drawn, not blank: coloured pixels
        img = mpimg.imread(out / name)[..., :3]
        coloured = np.ptp(img, axis=2) > 0.2
        assert coloured.mean() > 0.001, name
    r = res["render"]
    assert r["render_from"] == "checkpoint"
    assert r["crack_faces_drawn"] == res["crack_path"]["faces_on_path"]
    assert r["crack_faces_with_law"] == res["n_inserted"]


def test_adaptive_beam_log_lines_and_report_again_from_the_folder(beam):
    out, _, res = beam
    lines = describe(res)
    assert len(lines) == 3
    assert "0.365 mm" in lines[0] and "implicit same-law reference" in lines[1]
    assert f"{res['n_inserted']} faces inserted" in lines[2]
    again = report(out, figures=False, merge_summary=False, with_reference=False)  # model rebuilt
    for key in ("load_error_0365", "load_error_0607", "peak_load_N", "cohesive_dissipated_J", "n_inserted",
                "softening_front_m", "crack_length_final_m"):
        assert again[key] == pytest.approx(res[key], rel=1e-12), key


def test_adaptive_fracture_summary_never_raises(tmp_path):
    from gdem_fracture.scenario import load_scenario

    sc = load_scenario(SCEN / "petersson_beam_adaptive_coarse.toml")
    summary = {"energy_ledger_J": {"external_work": 1.0}, "adaptive": {"inserted_faces": 1}}
    out = fracture_summary(tmp_path, sc, summary, log=lambda *_: None)  # no results.h5 there
    assert "error" in out["fracture"]


# ----------------------------------------------------------------------------- DCB
def test_adaptive_dcb_cbt_peak_and_separated_pairs_energy(dcb):
    out, summ, res = dcb
    assert summ["status"] == "finished"
    assert "error" not in res, res.get("error")
    assert res["kind"] == "dcb" and res["mode"] == "adaptive"
    P, op = _curve(out, "load_top", "opening", (0.0, 1.0, 0.0))
    B, h, a0, E, G = 0.003, 0.006, 0.03, 3.0e9, 300.0
    P_cbt = B * h**1.5 * math.sqrt(E * G / 12.0) / (a0 + 0.6389431042462724 * h)  # corrected beam theory
    assert res["cbt_peak_load_N"] == pytest.approx(P_cbt, rel=1e-9)
    assert res["peak_error"] == pytest.approx(P.max() / P_cbt - 1.0, rel=1e-9)
    for key in ("peak_error_smoothed", "propagation_points", "floor", "G_c_x_interface_J", "crack_started_at",
                "inserted_interface_fraction"):
        assert key in res, key
    assert "deleted_interface_fraction" not in res and "n_deleted" not in res
    assert res["crack_path"]["group"] == "interface"
    # the pre-crack is not a cohesive crack: its pairs are counted only where they restarted
    assert res["n_precracked"] == summ["adaptive"]["precracked_faces"] > 0
    with h5py.File(out / "results.h5", "r") as f:
        ledger = float(f["series/dissipated"][-1])
    assert res["faces_dissipated_over_ledger"] == pytest.approx(1.0, abs=1e-9)
    assert res["cohesive_dissipated_J"] == pytest.approx(ledger, rel=1e-9)
    # every separated node pair dissipated exactly G_c x its lumped area (the law holds G_c)
    assert res["n_separated_pairs"] > 0
    assert res["separated_energy_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert res["G_c_x_separated_area_J"] == pytest.approx(G * res["separated_area_m2"])
    assert res["separated_dissipated_J"] <= res["cohesive_dissipated_J"] <= res["G_c_x_cohesive_area_J"]
    # the cohesive tip (insertion log) runs ahead of the separated crack
    assert a0 < res["separated_crack_length_final_m"] <= res["crack_length_final_m"]
    assert len(describe(res)) == 2 and "separated" in describe(res)[1]
