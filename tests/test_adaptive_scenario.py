"""The adaptive mode from the user's side (issue 14): the scenario keys and their refusals, a run
from Python objects (docs/examples/adaptive_bar.py) against G_c x area, bitwise resume through
node splits, and the coarse Petersson beam in adaptive mode through the CLI."""
import importlib
import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BEAM = ROOT / "scenarios" / "petersson_beam_adaptive_coarse.toml"


@pytest.fixture(scope="module")
def example():
    sys.path.insert(0, str(ROOT / "docs" / "examples"))
    try:
        yield importlib.import_module("adaptive_bar")
    finally:
        sys.path.remove(str(ROOT / "docs" / "examples"))


def test_the_example_bar_separates_on_its_plane_and_dissipates_G_c_times_its_area(example, tmp_path):
    res = example.scene().run(out=tmp_path / "bar", progress=False)
    s = res.summary
    a = s["adaptive"]
    assert s["mode"] == "adaptive" and a["inserted_faces"] == 8 and a["node_splits"] == 9
    assert a["dofs_end"] == 3 * (99 + 9)
    assert res.series["dissipated"][-1] == pytest.approx(50.0 * 1e-4, rel=1e-6)
    assert s["energy_balance_error"] < 1e-3
    assert 0.0 < a["insertion_energy_J"] < 0.05 * 50.0 * 1e-4
    with h5py.File(tmp_path / "bar" / "results.h5") as f:
        assert f["insertions/face"].shape == (8,)
        np.testing.assert_allclose(f["insertions/z"][...], 0.025, atol=1e-12)
        assert f["system/cells"].shape == (240, 4) and f["system/reference"].shape == (960, 3)


def test_an_interrupted_adaptive_run_resumes_bitwise_through_its_splits(example, tmp_path):
    whole = example.scene(t_end=1.5e-4).run(out=tmp_path / "whole", progress=False)
    assert whole.summary["adaptive"]["inserted_faces"] == 8
    sim = example.scene(t_end=1.5e-4)
    part = sim.run(out=tmp_path / "part", progress=False, stop_after_outputs=40)  # after the insertions
    assert part.summary["status"] != "finished"
    done = example.scene(t_end=1.5e-4).run(out=tmp_path / "part", progress=False, resume=True)
    for name in ("time", "kinetic", "tet_strain", "bond", "dissipated", "external_work"):
        np.testing.assert_array_equal(done.series[name], whole.series[name], err_msg=name)
    assert done.summary["adaptive"] == whole.summary["adaptive"]


@pytest.mark.parametrize("sets, expect", [
    (["model.kind=particles"], "is extrinsic"),
    (["bond.law=linear_softening"], "is intrinsic .* bonded"),
    (["model.kind=continuum", "model.insertion_interval=2"], "insertion_interval applies"),
    (["model.insertion_interval=0"], "insertion_interval"),
    (["bond.penalty=1e9"], "too soft"),
])
def test_the_adaptive_keys_refuse_what_does_not_fit_in_one_line(sets, expect):
    with pytest.raises(InputError, match=expect) as e:
        load_scenario(BEAM, sets)
    assert "\n" not in e.value.one_line()


def test_a_failure_section_or_an_insertion_key_in_particle_mode_is_refused(tmp_path):
    text = BEAM.read_text()
    (tmp_path / "f.toml").write_text(text + '\n[failure]\ncriterion = "damage_reaches_one"\n')
    with pytest.raises(InputError, match=r"\[failure\] does not apply"):
        load_scenario(tmp_path / "f.toml")
    particle = (ROOT / "scenarios" / "petersson_beam_coarse.toml").read_text().replace(
        "[bond]\n", '[bond]\ninsertion = { group = "ligament" }\n', 1)
    (tmp_path / "p.toml").write_text(particle)
    with pytest.raises(InputError, match="insertion .* applies to"):
        load_scenario(tmp_path / "p.toml")


def test_the_coarse_petersson_beam_cracks_up_its_ligament_in_adaptive_mode(tmp_path):
    """Through the CLI, to 13 ms (0.3 mm of deflection): faces of the ligament are inserted from the
    notch tip up, the run keeps its ledger, and its fields open on the corner topology."""
    out = tmp_path / "beam"
    r = subprocess.run([sys.executable, "-m", "gdem_fracture", "run", str(BEAM), "--out", str(out),
                        "--set", "time.end=0.013", "--set", "output.plots=false"],
                       capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                                                            "HOME": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    a = s["adaptive"]
    assert a["inserted_faces"] >= 3 and a["node_splits"] >= 3 and a["candidate_faces"] >= 1
    assert s["energy_balance_error"] < 5e-3
    # the tets' step (8.1e-7 s) shortened by the faces' bound, beta^2 K in shear on both sides of
    # every face that may crack (stable_dt._bond_row_sums): 3.97e-7 s; the particle version: 4.6e-7 s
    assert 3.5e-7 < s["dt_stable"] < 8.1e-7
    with h5py.File(out / "results.h5") as f:
        y = f["insertions/y"][...]
        t = f["insertions/time"][...]
        assert np.all(np.diff(t) >= 0.0) and y[0] == y.min()  # the first face inserted is at the notch tip
        assert np.all(f["insertions/effective_traction"][...] >= f["insertions/strength"][...])
    assert (out / "fields.xdmf").exists()


INTERFACE = ROOT / "scenarios" / "petersson_beam_adaptive_interface.toml"


@pytest.mark.parametrize("edit, expect", [
    (('bonded = { group = "ligament" }', 'bonded = { group = "ligament" }\ninsertion = { group = "ligament" }'),
     "intrinsic, it is not inserted"),
    (('bonded = { group = "ligament" }', ''), "is intrinsic .* bonded"),
    (('law = "exponential_softening"', 'law = "exponential_softening"\n'), None),  # the file as it is: valid
])
def test_an_intrinsic_law_in_adaptive_mode_goes_on_its_bonded_faces_only(tmp_path, edit, expect):
    text = INTERFACE.read_text().replace(*edit)
    (tmp_path / "s.toml").write_text(text)
    if expect is None:
        assert load_scenario(tmp_path / "s.toml").bond.bonded is not None
        return
    with pytest.raises(InputError, match=expect) as e:
        load_scenario(tmp_path / "s.toml")
    assert "\n" not in e.value.one_line()


def test_bonded_faces_are_refused_in_particle_mode_and_with_an_extrinsic_law(tmp_path):
    particle = (ROOT / "scenarios" / "petersson_beam_coarse.toml").read_text().replace(
        "[bond]\n", '[bond]\nbonded = { group = "ligament" }\n', 1)
    (tmp_path / "p.toml").write_text(particle)
    with pytest.raises(InputError, match="bonded .* applies to"):
        load_scenario(tmp_path / "p.toml")
    extrinsic = BEAM.read_text().replace("[bond]\n", '[bond]\nbonded = { group = "ligament" }\n', 1)
    (tmp_path / "e.toml").write_text(extrinsic)
    with pytest.raises(InputError, match="bonded .* applies to"):
        load_scenario(tmp_path / "e.toml")


@pytest.mark.parametrize("extrinsic", [True, False], ids=["camacho_ortiz", "its_own_linear_elastic_law"])
def test_the_rod_in_adaptive_mode_with_no_face_at_its_strength_is_the_continuum(tmp_path, extrinsic):
    """The thesis rod (its pulse never reaches the extrinsic law's strength; or its own linear
    elastic law, which never fails: `--set model.kind=adaptive`) in adaptive mode, at the
    continuum's step (with the extrinsic law: the shorter step of its faces' bound, for both
    runs): every series equals the continuum run's to round-off (no face is inserted,
    the shared-node mesh is the continuum's)."""
    import dataclasses

    import gdem_fracture as gf

    rod = gf.Simulation.from_toml(ROOT / "scenarios" / "thesis_rod_longitudinal.toml",
                                  {"time.end": 1.0e-4, "output.plots": False, "output.field_interval": 5.0e-5})
    cont = rod.replace(model=dataclasses.replace(rod.scene.model, kind="continuum"))
    dt = cont.check()["dt"]
    law = gf.Bond("camacho_ortiz", {"sigma_c": 1.0e9, "G_c": 1.0e6, "beta": 1.0, "penalty": 1.0e13})
    if extrinsic:  # the step the faces' bound allows (both sides of every face that may crack), if shorter
        dt = min(dt, rod.replace(model=dataclasses.replace(rod.scene.model, kind="adaptive"), bond=law).check()["dt"])
    time = dataclasses.replace(rod.scene.time, dt=dt)
    a = cont.replace(time=time).run(out=tmp_path / "continuum", progress=False)
    if extrinsic:
        adaptive = rod.replace(model=dataclasses.replace(rod.scene.model, kind="adaptive"), bond=law, time=time)
    else:
        adaptive = gf.Simulation.from_toml(ROOT / "scenarios" / "thesis_rod_longitudinal.toml",
                                           {"time.end": 1.0e-4, "output.plots": False, "model.kind": "adaptive",
                                            "output.field_interval": 5.0e-5, "time.dt": dt})
        assert adaptive.build().system.never_fails
    b = adaptive.run(out=tmp_path / "adaptive", progress=False)
    assert b.summary["mode"] == "adaptive" and b.summary["adaptive"]["inserted_faces"] == 0
    assert b.summary["dt"] == a.summary["dt"] and b.summary["n_steps"] == a.summary["n_steps"]
    for name in ("kinetic", "tet_strain", "external_work"):
        x, y = a.series[name], b.series[name]
        assert np.abs(y - x).max() <= 1e-12 * np.abs(x).max(), name
    # the state itself: the displacements at the end, at every tet corner (the adaptive fields' layout)
    corners = rod.build().mesh.tets.T.reshape(-1)
    ua, ub = a.fields(-1).displacement[corners], b.fields(-1).displacement
    assert np.abs(ub - ua).max() <= 1e-12 * np.abs(ua).max()
    # the sections are read from the corners in adaptive mode, from the shared nodes in continuum
    # mode: the same values summed in another order (measured 1.7e-12 of the largest velocity)
    for name, x in a.sections.items():
        if np.issubdtype(np.asarray(x).dtype, np.floating) and name != "positions":
            np.testing.assert_allclose(b.sections[name], x, rtol=0, atol=1e-11 * np.abs(x).max(), err_msg=name)
