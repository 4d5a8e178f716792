"""The public Python API (gdem_fracture.api) and the runnable examples of docs/examples/.

Each example is imported and run here; the numbers checked are the ones the CLI reports for
the same scene (errors against the analytic rod, the energy ledger, G_c x area)."""
import importlib
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "docs" / "examples"
ROD = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"


@pytest.fixture(scope="module")
def examples():
    sys.path.insert(0, str(EXAMPLES))
    try:
        yield {name: importlib.import_module(name) for name in ("thesis_rod", "notched_bar", "user_law",
                                                               "stiffness_loop")}
    finally:
        sys.path.remove(str(EXAMPLES))


def _series(res):
    return {**res.series, **{f"sections/{k}": v for k, v in res.sections.items() if k != "axis"}}


def test_a_scene_from_python_objects_equals_the_same_scene_from_toml_bitwise(examples, tmp_path):
    t_end = 6.0e-5
    py = examples["thesis_rod"].scene(t_end=t_end).run(out=tmp_path / "py", progress=False)
    toml = gf.Simulation.from_toml(ROD, {"time.end": t_end, "output.plots": False, "output.field_interval": 0.0}) \
        .run(out=tmp_path / "toml", progress=False)
    a, b = _series(py), _series(toml)
    assert set(a) == set(b) and len(a["time"]) == 61
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert py.summary["dt"] == toml.summary["dt"] and py.summary["n_bonds"] == toml.summary["n_bonds"]


def test_from_toml_with_an_override_meets_the_cli_reference(tmp_path):
    res = gf.Simulation.from_toml(ROD, ["bond.stiffness.multiple_of_E=1000", "output.plots=false"]) \
        .run(out=tmp_path, progress=False)
    e = res.errors
    # the analytic semi-infinite rod, as `gdem run` reports it (tests/test_thesis_longitudinal.py)
    assert abs(e["arrival_time_rel"]) < 0.01 and abs(e["peak_velocity_rel"]) < 0.02 and e["l2_velocity_rel"] < 0.05
    assert res.summary["stable_step"]["dt_stable"] < 1.9e-8 / 3  # K 10x stiffer: the step ~sqrt(10) shorter
    again = gf.Results.open(tmp_path)
    np.testing.assert_array_equal(again.series["kinetic"], res.series["kinetic"])
    assert again.status == "finished" and again.n_fields == 20
    snap = again.fields(-1)
    assert snap.displacement.shape == (res.summary["n_nodes"], 3) and snap.time == pytest.approx(4e-4)
    copy = res.to_hdf5(tmp_path / "copy.h5")
    with h5py.File(copy, "r") as f:
        np.testing.assert_array_equal(f["series/time"][()], res.series["time"])


def test_thesis_rod_example_meets_the_thesis_floors(examples, tmp_path):
    e = examples["thesis_rod"].main(out=tmp_path).errors
    assert abs(e["arrival_time_rel"]) < 0.01 and abs(e["peak_velocity_rel"]) < 0.02 and e["l2_velocity_rel"] < 0.05


def test_notched_bar_example_breaks_and_dissipates_gc_times_the_ligament(examples, tmp_path):
    res = examples["notched_bar"].main(out=tmp_path)
    s = res.summary
    ligament = 0.005 * 0.01  # the half section left by the notch, m^2
    assert s["n_bonds_deleted"] == 4  # the ligament's two squares, two triangles each
    dissipated = res.series["dissipated"][-1]
    # G_c x area, plus the little that damaged-but-unbroken bonds beside the ligament dissipate
    assert 1.0 <= dissipated / (50.0 * ligament) < 1.08
    assert s["energy_balance_error"] < 1e-3
    z = res.deletions["z"]
    # one flat crack at a face of the notch (its re-entrant corner), logged with its position
    assert np.ptp(z) < 1e-9 and 0.045 - 1e-9 <= z[0] <= 0.055 + 1e-9
    # prescribed ends: the gauge is their distance change, 2 x the ramped 0.1 m/s integrated
    t, ramp = res.series["time"], 2e-5
    expected = 2 * 0.1 * (t[-1] - ramp / 2)
    assert res.gauge("elongation")[-1] == pytest.approx(expected, rel=1e-6)


def test_user_law_object_matches_the_builtin_law_and_changes_what_it_should(examples):
    builtin, same, soft, diff = examples["user_law"].main(t_end=2.0e-4)
    assert diff < 1e-9
    assert soft.errors["arrival_time_s"] > builtin.errors["arrival_time_s"]
    for r in (builtin, same, soft):
        assert r.summary["energy_balance_error"] < 1e-6


def test_stiffness_loop_example_error_falls_with_stiffness_and_costs_steps(examples):
    rows = examples["stiffness_loop"].main(multiples=(10.0, 100.0), t_end=4.0e-4, n_tets=1931)
    (_, k10), (_, k100), (_, fem) = rows
    assert k10.errors["l2_velocity_rel"] > k100.errors["l2_velocity_rel"] > fem.errors["l2_velocity_rel"]
    assert k10.summary["n_steps"] < k100.summary["n_steps"] and fem.summary["n_steps"] < k10.summary["n_steps"]


def test_meshes_from_arrays_and_meshio_give_the_same_run(examples, tmp_path):
    import meshio

    points, tets = examples["notched_bar"].bar_arrays()
    sim = examples["notched_bar"].scene(t_end=2e-5)
    via_meshio = gf.Simulation.from_scene(sim.scene, meshio.Mesh(points, [("tetra", tets)]))
    a = sim.run(out=tmp_path / "a", progress=False)
    b = via_meshio.run(out=tmp_path / "b", progress=False)
    np.testing.assert_array_equal(a.series["kinetic"], b.series["kinetic"])


@pytest.mark.parametrize("build, message", [
    (lambda: gf.Simulation(gf.rod(n_tets=200), gf.Material(2789.0, 72.8e9, 0.33), time=gf.Time(end=1e-5),
                           bond=gf.Bond("linear_elastik", {"stiffness": 1e15})), "unknown bond law"),
    (lambda: gf.Simulation(gf.rod(n_tets=200), gf.Material(2789.0, -1.0, 0.33), time=gf.Time(end=1e-5)),
     "young_modulus must be a positive number"),
    (lambda: gf.Simulation(gf.rod(n_tets=200), gf.Material(2789.0, 72.8e9, 0.33), time=gf.Time(end=1e-5),
                           bond=gf.Bond("linear_elastic", {"stifness": 1e15})), "has no parameter 'stifness'"),
    (lambda: gf.Simulation(([[0, 0, 0]], [[0, 1, 2]]), gf.Material(2789.0, 72.8e9, 0.33), time=gf.Time(end=1e-5)),
     "needs shapes (n, 3) and (m, 4)"),
])
def test_bad_python_input_is_one_input_error(build, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        build()
    assert "\n" not in info.value.one_line() and "Fix:" in info.value.one_line()


def test_import_gdem_fracture_is_cheap_and_lists_the_api():
    code = ("import sys, gdem_fracture as gf; assert 'numba' not in sys.modules and 'h5py' not in sys.modules; "
            "assert 'Simulation' in dir(gf); gf.Simulation; assert 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


class KineticFromVelocities(gf.SeriesRecorder):
    """A recorder written as a user would: the kinetic energy from the nodal velocities and masses."""

    name, units = "kinetic_check", "J"

    def prepare(self, system):
        self.mass = system.mass
        return ()

    def sample(self, integ):
        v = integ.state.v
        return np.array(0.5 * float(np.sum(self.mass * np.sum(v * v, axis=0))))


def test_a_new_recorder_is_one_class_and_its_series_lands_in_the_results(examples, tmp_path):
    sim = examples["thesis_rod"].scene(t_end=3e-5)
    sim.recorders = [KineticFromVelocities()]
    res = sim.run(out=tmp_path, progress=False)
    np.testing.assert_allclose(res.series["kinetic_check"], res.series["kinetic"], rtol=1e-12, atol=1e-300)
    with h5py.File(tmp_path / "results.h5", "r") as f:
        assert f["series/kinetic_check"].attrs["units"] == "J"
    sim.recorders = [KineticFromVelocities(), KineticFromVelocities()]
    with pytest.raises(InputError, match="already taken"):
        sim.run(out=tmp_path / "again", progress=False)


def test_bond_regions_from_python_change_where_bonds_break(examples, tmp_path):
    base = examples["notched_bar"].scene()
    law = dict(stiffness=100 * 72.8e9 / 0.005, strength_normal=20e6, strength_shear=20e6, G_Ic=50.0, G_IIc=50.0,
               bk_eta=2.0)
    everywhere = gf.Box((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    tough = base.replace(bond=gf.Bond("bilinear", law, regions=(gf.BondRegion(everywhere, {
        "G_Ic": 1e5, "G_IIc": 1e5}),)))  # 2000 x tougher: the bonds soften but none separates
    assert base.run(out=tmp_path / "a", progress=False).summary["n_bonds_deleted"] == 4
    assert tough.run(out=tmp_path / "b", progress=False).summary["n_bonds_deleted"] == 0
    with pytest.raises(InputError, match="regions.0"):
        gf.Bond("bilinear", law, regions=(gf.BondRegion(everywhere, {"strength_normal": -1.0}),)).specs(
            base.scene.material)
