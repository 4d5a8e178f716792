"""The same run on 1 and 2 MPI ranks (gdem_fracture.parallel): u and v bitwise equal at every
recorded step (particles, fused and staged step, with and without deletions across the cut, and
the fused ranks bitwise the one-process fused run; continuum, co-rotated and small strain;
adaptive, cracks inserted and vertices split on both sides of the cut, against the one-process
run, and resumed bitwise after a kill), energies to round-off, each deletion logged once; `mpiexec -n 2 gdem run` writes
one result, its sections, gauges and reactions bitwise a one-process run's from only the nodes the
recorders read (a user recorder that does not say: the whole state); a rank that dies takes the
run down (no hang).

Needs the optional extra (`pip install -e '.[mpi]'`: mpi4py, mpich, pymetis); skipped without."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mpi4py")
pytest.importorskip("pymetis")

ROOT = Path(__file__).resolve().parents[1]
ROD = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"
CASE = ROOT / "tests" / "mpi_cases" / "rank_compare.py"
_venv_mpiexec = Path(sys.executable).parent / "mpiexec"
MPIEXEC = str(_venv_mpiexec) if _venv_mpiexec.exists() else shutil.which("mpiexec")
pytestmark = pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec (pip install -e '.[mpi]')")
ENV = dict(os.environ, NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")


def _mpi(n: int, *args, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([MPIEXEC, "-n", str(n), *args], capture_output=True, text=True, env=ENV,
                          timeout=timeout, cwd=ROOT)


def _ranks(tmp_path, n: int, scenario, *extra) -> dict:
    out = tmp_path / f"ranks{n}.npz"
    p = _mpi(n, sys.executable, str(CASE), str(scenario), str(out), *extra)
    assert p.returncode == 0, p.stderr[-3000:]
    data = dict(np.load(out))
    for name in ("u", "v"):  # the output steps' arrays, in order
        data[name] = [data.pop(f"{name}_{k}") for k in range(int(data["n_out"]))]
    return data


def _compare(tmp_path, scenario, *extra) -> tuple[dict, dict]:
    one, two = _ranks(tmp_path, 1, scenario, *extra), _ranks(tmp_path, 2, scenario, *extra)
    assert len(one["u"]) >= 5 and one["steps"] == two["steps"]
    assert max(np.abs(v).max() for v in one["v"]) > 0.0  # something moved
    for k in range(len(one["u"])):  # every recorded step
        assert np.array_equal(one["u"][k], two["u"][k]), f"u differs at output {k}"
        assert np.array_equal(one["v"][k], two["v"][k]), f"v differs at output {k}"
    e1, e2 = one["energies"], two["energies"]
    scale = np.abs(e1[:, :5]).max()
    assert np.abs(e2[:, :5] - e1[:, :5]).max() <= 1e-12 * scale  # sums in another order: round-off
    assert two["halo"].min() > 0  # the two ranks did exchange
    return one, two


ROD_SHORT = ("time.end=8e-5", "time.output_interval=4e-6")


@pytest.mark.parametrize("step", ["fused", "staged"])
def test_particle_rod_on_two_ranks_is_bitwise_one_rank(tmp_path, step):
    """The default rod, cut 5 cm from its loaded end so the pulse crosses the cut early; the
    fused step (split around the halo) and the staged one."""
    one, two = _compare(tmp_path, ROD, "--slab=z:0.45", *ROD_SHORT, *(["--staged"] if step == "staged" else []))
    assert bool(one["fused"]) == bool(two["fused"]) == (step == "fused")


def test_fused_ranks_are_bitwise_the_one_process_fused_run(tmp_path):
    """Each tet's fused sweep does the same float operations on a rank as in one process (its
    partners' nodes are the ghosts, received before the sweep reads them): u and v bitwise the
    serial fused run's at every recorded step, on METIS parts."""
    import gdem_fracture as gf
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step

    two = _ranks(tmp_path, 2, ROD, *ROD_SHORT)
    assert bool(two["fused"]) and two["halo"].min() > 0
    scene = gf.Simulation.from_toml(ROD, list(ROD_SHORT)).scene
    system = build_model(scene).system
    tractions, velocities = resolve_loads(system, scene.loads)
    integ = ExplicitIntegrator(system, tractions, velocities, choose_time_step(scene, system)[0])
    assert integ._fused is not None
    for k in range(len(two["u"])):
        integ.advance_to((k + 1) * scene.time.output_interval)
        assert np.array_equal(integ.state.u, two["u"][k]), f"u differs at output {k}"
        assert np.array_equal(integ.state.v, two["v"][k]), f"v differs at output {k}"
    assert integ.state.step == two["steps"] and np.abs(integ.state.v).max() > 0.0


def _breaking_rod(tmp_path) -> Path:
    """The rod with a softening bond law (a random strength field) pulled by the pulse: bonds
    break near the loaded end, across the cut."""
    text = ROD.read_text()
    law = 'law = "linear_elastic"\nstiffness = { multiple_of_E = 100.0, per_length = 1.0e-3 }'
    assert law in text
    text = text.replace(law, (
        'law = "bilinear"\nstiffness = { multiple_of_E = 100.0, per_length = 1.0e-3 }\n'
        'strength_normal = { distribution = "normal", mean = 3.0e5, std = 5.0e4, seed = 3 }\n'
        'strength_shear = 3.0e5\nG_Ic = 1.0\nG_IIc = 1.0\nbk_eta = 2.0\n\n'
        '[failure]\ncriterion = "damage_reaches_one"'), 1)
    text = text.replace("direction = [0.0, 0.0, -1.0]", "direction = [0.0, 0.0, 1.0]", 1)
    path = tmp_path / "breaking_rod.toml"
    path.write_text(text)
    return path


def test_bonds_deleted_across_the_cut_are_deleted_on_both_ranks_and_logged_once(tmp_path):
    import gdem_fracture as gf

    path = _breaking_rod(tmp_path)
    one, two = _compare(tmp_path, path, "--slab=z:0.4975", "time.end=7e-5", "time.output_interval=2e-6")
    d1, d2 = one["deletions"], two["deletions"]
    assert d1.shape[0] >= 5
    np.testing.assert_array_equal(d2, d1)  # the same bonds at the same times, each once
    mesh = gf.Simulation.from_toml(path).build().mesh
    rank = mesh.points[mesh.tets].mean(axis=1)[:, 2] > 0.4975
    crossing = rank[d1[:, 5].astype(int)] != rank[d1[:, 6].astype(int)]
    assert crossing.sum() >= 3  # bonds between the ranks broke (measured: 9 of 13)


@pytest.mark.parametrize("kinematics", ["corotational", "small_strain"])
def test_continuum_rod_on_two_metis_ranks_is_bitwise_one_rank(tmp_path, kinematics):
    """Shared nodes: each rank holds every tet around the nodes it owns (METIS parts)."""
    _compare(tmp_path, ROD, "model.kind=continuum", f"model.kinematics={kinematics}", "time.end=2.5e-4",
             "time.output_interval=1e-5")


def _bimaterial_rod(tmp_path) -> Path:
    """The rod with its part z < 0.42 m a body four times stiffer (its wave twice as fast): the
    pulse meets the interface and the cut between the ranks within the run."""
    text = ROD.read_text() + (
        '\n[[bodies]]\nname = "stiff"\ntets = { box = { min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 0.42] } }\n'
        'density = 2789.0\nyoung_modulus = 291.2e9\npoisson_ratio = 0.33\n')
    path = tmp_path / "bimaterial_rod.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", ["particles", "continuum"])
def test_bodies_of_two_materials_on_two_ranks_are_bitwise_one_rank(tmp_path, kind):
    """[[bodies]] on ranks: each rank's system takes its tets' part of the scene's material field
    (materials.TetMaterials.take) and evaluates them as the whole scene does (the two passes of a
    scene with several materials; the staged step, as in one process); METIS parts."""
    import gdem_fracture as gf
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step

    path = _bimaterial_rod(tmp_path)
    sets = (f"model.kind={kind}", "time.end=8e-5", "time.output_interval=4e-6")
    two = _ranks(tmp_path, 2, path, *sets)
    assert not bool(two["fused"]) and two["halo"].min() > 0
    # against the one-process run (not a one-rank run: both would share the pieces' materials)
    scene = gf.Simulation.from_toml(path, list(sets)).scene
    system = build_model(scene).system
    assert not system.tet_material.uniform
    tractions, velocities = resolve_loads(system, scene.loads)
    integ = ExplicitIntegrator(system, tractions, velocities, choose_time_step(scene, system)[0])
    for k in range(len(two["u"])):
        integ.advance_to((k + 1) * scene.time.output_interval)
        assert np.array_equal(integ.state.u, two["u"][k]), f"u differs at output {k}"
        assert np.array_equal(integ.state.v, two["v"][k]), f"v differs at output {k}"
    assert integ.state.step == two["steps"]
    stiff = system.reference[2] < 0.42
    assert np.abs(integ.state.v[:, stiff]).max() > 0.0  # the pulse went into the stiff body


PLATE = ROOT / "scenarios" / "notched_plate_tension_adaptive.toml"
# the notched plate, coarse (3318 tets) and pulled ten times faster: the first faces reach their
# strength at 7e-5 s, 202 are inserted by 2e-4 s (4 cracks), the node count grows by a sixth
PLATE_FAST = ("mesh.element_size=0.003", "output.plots=false", "loads.0.time_function.value=1.0",
              "loads.1.time_function.value=1.0", "time.end=2e-4", "time.output_interval=1e-5")


def _one_process(scene):
    """The one-process run of ``scene`` (mass scaling and step as ``gdem run`` takes them)."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step
    from gdem_fracture.stable_dt import mass_scaling

    system = build_model(scene).system
    tractions, velocities = resolve_loads(system, scene.loads)
    if scene.time.mass_scaling_dt:
        mass_scaling(system, scene.time.mass_scaling_dt, scene.time.safety_factor)
    m = scene.model
    return system, ExplicitIntegrator(system, tractions, velocities, choose_time_step(scene, system)[0],
                                      damping=m.damping, local_damping=m.local_damping,
                                      kinetic_damping=m.kinetic_damping)


def test_adaptive_cracks_on_two_ranks_are_bitwise_one_process(tmp_path):
    """The adaptive mode on 2 METIS ranks: faces inserted and vertices split on both sides of the
    cut, every rank rebuilding its piece after each split; u and v bitwise the one-process run's
    at every recorded step (the node count growing alike), the same insertions in the same order,
    energies to round-off."""
    import gdem_fracture as gf

    two = _ranks(tmp_path, 2, PLATE, *PLATE_FAST)
    assert two["halo"].min() > 0
    scene = gf.Simulation.from_toml(PLATE, list(PLATE_FAST)).scene
    system, integ = _one_process(scene)
    n0 = system.n_nodes
    for k in range(len(two["u"])):
        integ.advance_to((k + 1) * scene.time.output_interval)
        assert integ.state.u.shape == two["u"][k].shape, f"node count differs at output {k}"
        assert np.array_equal(integ.state.u, two["u"][k]), f"u differs at output {k}"
        assert np.array_equal(integ.state.v, two["v"][k]), f"v differs at output {k}"
        led, e2 = integ.measure(), two["energies"][k]
        e1 = [led.kinetic, led.tet_strain, led.bond, led.dissipated, led.external_work, led.residual, led.inserted,
              led.damping]
        assert np.allclose(e2, e1, rtol=0, atol=1e-12 * max(map(abs, e1))), f"energies differ at output {k}"
    assert integ.state.step == two["steps"] and system.n_nodes > 1.1 * n0
    ins = np.array(system.insertions, dtype=float)
    np.testing.assert_array_equal(two["insertions"], ins)  # the same faces, times, tractions, in order
    parts = two["parts"]
    across = parts[ins[:, 5].astype(int)] != parts[ins[:, 6].astype(int)]
    assert ins.shape[0] >= 100 and across.sum() >= 1, (ins.shape, across.sum())


def test_gdem_run_under_mpiexec_writes_one_result(tmp_path):
    """`mpiexec -n 2 gdem run`: one output folder (rank 0), the serial files; its series equal a
    one-process run's (there the fused step: the same steps to round-off)."""
    import gdem_fracture as gf

    gdem = str(Path(sys.executable).parent / "gdem")
    args = ["--set", "time.end=6e-5", "--set", "output.plots=false", "--set", "output.field_interval=3e-5",
            "--no-progress"]
    p = _mpi(2, gdem, "run", str(ROD), "--out", str(tmp_path / "two"), *args)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "2 ranks" in p.stdout and p.stdout.count("finished:") == 1  # rank 0 reports, once
    s = subprocess.run([gdem, "run", str(ROD), "--out", str(tmp_path / "one"), *args], capture_output=True,
                       text=True, env=ENV, timeout=600, cwd=ROOT)
    assert s.returncode == 0, s.stderr[-3000:]
    two, one = gf.Results.open(tmp_path / "two"), gf.Results.open(tmp_path / "one")
    summary = json.loads((tmp_path / "two" / "summary.json").read_text())
    assert summary["ranks"] == 2 and len(summary["halo_bytes_per_step"]) == 2 and summary["status"] == "finished"
    for name in ("kinetic", "tet_strain", "bond", "external_work"):
        x, y = one.series[name], two.series[name]
        assert np.abs(y - x).max() <= 1e-9 * np.abs(x).max(), name
    assert (tmp_path / "two" / "fields.xdmf").exists()
    np.testing.assert_allclose(two.fields(-1).displacement, one.fields(-1).displacement, rtol=0,
                               atol=1e-9 * np.abs(one.fields(-1).displacement).max())


@pytest.mark.parametrize("scene,damping", [("rod", "model.local_damping=0.3"), ("rod", "model.kinetic_damping=true"),
                                           ("plate", "model.local_damping=0.3"),
                                           ("plate", "model.kinetic_damping=true")])
def test_local_and_kinetic_damping_on_two_ranks_are_bitwise_one_process(tmp_path, scene, damping):
    """Local damping on each rank's own dofs (its ghosts masked out), kinetic damping resetting
    on the whole run's kinetic energy (summed over the ranks each step): u and v bitwise the
    one-process run's at every recorded step, the damping work to round-off (METIS parts); the
    particle rod, and the adaptive plate whose splits hand the ghosts their owners' velocities."""
    import gdem_fracture as gf

    path, sets = (ROD, (damping, *ROD_SHORT)) if scene == "rod" else (PLATE, (damping, *PLATE_FAST))
    two = _ranks(tmp_path, 2, path, *sets)
    assert not bool(two["fused"]) and two["halo"].min() > 0
    sc = gf.Simulation.from_toml(path, list(sets)).scene
    system, integ = _one_process(sc)
    assert integ._damper is not None
    for k in range(len(two["u"])):
        integ.advance_to((k + 1) * sc.time.output_interval)
        assert np.array_equal(integ.state.u, two["u"][k]), f"u differs at output {k}"
        assert np.array_equal(integ.state.v, two["v"][k]), f"v differs at output {k}"
        led = integ.measure()
        assert abs(two["energies"][k][7] - led.damping) <= 1e-12 * max(led.kinetic, led.tet_strain, 1e-300)
    assert integ.ledger.damping > 0.0  # it did damp (local: work against the motion; kinetic: resets)
    if "kinetic" in damping:
        assert integ._damper.resets >= 1


def test_a_killed_two_rank_run_with_local_damping_resumes_bitwise(tmp_path):
    """The last step's local damping forces (the trapezoidal rule of their work) are in each rank's
    checkpoint part: killed and resumed, the run equals the uninterrupted one bit for bit."""
    import gdem_fracture as gf

    opts = [str(ROD), "--no-progress", "--set", "model.local_damping=0.3", "--set", "output.plots=false",
            "--set", "output.field_interval=2e-5", "--set", "output.checkpoint_interval=1e-6",
            "--set", "time.end=1.2e-4", "--set", "time.output_interval=2e-6"]
    whole = subprocess.run(_gdem_mpi(2, "run", *opts, "--out", str(tmp_path / "whole")), capture_output=True,
                           text=True, env=ENV, timeout=600, cwd=ROOT)
    assert whole.returncode == 0, whole.stderr[-3000:]
    _kill_and_resume(opts, tmp_path / "killed", 4e-5, poll=0.02)
    a, b = gf.Results.open(tmp_path / "whole"), gf.Results.open(tmp_path / "killed")
    _same_run(a, b)
    np.testing.assert_array_equal(b.series["damping"], a.series["damping"])
    assert b.summary["resumed"] and a.series["damping"][-1] > 0.0


def _run_one_and_two(tmp_path, scenario, args) -> tuple:
    """`gdem run scenario *args` in one process (tmp_path/one) and under `mpiexec -n 2` (tmp_path/two);
    their Results (one, two) and what the 2-rank run printed."""
    import gdem_fracture as gf

    gdem = str(Path(sys.executable).parent / "gdem")
    p = _mpi(2, gdem, "run", str(scenario), "--out", str(tmp_path / "two"), *args)
    assert p.returncode == 0, p.stderr[-3000:]
    s = subprocess.run([gdem, "run", str(scenario), "--out", str(tmp_path / "one"), *args], capture_output=True,
                       text=True, env=ENV, timeout=600, cwd=ROOT)
    assert s.returncode == 0, s.stderr[-3000:]
    return gf.Results.open(tmp_path / "one"), gf.Results.open(tmp_path / "two"), p.stdout


def test_continuum_fields_are_written_by_every_rank_and_read_as_one(tmp_path):
    """`mpiexec -n 2 gdem run` of the continuum rod with field snapshots: each rank writes its own
    tets' piece (nothing gathered; a ghost node's velocity taken from its owner first), VTK's XDMF
    reader (ParaView's) opens fields.xdmf as one body of 2 pieces at every snapshot time, and
    ``Results.fields`` puts the pieces back into the one-process run's arrays, bit for bit."""
    import pyvista as pv

    args = ["--set", "model.kind=continuum", "--set", "time.end=1.2e-4", "--set", "output.plots=false",
            "--set", "output.field_interval=3e-5", "--no-progress"]
    one, two, _ = _run_one_and_two(tmp_path, ROD, args)
    assert two.n_fields == one.n_fields == 4
    assert sorted(p.name for p in (tmp_path / "two" / "fields" / "00000").iterdir()) == ["rank_0000.h5",
                                                                                          "rank_0001.h5"]
    for i in range(one.n_fields):
        a, b = one.fields(i), two.fields(i)
        assert a.time == b.time and np.abs(a.velocity).max() > 0.0
        np.testing.assert_array_equal(b.displacement, a.displacement)
        np.testing.assert_array_equal(b.velocity, a.velocity)
    reader = pv.get_reader(str(tmp_path / "two" / "fields.xdmf"))
    assert len(reader.time_values) == 4
    reader.set_active_time_value(reader.time_values[-1])
    body = reader.read()
    assert body.n_blocks == 2 and sum(b.n_cells for b in body) == two.summary["n_tets"]
    for b in body:  # each piece's points carry their nodes' last velocities
        assert b.point_data["velocity"].shape == (b.n_points, 3)
    assert max(np.abs(b.point_data["velocity"]).max() for b in body) == np.abs(one.fields(-1).velocity).max()


DCB = ROOT / "scenarios" / "dcb_mode1_coarse.toml"
# the coarse DCB (3 prescribed-velocity loads, an opening gauge) with two sections across the arms;
# a field snapshot and the end checkpoint take the whole state
DCB_SHORT = ("time.end=2e-4", "output.plots=false", "output.sections=[0.01, 0.04]", "output.section_axis=x",
             "output.field_interval=1e-4")


def _sets(overrides) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def test_the_record_gathers_only_what_the_recorders_read_and_records_bitwise_one_process(tmp_path):
    """`mpiexec -n 2 gdem run` of the DCB with sections, a gauge and reactions: rank 0 gathers the
    sections' u and v, the gauge's u and the loaded nodes' f at each output step (a small part of
    the whole state, whose byte count follows from the node counts), and every such series is
    bitwise the one-process run's; the field snapshots (the whole state) too."""
    import gdem_fracture as gf
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.recording import resolve_gauges
    from gdem_fracture.sampling import section_average_matrix

    one, two, printed = _run_one_and_two(tmp_path, DCB, ["--no-progress", *_sets(DCB_SHORT)])
    assert two.summary["ranks"] == 2 and two.summary["status"] == one.summary["status"] == "finished"
    assert len(two.series["time"]) == 21
    for name in ("reactions", "gauges"):
        assert np.abs(one.series[name]).max() > 0.0, name  # something to compare
        np.testing.assert_array_equal(two.series[name], one.series[name], err_msg=name)
    for name in ("velocity", "displacement"):
        assert one.sections[name].shape == (21, 2, 3) and np.abs(one.sections[name]).max() > 0.0
        np.testing.assert_array_equal(two.sections[name], one.sections[name], err_msg=f"section {name}")
    for name in ("kinetic", "tet_strain", "bond", "external_work", "damping"):  # summed in another order
        x, y = one.series[name], two.series[name]
        assert np.abs(y - x).max() <= 1e-12 * np.abs(x).max(), name
    for k in (0, -1):  # the snapshots: the whole state, gathered at those output steps only
        np.testing.assert_array_equal(two.fields(k).displacement, one.fields(k).displacement)
        np.testing.assert_array_equal(two.fields(k).velocity, one.fields(k).velocity)
    # the bytes: u at the sections' and the gauge's nodes, v at the sections', f at the loads'
    sim = gf.Simulation.from_toml(DCB, list(DCB_SHORT))
    scene, system = sim.scene, sim.build().system
    spec = scene.output
    cols = np.unique(section_average_matrix(system.mesh, system.cells, system.n_nodes, spec.section_axis,
                                            spec.sections).indices)
    gauge = np.unique(np.concatenate([s for g in resolve_gauges(system, spec.gauges) for s in g[1:3]]))
    loaded = np.unique(np.concatenate([bc.nodes for bc in resolve_loads(system, scene.loads)[1]]))
    n_u, n_v, n_f = np.union1d(cols, gauge).size, cols.size, loaded.size
    assert two.summary["n_nodes"] == system.n_nodes == 6384 and (n_u, n_v, n_f) == (352, 288, 80)
    assert two.summary["full_state_bytes"] == 3 * 3 * 8 * system.n_nodes  # u, v, f of every node
    assert two.summary["record_bytes_per_output_step"] == 3 * 8 * (n_u + n_v + n_f)  # 17,280 B
    assert two.summary["record_bytes_per_output_step"] * 25 < two.summary["full_state_bytes"]  # 459,648 B
    assert "record gathers 17,280 B per output step" in printed


USER_RECORDER = """
import sys

import numpy as np

import gdem_fracture as gf
from gdem_fracture.recording import SeriesRecorder


class StateSums(SeriesRecorder):
    # a user's recorder that does not say which nodes it reads (no nodes_read): every node of u, v, f
    name, units = "state_sums", "mixed"

    def prepare(self, system):
        return (3, 3)

    def sample(self, integ):
        s = integ.state
        return np.array([s.u.sum(axis=1), s.v.sum(axis=1), s.f.sum(axis=1)])


sim = gf.Simulation.from_toml(sys.argv[1], sys.argv[3:])
sim.recorders.append(StateSums())
sim.run(out=sys.argv[2], progress=False)
"""


def test_a_user_recorder_without_nodes_read_gets_the_whole_state_on_two_ranks(tmp_path):
    """A SeriesRecorder from Python that does not declare nodes_read, on 2 ranks (the Python API
    under mpiexec): every output step gathers the whole state, and its series (sums over every
    node of u, v and f) is bitwise the one-process run's."""
    import gdem_fracture as gf

    script = tmp_path / "user_recorder.py"
    script.write_text(USER_RECORDER)
    over = [*DCB_SHORT, "output.field_interval=0", "time.end=1e-4"]
    p = _mpi(2, sys.executable, str(script), str(DCB), str(tmp_path / "two"), *over)
    assert p.returncode == 0, p.stderr[-3000:]
    s = subprocess.run([sys.executable, str(script), str(DCB), str(tmp_path / "one"), *over], capture_output=True,
                       text=True, env=ENV, timeout=600, cwd=ROOT)
    assert s.returncode == 0, s.stderr[-3000:]
    one, two = gf.Results.open(tmp_path / "one"), gf.Results.open(tmp_path / "two")
    x = one.series["state_sums"]
    assert x.shape == (11, 3, 3) and np.isfinite(x).all() and np.abs(x[:, 2]).max() > 0.0
    np.testing.assert_array_equal(two.series["state_sums"], x)
    np.testing.assert_array_equal(two.series["reactions"], one.series["reactions"])
    assert two.summary["record_bytes_per_output_step"] == two.summary["full_state_bytes"] == 72 * 6384


def test_a_rank_that_dies_takes_the_run_down(tmp_path):
    """kill -9 one rank: mpiexec ends the other and exits non-zero (no hang)."""
    gdem = str(Path(sys.executable).parent / "gdem")
    out = tmp_path / "killed"
    p = subprocess.Popen([MPIEXEC, "-n", "2", gdem, "run", str(ROD), "--out", str(out), "--no-progress",
                          "--set", "output.plots=false"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=ENV, cwd=ROOT)
    try:
        deadline = time.monotonic() + 300
        victim = None
        while time.monotonic() < deadline and p.poll() is None:
            # both ranks are stepping once the first record is on disk
            if (out / "results.h5").exists():
                ps = subprocess.run(["pgrep", "-f", f"gdem run {ROD} --out {out}"], capture_output=True, text=True)
                pids = [int(x) for x in ps.stdout.split() if int(x) != p.pid]
                ranks = [q for q in pids if "hydra" not in Path(f"/proc/{q}/cmdline").read_text(errors="ignore")]
                if len(ranks) >= 2:
                    victim = max(ranks)
                    os.kill(victim, signal.SIGKILL)
                    break
            time.sleep(0.5)
        assert victim is not None, "the ranks were not seen running"
        rc = p.wait(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc != 0


def _gdem_mpi(n: int, *args, **kw):
    gdem = str(Path(sys.executable).parent / "gdem")
    return [MPIEXEC, "-n", str(n), gdem, *args]


def _same_run(a, b) -> None:
    for name in ("time", "kinetic", "tet_strain", "bond", "dissipated", "external_work"):
        np.testing.assert_array_equal(b.series[name], a.series[name], err_msg=name)
    np.testing.assert_array_equal(b.fields(-1).displacement, a.fields(-1).displacement)
    np.testing.assert_array_equal(b.fields(-1).velocity, a.fields(-1).velocity)


def _kill_and_resume(args, out: Path, t_kill: float, poll: float = 0.05) -> None:
    """``mpiexec -n 2 gdem run *args --out out``, killed (kill -9, the whole process group) once its
    checkpoint has reached ``t_kill``, then ``mpiexec -n 2 gdem run --resume out`` to the end."""
    import h5py

    p = subprocess.Popen(_gdem_mpi(2, "run", *args, "--out", str(out)), stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, env=ENV, cwd=ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and p.poll() is None:
            if (out / "checkpoint.h5").exists():
                try:
                    with h5py.File(out / "checkpoint.h5", "r", locking=False) as f:
                        t = float(f.attrs["time"])
                except OSError:
                    t = 0.0
                if t >= t_kill:
                    os.killpg(p.pid, signal.SIGKILL)
                    break
            time.sleep(poll)
        p.wait(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode != 0, "the run finished before it was killed: nothing was tested"
    r = subprocess.run(_gdem_mpi(2, "run", "--resume", str(out), "--no-progress"), capture_output=True, text=True,
                       env=ENV, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]


def test_a_killed_two_rank_run_resumes_bitwise(tmp_path):
    """The breaking rod on 2 ranks, checkpointing at every output step: kill -9 the whole run
    mid-way, `mpiexec -n 2 gdem run --resume`, and every series and the last fields equal the
    uninterrupted 2-rank run's bit for bit (deletions before and after the kill included)."""
    import gdem_fracture as gf

    path = _breaking_rod(tmp_path)
    opts = ["--no-progress", "--set", "output.plots=false", "--set", "output.field_interval=1e-5", "--set",
            "output.checkpoint_interval=1e-6", "--set", "time.end=7e-5"]
    whole = subprocess.run(_gdem_mpi(2, "run", str(path), "--out", str(tmp_path / "whole"), *opts),
                           capture_output=True, text=True, env=ENV, timeout=600, cwd=ROOT)
    assert whole.returncode == 0, whole.stderr[-3000:]
    out = tmp_path / "killed"
    _kill_and_resume([str(path), *opts], out, 3.0e-5)  # a third of the way, before the first deletions (3.7e-5 s)
    a, b = gf.Results.open(tmp_path / "whole"), gf.Results.open(out)
    _same_run(a, b)
    assert b.summary["resumed"] and b.summary["n_bonds_deleted"] == a.summary["n_bonds_deleted"] >= 5


def test_an_adaptive_run_on_two_ranks_writes_the_one_process_result_and_resumes_bitwise(tmp_path):
    """`mpiexec -n 2 gdem run` of the cracking plate: the insertion log, the fields (on the exploded
    corners) and the recorded series are the one-process run's (series to round-off); killed while
    its cracks grow and resumed, every series and the last fields are the uninterrupted run's bit
    for bit, the insertions too."""
    import gdem_fracture as gf

    gdem = str(Path(sys.executable).parent / "gdem")
    opts = ["--no-progress", *_sets(PLATE_FAST), "--set", "output.field_interval=5e-5", "--set",
            "time.output_interval=5e-6", "--set", "output.checkpoint_interval=1e-6"]
    whole = subprocess.run(_gdem_mpi(2, "run", str(PLATE), "--out", str(tmp_path / "whole"), *opts),
                           capture_output=True, text=True, env=ENV, timeout=600, cwd=ROOT)
    assert whole.returncode == 0, whole.stderr[-3000:]
    one = subprocess.run([gdem, "run", str(PLATE), "--out", str(tmp_path / "one"), *opts], capture_output=True,
                         text=True, env=ENV, timeout=600, cwd=ROOT)
    assert one.returncode == 0, one.stderr[-3000:]
    a, s = gf.Results.open(tmp_path / "whole"), gf.Results.open(tmp_path / "one")
    assert a.summary["ranks"] == 2 and a.summary["adaptive"]["inserted_faces"] == s.summary["adaptive"]["inserted_faces"] >= 100
    import h5py

    def insertions(path):
        with h5py.File(path / "results.h5", "r") as f:
            return {k: f["insertions"][k][()] for k in f["insertions"]}

    # the end checkpoint: every rank wrote its part (the index holds no state: nothing gathered),
    # and the fracture report read the faces' law state from it, put back together
    steps = list((tmp_path / "whole" / "checkpoint_ranks").iterdir())
    assert len(steps) == 1 and sorted(p.name for p in steps[0].iterdir()) == ["rank_0000.h5", "rank_0001.h5"]
    with h5py.File(tmp_path / "whole" / "checkpoint.h5", "r") as f:
        assert f["state/u"].shape == (3, 0) and f.attrs["state_ranks"] == f"checkpoint_ranks/{steps[0].name}"
    from gdem_fracture.checkpoint import read_checkpoint

    ck2, ck1 = read_checkpoint(tmp_path / "whole"), read_checkpoint(tmp_path / "one")
    for name in ("u", "v", "f"):
        np.testing.assert_array_equal(ck2[name], ck1[name], err_msg=name)
    assert set(ck2["history"]) == set(ck1["history"])
    for name, arr in ck1["history"].items():  # the faces' law state from their owners, the topology
        np.testing.assert_array_equal(ck2["history"][name], arr, err_msg=name)
    assert a.summary["fracture"]["crack_analytics"] == s.summary["fracture"]["crack_analytics"]
    ia, i1 = insertions(tmp_path / "whole"), insertions(tmp_path / "one")
    for k in i1:
        np.testing.assert_array_equal(ia[k], i1[k], err_msg=k)
    np.testing.assert_array_equal(a.fields(-1).displacement, s.fields(-1).displacement)
    np.testing.assert_array_equal(a.fields(-1).velocity, s.fields(-1).velocity)
    for name in ("kinetic", "tet_strain", "bond", "dissipated", "external_work"):
        x, y = s.series[name], a.series[name]
        assert np.abs(y - x).max() <= 1e-12 * np.abs(x).max(), name

    out = tmp_path / "killed"
    _kill_and_resume([str(PLATE), *opts], out, 1.2e-4, poll=0.02)  # the cracks growing: about 50 of the 202 faces in
    b = gf.Results.open(out)
    _same_run(a, b)
    assert b.summary["resumed"] and b.summary["adaptive"] == a.summary["adaptive"]
    ib = insertions(out)
    for k in ia:
        np.testing.assert_array_equal(ib[k], ia[k], err_msg=k)


def test_co_rotated_adaptive_tets_on_ranks_are_refused_with_one_line(tmp_path):
    path = tmp_path / "corotated_plate.toml"
    text = PLATE.read_text()
    assert 'kinematics = "small_strain"' in text
    path.write_text(text.replace('kinematics = "small_strain"', 'kinematics = "corotational"'))
    r = subprocess.run(_gdem_mpi(2, "run", str(path), "--out", str(tmp_path / "out"), "--no-progress",
                                 *_sets(PLATE_FAST)), capture_output=True, text=True, env=ENV, timeout=600, cwd=ROOT)
    assert r.returncode == 2, r.stderr[-3000:]
    assert "co-rotated adaptive tets do not run on several ranks" in r.stderr and "Traceback" not in r.stderr


def test_a_resume_on_another_number_of_ranks_is_refused(tmp_path):
    path = _breaking_rod(tmp_path)
    out = tmp_path / "run"
    opts = ["--no-progress", "--set", "output.plots=false", "--set", "output.checkpoint_interval=1e-6",
            "--set", "time.end=1e-5"]
    done = subprocess.run(_gdem_mpi(2, "run", str(path), "--out", str(out), *opts), capture_output=True, text=True,
                          env=ENV, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    r = subprocess.run(_gdem_mpi(3, "run", "--resume", str(out), "--set", "time.end=2e-5", "--no-progress"),
                       capture_output=True, text=True, env=ENV, timeout=600, cwd=ROOT)
    assert r.returncode == 2, r.stderr[-3000:]
    assert "written by 2 ranks" in r.stderr and "Traceback" not in r.stderr
