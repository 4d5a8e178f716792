"""The projectile scene (issue 15, item 5): the ``projectile_on_plate`` generator
(gdem_fracture/mesh/projectile.py) and the coarse scenario scenarios/projectile_impact_coarse.toml
run end to end (a glass ball at 20 m/s, and at 40 m/s, on a free glass plate, general contact on).

The run goes through the Python API (``Simulation.from_toml``, the same scene as ``gdem run``)
with two recorders that read the engine's state:

* ``ContactWorkRecorder`` (gdem_fracture.analysis.fragments) wraps the general contact's ``forces`` (the integrator calls it once per
  force evaluation) and sums the contact force on the projectile's nodes: the impulse of contact
  on the projectile by the trapezoidal rule of the velocity-Verlet kicks, dt (F_0/2 + F_1 + ... +
  F_n/2), against the projectile's momentum change;
* ``FragmentRecorder`` (the same module) counts, at every output step, the fragments (connected
  components of the tets over the bonds in place) and the penetrating contact pairs (``fragments.fragment_state``:
  the narrow-phase tests of the contact kernel on the engine's own broad-phase candidates),
  among them the pairs between two plate tets of different fragments (fragments colliding).
"""
from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.errors import InputError
from gdem_fracture.mesh import MESH_BUILDERS, check_mesh
from gdem_fracture.analysis.fragments import (FRAGMENT_COLUMNS, ContactWorkRecorder, FragmentRecorder, fragment_labels,
                                              state_from_run)
from gdem_fracture.mesh.projectile import build_projectile_on_plate
from gdem_fracture.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]
COARSE = ROOT / "scenarios" / "projectile_impact_coarse.toml"
FULL = ROOT / "scenarios" / "projectile_impact.toml"
GEOM = dict(length=0.04, width=0.04, thickness=0.004, projectile_diameter=0.008, gap=0.0002, element_size=0.004,
            impact_element_size=0.003, refine_radius=0.01, projectile_element_size=0.002)


# ----------------------------------------------------------------------------- the generator
@pytest.fixture(scope="module")
def mesh():
    return build_projectile_on_plate(**GEOM, jitter=0.25, seed=0)


def test_two_bodies_in_one_mesh_with_their_groups(mesh):
    assert MESH_BUILDERS["projectile_on_plate"] == ("gdem_fracture.mesh.projectile", "build_projectile_on_plate")
    check_mesh(mesh)
    assert (mesh.volumes() > 0).all()
    g = mesh.groups
    for name, dim in (("plate", 3), ("projectile", 3), ("plate_nodes", 0), ("projectile_nodes", 0),
                      ("plate_bonds", 2), ("projectile_bonds", 2), ("plate_top", 2), ("plate_bottom", 2),
                      ("plate_sides", 2), ("projectile_surface", 2), ("plate_side_nodes", 0),
                      ("plate_bottom_rim", 0)):
        assert g[name].dim == dim and len(g[name].entities) > 0, name
    plate, proj = g["plate"].entities, g["projectile"].entities
    assert np.union1d(plate, proj).size == mesh.n_tets and np.intersect1d(plate, proj).size == 0
    # no node, hence no face, common to both bodies
    assert np.intersect1d(np.unique(mesh.tets[plate]), np.unique(mesh.tets[proj])).size == 0
    P = mesh.points
    pp, sp = P[np.unique(mesh.tets[plate])], P[np.unique(mesh.tets[proj])]
    assert pp.min(0) == pytest.approx([-0.02, -0.02, -0.004], abs=1e-12)
    assert pp.max(0) == pytest.approx([0.02, 0.02, 0.0], abs=1e-12)
    # the sphere: centred on the z axis, 0.2 mm above the plate, its nodes on or inside radius 4 mm
    c = np.array([0.0, 0.0, 0.0002 + 0.004])
    r = np.linalg.norm(sp - c, axis=1)
    assert r.max() == pytest.approx(0.004, rel=1e-6) and sp[:, 2].min() == pytest.approx(0.0002, abs=2e-5)
    assert mesh.volumes()[plate].sum() == pytest.approx(0.04 * 0.04 * 0.004, rel=1e-9)
    # the bond groups are the bodies' interior faces; the body surfaces are boundary faces
    from gdem_fracture.mesh.checks import boundary_faces, face_adjacency

    pairs, _ = face_adjacency(mesh.tets)
    in_proj = np.isin(pairs, proj)
    assert (in_proj[:, 0] == in_proj[:, 1]).all()  # no bond joins the bodies
    assert len(g["projectile_bonds"].entities) == int(in_proj[:, 0].sum())
    assert len(g["plate_bonds"].entities) == int((~in_proj[:, 0]).sum())
    nb = boundary_faces(mesh.tets)[0].shape[0]
    assert (len(g["plate_top"].entities) + len(g["plate_bottom"].entities) + len(g["plate_sides"].entities)
            + len(g["projectile_surface"].entities)) == nb


def test_seed_and_jitter(mesh):
    again = build_projectile_on_plate(**GEOM, jitter=0.25, seed=0)
    assert np.array_equal(again.points, mesh.points) and np.array_equal(again.tets, mesh.tets)
    other = build_projectile_on_plate(**GEOM, jitter=0.25, seed=1)
    plain = build_projectile_on_plate(**GEOM, seed=0)
    assert np.array_equal(other.tets, mesh.tets) and not np.array_equal(other.points, mesh.points)
    assert np.array_equal(build_projectile_on_plate(**GEOM, seed=1).points, plain.points)  # no jitter: no seed
    assert np.array_equal(plain.tets, mesh.tets)  # the jitter moves nodes, the topology stays
    moved = np.abs(mesh.points - plain.points).max(axis=1) > 0
    assert moved.sum() > 0.3 * mesh.n_points
    # nodes on a face of the plate stay in its plane; on an edge or corner and on the projectile's
    # surface they do not move
    planes = [(0, -0.02), (0, 0.02), (1, -0.02), (1, 0.02), (2, -0.004), (2, 0.0)]
    on = np.stack([np.abs(plain.points[:, k] - v) < 1e-12 for k, v in planes], axis=1)
    for j, (k, v) in enumerate(planes):
        assert np.abs(mesh.points[on[:, j], k] - v).max() < 1e-12
    assert not moved[on.sum(axis=1) >= 2].any()
    assert not moved[np.unique(mesh.groups["projectile_surface"].entities)].any()
    assert (mesh.volumes() > 0).all()


def test_cylinder():
    m = build_projectile_on_plate(**{**GEOM, "projectile_length": 0.006})
    check_mesh(m)
    sp = m.points[np.unique(m.tets[m.groups["projectile"].entities])]
    assert sp[:, 2].min() == pytest.approx(0.0002, abs=1e-12) and sp[:, 2].max() == pytest.approx(0.0062, abs=1e-12)
    assert np.hypot(sp[:, 0], sp[:, 1]).max() == pytest.approx(0.004, rel=1e-6)
    # the faceted cylinder (2 mm elements around 8 mm: ~12 sides) holds ~91 % of the round one's volume
    v = m.volumes()[m.groups["projectile"].entities].sum() / (np.pi * 0.004 ** 2 * 0.006)
    assert 0.85 < v < 1.0, v


def test_cached_like_the_other_generators(tmp_path, monkeypatch):
    from gdem_fracture.mesh.cache import cached_mesh

    monkeypatch.setenv("GDEM_CACHE_DIR", str(tmp_path))
    built = []

    def build():
        built.append(1)
        return build_projectile_on_plate(**GEOM, jitter=0.25, seed=0)

    fn = "gdem_fracture.mesh.projectile.build_projectile_on_plate"
    kw = dict(GEOM, jitter=0.25, seed=0)
    a = cached_mesh("projectile_on_plate", fn, kw, build)
    b = cached_mesh("projectile_on_plate", fn, kw, build)
    assert built == [1] and list(tmp_path.glob("projectile_on_plate-*.npz"))
    assert np.array_equal(a.points, b.points) and np.array_equal(a.tets, b.tets)
    assert {n: (g.dim, np.asarray(g.entities).tolist()) for n, g in a.groups.items()} == \
        {n: (g.dim, np.asarray(g.entities).tolist()) for n, g in b.groups.items()}


def test_bad_inputs():
    with pytest.raises(InputError, match="impact_element_size"):
        build_projectile_on_plate(impact_element_size=0.01, element_size=0.003)
    with pytest.raises(InputError, match="jitter"):
        build_projectile_on_plate(jitter=0.5)
    with pytest.raises(InputError, match="gap"):
        build_projectile_on_plate(gap=0.0)
    with pytest.raises(InputError, match="projectile_element_size"):
        build_projectile_on_plate(projectile_element_size=0.008)


def test_loader_reads_the_scenarios():
    for path in (COARSE, FULL):
        sc = load_scenario(path)
        assert sc.mesh.generator == "projectile_on_plate" and sc.contact is not None
        assert sc.initial and sc.initial[0].nodes.name == "projectile"
        assert sc.bond.regions[0].faces.name == "projectile_bonds"
    with pytest.raises(InputError, match="sphere_radius"):
        load_scenario(COARSE, ["mesh.sphere_radius=0.004"])


def test_fragment_labels():
    n, lab = fragment_labels(5, np.array([[0, 1], [1, 2], [3, 4]]), np.array([True, False, True]))
    assert n == 3 and lab[0] == lab[1] and lab[3] == lab[4] and len({lab[0], lab[2], lab[3]}) == 3


# ----------------------------------------------------------------------------- the coarse run
def _run(tmp_path_factory, name, overrides=(), recorders=()):
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sim = gf.Simulation.from_toml(COARSE, list(overrides))
        sim.recorders = list(recorders)
        return sim.run(progress=False, out=tmp_path_factory.mktemp(name))
    finally:
        numba.set_num_threads(n)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The coarse scene as it is (20 m/s)."""
    return _run(tmp_path_factory, "projectile_impact_coarse", recorders=[ContactWorkRecorder(), FragmentRecorder(every=5)])


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory):
    """The same scene at 40 m/s: more fragments, some of them collide."""
    return _run(tmp_path_factory, "projectile_impact_coarse_40", ["initial.0.velocity=[0.0, 0.0, -40.0]"],
                [ContactWorkRecorder(), FragmentRecorder(every=5)])


def _col(res, name):
    return res.series["fragments"][:, FRAGMENT_COLUMNS.index(name)]


def _residual(res):
    return float(np.abs(res.series["balance_residual"]).max() / res.summary["initial_kinetic_J"])


def test_run_finishes_and_the_ledger_closes(run):
    s = run.summary
    assert s["status"] == "finished" and s["mode"] == "particles"
    ke0 = s["initial_kinetic_J"]
    assert ke0 == pytest.approx(0.5 * 20.0 ** 2 * run.series["contact_work"][0, 2] / -20.0, rel=1e-12)
    assert run.series["kinetic"][0] == pytest.approx(ke0, rel=1e-12)
    assert _residual(run) < 0.01, _residual(run)
    names = [st["name"] for st in s["stages"]]
    assert "general_contact" in names and "failure" in names


def test_total_momentum_is_constant(run):
    """No supports, no loads: the total momentum is the projectile's initial one to round-off."""
    p = run.series["momentum"]
    p0 = run.series["contact_work"][0, :3]
    assert np.abs(p0[:2]).max() < 1e-12 * abs(p0[2]) and p0[2] < 0
    assert np.abs(p - p[0]).max() < 1e-9 * abs(p0[2])
    assert np.abs(p[0] - p0).max() < 1e-12 * abs(p0[2])


def test_projectile_is_stopped_by_contact_not_passing_through(run):
    s = run.summary
    pi = run.series["contact_work"]
    p, impulse = pi[:, :3], pi[:, 3:6]
    # it reaches the plate: projectile-plate pairs, and most of its momentum along -z is gone
    assert _col(run, "projectile_plate_pairs").max() > 0
    assert p[-1, 2] > 0.5 * p[0, 2]  # p[0, 2] < 0
    # the momentum it lost is the impulse of contact on it (its own forces cancel), to round-off
    assert np.abs((p - p[0]) - impulse).max() < 1e-9 * abs(p[0, 2])
    assert np.abs(impulse[-1, 2]) > 0.5 * abs(p[0, 2])
    assert pi[-1, 6] == s["n_steps"] + 1  # every force evaluation was seen
    # penetration (the contact's own record, every step) below 1 % of the tet size
    gc = s["general_contact"]
    assert 0.0 < gc["max_penetration_rel"] < 0.01, gc
    assert 0.0 < _col(run, "projectile_penetration_m").max() < 0.01 * gc["tet_size_m"]
    # the projectile stays whole (its bonds 10 x stronger)
    assert (_col(run, "projectile_fragments") == 1).all()


def test_plate_cracks_into_fragments(run):
    s = run.summary
    assert s["n_bonds_deleted"] > 100
    d = run.deletions
    system = gf.Simulation.from_toml(COARSE).build().system
    plate = system.mesh.groups["plate"].entities
    assert np.isin(d["tet_a"], plate).all() and np.isin(d["tet_b"], plate).all()  # only the plate breaks
    # fragments at the end: the plate in pieces, several of two or more tets
    assert _col(run, "plate_fragments")[-1] >= 10
    assert _col(run, "plate_fragments_min_tets")[-1] >= 5
    # fragments touching their former neighbours (the deleted bonds' own compression contact)
    assert _col(run, "fragment_face_contacts").max() > 0
    # the pair reading matches the kernel's own count of penetrating nodes at every evaluation read
    assert (_col(run, "contact_nodes_mismatch") == 0).all()
    # the same fragments read back from the run folder (last field snapshot + deletion log)
    state = state_from_run(system, run.path)
    assert state["time_s"] == pytest.approx(s["t_end"])
    assert state["bonds_deleted"] == s["n_bonds_deleted"]
    assert state["plate_fragments"] == _col(run, "plate_fragments")[-1]


@pytest.mark.xfail(strict=True, reason="at 20 m/s no two plate fragments that were never bonded touch within "
                   "80 us (checked every 5th step); see test_fragments_collide_at_40_m_per_s")
def test_fragments_collide(run):
    assert _col(run, "fragment_pairs").max() > 0


def test_fragments_collide_at_40_m_per_s(fast_run):
    """A node of one plate fragment behind a surface triangle of another one, the two tets never
    bonded (the general contact never pairs tets that share a mesh vertex)."""
    assert fast_run.summary["status"] == "finished"
    assert _col(fast_run, "fragment_pairs").max() > 0
    assert _col(fast_run, "colliding_fragment_pairs").max() > 0
    assert (_col(fast_run, "fragment_pairs_bonded") == 0).all()
    # the rest of the scene as at 20 m/s
    pi = fast_run.series["contact_work"]
    assert np.abs((pi[:, :3] - pi[0, :3]) - pi[:, 3:6]).max() < 1e-9 * abs(pi[0, 2])
    assert np.abs(fast_run.series["momentum"] - fast_run.series["momentum"][0]).max() < 1e-9 * abs(pi[0, 2])
    # the ball's own penetration (read every 5th step) stays below 1 % of the tet size; the deepest
    # pair of all (summary) is a fragment pair started at depth (the xfail below)
    gc = fast_run.summary["general_contact"]
    assert _col(fast_run, "projectile_penetration_m").max() < 0.01 * gc["tet_size_m"]


def test_ledger_closes_while_fragments_collide(fast_run):
    """The ledger closes at 40 m/s, with fragments that were never bonded colliding: general contact
    pairs begin with no energy wherever they are first seen (before the pair history, contacts
    first seen at depth made the residual jump to 21 % of KE0), and the faces of deleted bonds push
    by the gradient of their energy (seen: 0.77 % of KE0; 1.11 % without the normal's term)."""
    assert _residual(fast_run) < 0.01, _residual(fast_run)
    gc = fast_run.summary["general_contact"]
    ke0 = fast_run.summary["initial_kinetic_J"]
    # the pairs that began deep (a node back inside the skin, a face exposed behind it) held no energy
    assert gc["max_onset_depth_m"] > 0.0 and 0.0 <= gc["energy_lost_J"] < 0.01 * ke0


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_resume_mid_collision_is_bitwise(tmp_path, friction):
    """A run stopped while the ball presses on the plate and bonds break, then resumed, gives the
    uninterrupted results bit for bit: the contact's pair history (with friction, its tangential
    forces and anchor points) is in the checkpoint."""
    short = ["initial.0.velocity=[0.0, 0.0, -40.0]", "time.end=1.5e-5", "output.plots=false",
             f"contact.friction={friction}"]
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        full = gf.Simulation.from_toml(COARSE, short).run(progress=False, out=tmp_path / "full")
        first = gf.Simulation.from_toml(COARSE, short).run(progress=False, out=tmp_path / "cut", stop_after_outputs=14)
        assert first.summary["status"] == "stopped"
        from gdem_fracture.run import run_scenario

        again = run_scenario(resume=tmp_path / "cut", progress=False, log=lambda *a: None)
    finally:
        numba.set_num_threads(n)
    assert again["status"] == "finished" and again["resumed"]
    res = gf.Results.open(tmp_path / "cut")
    assert full.summary["general_contact"]["pair_list_builds"] > 0 and full.summary["n_bonds_deleted"] > 0
    for key in ("kinetic", "contact", "balance_residual", "momentum", "bond", "dissipated"):
        np.testing.assert_array_equal(full.series[key], res.series[key], err_msg=key)
    for key in ("max_penetration_m", "max_onset_depth_m", "energy_lost_J", "friction_dissipated_J"):
        assert again["general_contact"][key] == full.summary["general_contact"][key], key
    assert (full.summary["general_contact"]["friction_dissipated_J"] > 0.0) == (friction > 0.0)


def test_a_steel_ball_with_friction():
    """The coarse scene with a steel ball ([[bodies]]: 7850 kg/m^3, 210 GPa, 0.29; its bonds as strong
    as before) and Coulomb friction mu = 0.3: the ball's mass is steel's, the ledger closes with
    friction's share in it, the momentum stays the ball's initial one (seen over 40 us: residual
    8.5e-4 of KE0 = 3.06 J, friction 2.7e-3 of it, penetration 0.45 % of the tet size, 326 bonds
    deleted, 5.1 s)."""
    import dataclasses

    steel = gf.Material(density=7850.0, young_modulus=210.0e9, poisson_ratio=0.29)
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sim = gf.Simulation.from_toml(COARSE, ["output.plots=false", "output.field_interval=0", "time.end=4e-5"])
        sim = sim.replace(bodies=(gf.Body("ball", tets=gf.Group("projectile"), material=steel),),
                          contact=dataclasses.replace(sim.scene.contact, friction=0.3))
        res = sim.run(progress=False)
    finally:
        numba.set_num_threads(n)
    s = res.summary
    assert s["status"] == "finished" and not s["fused_step"]
    ball = {b["name"]: b for b in s["bodies"]}["ball"]
    system = sim.build().system
    proj = system.mesh.groups["projectile"].entities
    assert ball["tets"] == proj.size
    T = system.n_tets
    m_ball = system.mass[(np.arange(4)[:, None] * T + proj[None, :]).ravel()].sum()
    assert m_ball == pytest.approx(7850.0 * system.geometry.volume[proj].sum(), rel=1e-12)
    ke0 = s["initial_kinetic_J"]
    assert ke0 == pytest.approx(0.5 * m_ball * 20.0 ** 2, rel=1e-12)
    assert _residual(res) < 0.01, _residual(res)
    gc = s["general_contact"]
    assert gc["friction"] == 0.3 and gc["friction_dissipated_J"] > 0.0
    assert gc["max_penetration_rel"] < 0.02
    p = res.series["momentum"]
    assert np.abs(p - p[0]).max() < 1e-9 * abs(p[0, 2])
    assert s["n_bonds_deleted"] > 0
