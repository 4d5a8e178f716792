"""The coarse fracture scenarios end to end, run as a user runs them: ``gdem run SCENARIO``.

Each ``scenarios/*_coarse.toml`` carries its crack path as a scenario key (``[[bond.regions]]``:
the bonds off the ligament / interface 4 x stronger), and the plain run writes its fracture
report itself (the ``fracture`` block of summary.json, fracture_report.json, the figures). The
asserted numbers are what a coarse, fast run honestly gives (see the scenario headers and
docs/fracture-benchmarks.md):

* both: the ledger closes (< 1 %), every deleted bond dissipated G_c x its area (< 1 %), the
  crack starts at the notch / pre-crack tip and stays on its path, added mass and damping work
  are small;
* Petersson coarse: the softening zone starts at the notch tip and runs up the ligament, all
  dissipation on the ligament; peak load within 15 % of the implicit computation of the same
  cohesive model and load at 0.365 mm within 15 % of 774 N. Not met here: the kinetic/internal
  ratio < 5 % and the 5 % floors at 0.365 / 0.607 mm (fast loading: measured +7.1 % / +2.4 %;
  the full scenario's loading is ~5 x slower, see docs/fracture-benchmarks.md);
* DCB coarse: peak (averaged over 0.1 mm of opening) within 15 % of corrected beam theory (the
  raw maximum, within 30 %, includes the first dynamic overshoot), the crack grows by > 8 mm,
  the load on the branch is within 25 % of beam theory on average and its power-law exponent
  within 25 % of -1/2. The 3 % peak and 5 % exponent floors are met by the full scenario only;
* a notched beam of another size (half Petersson's span and depth): no published points, the
  implicit reference computed for ITS geometry, the run's peak within 15 % of it.

The plain runs are bitwise the runs of the former ``fracture_report --crack-path`` monkey-patch
(checked once on both coarse scenarios: every dataset of results.h5 identical).
"""
import json
import math
from pathlib import Path

import numba
import pytest

from gdem_fracture.cli import main as gdem

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"


@pytest.fixture(scope="module")
def one_thread():
    """One numba thread: a shared 2-core machine makes parallel regions wait for descheduled
    threads (measured 15 x slower per step under load); one thread is the predictable choice."""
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
    return summ, summ["fracture"]


@pytest.fixture(scope="module")
def petersson(tmp_path_factory, one_thread):
    out = tmp_path_factory.mktemp("petersson_coarse")
    return (out, *_gdem_run(SCEN / "petersson_beam_coarse.toml", out))


@pytest.fixture(scope="module")
def dcb(tmp_path_factory, one_thread):
    out = tmp_path_factory.mktemp("dcb_coarse")
    return (out, *_gdem_run(SCEN / "dcb_mode1_coarse.toml", out))


# ----------------------------------------------------------------------------- Petersson
def test_petersson_coarse_runs_and_writes_its_fracture_block(petersson):
    out, summ, res = petersson
    assert summ["status"] == "finished"
    assert "error" not in res, res.get("error")
    assert res["energy_balance_error"] < 0.01
    # the crack path is the scenario's [[bond.regions]]: every bond off the ligament is stronger
    cp = res["crack_path"]
    assert cp["group"] == "ligament" and cp["bonds_on_path"] > 0 and cp["path_parameters_uniform"]
    assert cp["bonds_with_other_parameters"] == summ["n_bonds"] - cp["bonds_on_path"]
    assert (res["G_F"], res["f_t"]) == (137.0, 3.3e6)  # the law on the ligament, not the bulk's
    # the same numbers beside it, and the figures ([output] plots = true)
    assert json.loads((out / "fracture_report.json").read_text())["peak_load_N"] == pytest.approx(res["peak_load_N"])
    for f in ("load_deflection.png", "load_cmod.png", "crack_length.png", "energies.png"):
        assert (out / f).stat().st_size > 5000, f
    assert (out / "damage.png").exists() or "render_error" in res


def test_petersson_coarse_crack_starts_at_the_notch_tip_and_runs_up_the_ligament(petersson):
    out, _, res = petersson
    # at 0.65 mm no bond is separated yet (final opening w_c = 0.29 mm): the crack is the
    # softening zone, read from the bonds' dissipated energy at the last checkpoint
    assert res["most_damaged_ligament_bond_height_m"] < 0.0125  # the first bond above the notch tip
    assert res["damage_decreases_up_the_ligament"]
    prof = json.loads((out / "fracture_report.json").read_text())["ligament_profile"]["dissipated_fraction"]
    assert prof[0] > 0.5  # the notch-tip bond has spent more than half of G_F
    assert 0.03 < res["softening_front_m"] < 0.1  # softening has run 30+ mm up the 100 mm ligament
    assert res["ligament_energy_share"] > 0.99  # all of the dissipation is on the ligament


def test_petersson_coarse_energy_is_on_the_ligament(petersson):
    _, _, res = petersson
    # dissipated so far is a part of G_F x ligament area (the crack is not through at 0.65 mm)
    assert 0.2 < res["dissipated_over_GF_ligament"] < 0.6
    if res["n_deleted"]:
        assert res["deleted_energy_ratio"] == pytest.approx(1.0, abs=0.01)


def test_petersson_coarse_loads(petersson):
    _, _, res = petersson
    assert res["published_reference"]["available"]  # Petersson's own beam
    ref = res["cohesive_reference"]
    assert ref["available"] and ref["geometry"]["span"] == 2.0 and ref["law_parameters"]["G_F"] == 137.0
    # fast loading (~1 flexural period to 0.365 mm): inertia and the coarse band add ~5-10 %
    assert abs(res["run_vs_cohesive_reference_peak"]) < 0.15, (res["peak_load_N"], ref["peak_load_N"])
    assert abs(res["load_error_0365"]) < 0.15, res["reference_points"]
    assert math.isfinite(res["load_error_0607"])  # reported; the floor needs the full run
    assert res["floor"]["tolerance"] == 0.05 and isinstance(res["floor"]["met"], bool)
    # quasi-static bookkeeping reported: added mass and damping work small, kinetic ratio known
    assert res["added_mass_fraction"] < 0.10
    assert res["damping_work_over_external"] < 0.08
    assert math.isfinite(res["kinetic_ratio_prepeak"])


def test_a_notched_beam_of_another_size_gets_its_own_reference(tmp_path, one_thread):
    """Half Petersson's span, depth and notch: no published points (the report says so), the
    implicit reference computed for this beam, not Petersson's."""
    out = tmp_path / "small"
    summ, res = _gdem_run(SCEN / "petersson_beam_coarse.toml", out,
                          "mesh.span=1.0", "mesh.depth=0.1", "mesh.notch_depth=0.05", "mesh.element_size=0.025",
                          "mesh.band_size=0.00625", "mesh.band_width=0.025", "time.end=0.01125",
                          "loads.0.time_function.duration=0.004", "output.plots=false",
                          "output.field_interval=0.001125")
    pub = res["published_reference"]
    assert not pub["available"] and "no published reference for this geometry" in pub["reason"]
    assert res["reference_points"] == [] and "load_error_0365" not in res and "floor" not in res
    ref = res["cohesive_reference"]
    assert ref["available"]
    assert (ref["geometry"]["span"], ref["geometry"]["depth"], ref["geometry"]["notch_depth"]) == (1.0, 0.1, 0.05)
    assert ref["peak_load_N"] < 0.7 * 781.0  # a smaller beam carries less than Petersson's
    assert abs(res["run_vs_cohesive_reference_peak"]) < 0.15, (res["peak_load_N"], ref["peak_load_N"])
    assert not (out / "load_deflection.png").exists()  # plots = false: numbers only


# ----------------------------------------------------------------------------- DCB
def test_dcb_coarse_runs_and_closes_the_ledger(dcb):
    out, summ, res = dcb
    assert summ["status"] == "finished"
    assert "error" not in res, res.get("error")
    assert res["energy_balance_error"] < 0.01
    assert summ["n_bonds_unbonded"] > 0  # the pre-crack
    assert res["crack_path"]["group"] == "interface" and res["crack_path"]["bonds_with_other_parameters"] > 0
    assert res["G_c"] == 300.0  # the interface's, not the arms'
    for f in ("load_deflection.png", "crack_length.png", "energies.png"):
        assert (out / f).stat().st_size > 5000, f


def test_dcb_coarse_crack_runs_along_the_interface(dcb):
    _, _, res = dcb
    assert res["deleted_interface_fraction"] == 1.0
    x0, _ = res["crack_started_at"]
    assert 0.03 <= x0 <= 0.03 + 0.004  # first bond ahead of the pre-crack tip
    assert res["crack_length_final_m"] > 0.038
    assert res["deleted_energy_ratio"] == pytest.approx(1.0, abs=0.01)


def test_dcb_coarse_peak_and_branch_near_beam_theory(dcb):
    _, _, res = dcb
    assert abs(res["peak_error"]) < 0.30, res["peak_load_N"]  # raw maximum: the first dynamic overshoot
    assert abs(res["peak_error_smoothed"]) < 0.15, res["peak_load_smoothed_N"]  # over 0.1 mm of opening
    assert res["propagation_points"] >= 5
    assert res["propagation_load_error_mean"] < 0.25
    assert res["propagation_exponent_error"] < 0.25, res["propagation_exponent"]
    assert res["damping_work_over_external"] < 0.05
    assert res["floor"]["peak_tolerance"] == 0.03 and not res["floor"]["met"]  # coarse: the full run meets it
