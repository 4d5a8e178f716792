"""The adaptive mode's building blocks (issue 14): vertex splitting, tet stresses, the insertion
check, and the integrator following a split. The full adaptive run is not exposed yet (see
gdem_fracture/adaptive/system.py); these are the parts it stands on, each against a closed form
or an exact conservation law."""
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import constitutive
from gdem_fracture.adaptive.system import AdaptiveSystem
from gdem_fracture.adaptive.topology import face_topology
from gdem_fracture.kernels.tet_element import element_forces
from gdem_fracture.kernels.tet_element import lame
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.scene import MaterialSpec
from tests.helpers_systems import rotation

CONCRETE = MaterialSpec(density=2400.0, young_modulus=30.0e9, poisson_ratio=0.2)
LAW = "camacho_ortiz"


def _law():
    if LAW not in constitutive.REGISTRY:
        pytest.skip(f"law {LAW} not registered")
    return constitutive.get_law(LAW)


def _params(**kw):
    p = dict(sigma_c=3.0e6, G_c=100.0, beta=1.0, penalty=0.0)
    p.update(kw)
    return p


def bar(nz=6):
    return structured_box((2, 2, nz), (0.01, 0.01, 0.005 * nz))


def pieces(system) -> int:
    """How many pieces the tets form through the nodes they share."""
    return int(node_pieces(system).max()) + 1


def node_pieces(system) -> np.ndarray:
    """Piece label of each node (the tets and nodes connected through shared nodes)."""
    T = system.n_tets
    rows = np.repeat(np.arange(T), 4)
    cols = system.node_of.reshape(4, T).T.ravel() + T
    n = T + system.n_nodes
    a = sp.coo_matrix((np.ones(4 * T), (rows, cols)), shape=(n, n))
    return connected_components(a, directed=False)[1][T:]


def plane_faces(system, z):
    return (np.abs(system.face_normal[:, 2]) > 1 - 1e-12) & (np.abs(system.face_centroid[:, 2] - z) < 1e-12)


def test_a_cracked_cross_section_splits_the_bar_in_two_and_keeps_the_mass():
    mesh = bar()
    law = _law()
    whole = AdaptiveSystem(mesh, CONCRETE, law, _params())
    cut = plane_faces(whole, 0.015)
    assert cut.sum() == 8  # 2 x 2 cells, 2 triangles each
    split = AdaptiveSystem(mesh, CONCRETE, law, _params(), precracked=cut)
    on_plane = np.unique(whole.topology.vertices[cut])
    assert split.n_nodes == mesh.n_points + on_plane.size  # each vertex of the plane: one new node
    assert pieces(whole) == 1 and pieces(split) == 2
    assert split.mass.sum() == pytest.approx(whole.mass.sum(), rel=1e-15)
    # each half (3 of the 6 cell layers) holds half the mass
    labels = node_pieces(split)
    halves = np.bincount(labels, weights=split.mass)
    np.testing.assert_allclose(halves, 0.5 * whole.mass.sum(), rtol=1e-14)
    new = np.arange(mesh.n_points, split.n_nodes)
    np.testing.assert_array_equal(split.mesh_node[new], split.mesh_node[split.mesh_node[new]])
    np.testing.assert_allclose(split.reference[:, new], mesh.points[split.mesh_node[new]].T, rtol=0, atol=0)


def test_a_face_cracked_inside_the_body_splits_no_vertex():
    """Pandolfi-Ortiz: a vertex splits only when the faces around it no longer connect its tets;
    one interior face leaves every vertex connected around it."""
    mesh = structured_box((3, 3, 3), (0.03, 0.03, 0.03))
    law = _law()
    s = AdaptiveSystem(mesh, CONCRETE, law, _params())
    interior = np.nonzero(np.all((s.face_centroid > 0.01 - 1e-9) & (s.face_centroid < 0.02 + 1e-9), axis=1))[0]
    one = np.zeros(s.n_faces, bool)
    one[interior[0]] = True
    t = AdaptiveSystem(mesh, CONCRETE, law, _params(), precracked=one)
    assert t.n_nodes == mesh.n_points
    assert t.cracked.sum() == 1 and t.live.size == 1


def test_a_pinned_vertex_is_never_split():
    mesh = bar()
    law = _law()
    s = AdaptiveSystem(mesh, CONCRETE, law, _params())
    cut = plane_faces(s, 0.015)
    verts = np.unique(s.topology.vertices[cut])
    s.pin(verts[:2])
    s._insert(np.nonzero(cut)[0], time=None)
    s._split(np.nonzero(cut)[0])
    assert s.n_nodes == mesh.n_points + verts.size - 2


def test_face_topology_pairs_the_same_vertex_on_both_sides():
    mesh = structured_box((2, 3, 2), (0.02, 0.03, 0.02))
    top = face_topology(mesh)
    T = mesh.n_tets
    vert = mesh.tets.T.reshape(-1)  # corner -> vertex
    np.testing.assert_array_equal(vert[top.corners[:, 0, :]], vert[top.corners[:, 1, :]])
    np.testing.assert_array_equal(vert[top.corners[:, 0, :]], top.vertices)
    np.testing.assert_array_equal(top.corners[:, 0, 0] % T, top.pairs[:, 0])
    assert (top.neighbour >= 0).sum() == 2 * top.n_faces


@pytest.mark.parametrize("corotational", [False, True])
def test_the_element_kernels_stresses_of_a_uniform_strain_are_hookes_law(corotational):
    """The stresses the insertion check reads (element_forces' stress output, material frame)."""
    mesh = structured_box((2, 2, 2), (0.02, 0.02, 0.02))
    from gdem_fracture.particles import TetGeometry

    g = TetGeometry.from_mesh(mesh)
    lam, mu = lame(CONCRETE.young_modulus, CONCRETE.poisson_ratio)
    eps = np.array([[1.0e-4, 2.0e-5, -1.0e-5], [2.0e-5, -3.0e-5, 4.0e-5], [-1.0e-5, 4.0e-5, 5.0e-5]])
    R = rotation([1.0, 2.0, 0.5], 0.7) if corotational else np.eye(3)
    X = mesh.points[mesh.tets.T.reshape(-1)]  # corners (4T, 3)
    x = (X @ (np.eye(3) + eps).T) @ R.T  # stretch, then (co-rotated) a rigid rotation
    u = np.ascontiguousarray((x - X).T)
    sig = np.zeros((6, mesh.n_tets))
    element_forces(u, np.zeros_like(u), g.grad, g.volume, lam, mu, corotational, np.zeros(0), sig)
    want = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    comp = [want[0, 0], want[1, 1], want[2, 2], want[1, 2], want[0, 2], want[0, 1]]
    for k in range(6):
        np.testing.assert_allclose(sig[k], comp[k], rtol=0, atol=1e-9 * np.abs(want).max())


def test_the_check_finds_the_faces_normal_to_a_uniaxial_stress_beyond_the_strength():
    """Uniaxial stress s along z: a face with normal n carries tn = s n_z^2, ts = s |n_z| sqrt(1 - n_z^2);
    with beta = 1 the Camacho-Ortiz effective traction is s |n_z|: the check's margin is exactly that
    minus sigma_c, and only faces whose margin is >= 0 are counted."""
    mesh = bar()
    law = _law()
    s = AdaptiveSystem(mesh, CONCRETE, law, _params(sigma_c=2.0e6, beta=1.0))
    stress = 2.5e6
    s._sig[:] = 0.0
    s._sig[2] = stress
    n_over = s._module.check_faces(s._sig, s.topology.pairs, s.face_normal, s.face_axis, s.candidate, s._check_ids,
                                   s._params, s._pfield, s._margin, s._tloc, s.front, s._tvert, s._von)
    nz = s.face_normal[:, 2]
    np.testing.assert_allclose(s._margin, stress * np.abs(nz) - 2.0e6, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(s._tloc[:, 0], stress * nz ** 2, rtol=1e-12, atol=1e-6)
    assert n_over == int(np.sum(stress * np.abs(nz) - 2.0e6 >= 0)) > 0


def test_a_split_keeps_momentum_and_kinetic_energy_and_the_forces_follow():
    """A moving, strained bar cracked through at one step: momentum and kinetic energy are those of
    before (to round-off), and the force array equals a fresh evaluation on the new topology."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.kernels.verlet import kinetic_energy_momentum

    mesh = bar()
    law = _law()
    s = AdaptiveSystem(mesh, CONCRETE, law, _params())
    integ = ExplicitIntegrator(s, [], [], 1.0e-8)
    rng = np.random.default_rng(3)
    integ.state.u[:] = 1e-6 * rng.standard_normal(integ.state.u.shape)
    integ.state.v[:] = rng.standard_normal(integ.state.v.shape)
    integ.compute_forces()
    s._f_internal = integ.state.f.copy()
    ke0, *p0 = kinetic_energy_momentum(integ.state.v, s.mass)
    cut = np.nonzero(plane_faces(s, 0.015))[0]
    s._insert(cut, time=None)
    s._split(cut)
    integ.sync_nodes(resync_forces=True)
    ke1, *p1 = kinetic_energy_momentum(integ.state.v, s.mass)
    assert s.n_nodes > mesh.n_points and integ.state.u.shape == (3, s.n_nodes)
    assert ke1 == pytest.approx(ke0, rel=1e-14)
    np.testing.assert_allclose(p1, p0, rtol=1e-13, atol=1e-13 * np.abs(p0).max())
    fresh = np.zeros_like(integ.state.f)
    s._internal(integ.state.u, fresh, np.zeros(0), commit=False)
    np.testing.assert_allclose(integ.state.f, fresh, rtol=1e-12, atol=1e-12 * np.abs(fresh).max())


def _pulled_bar(insertable=None, t_end=3.0e-4, velocity=0.2, penalty=6.0e12, G_c=50.0):
    """The 2 x 2 x 10-cell bar of benchmarks/adaptive_pulled_bar.py, top pulled, bottom held."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import NodalVelocity
    from gdem_fracture.loads.time_functions import ConstantFunction, SmoothRampFunction
    from gdem_fracture.stable_dt import stable_time_step

    mesh = structured_box((2, 2, 10), (0.01, 0.01, 0.05))
    law = _law()
    s = AdaptiveSystem(mesh, CONCRETE, law, _params(G_c=G_c, penalty=penalty), insertable=insertable)
    z = mesh.points[:, 2]
    top, bottom = np.nonzero(z > 0.05 - 1e-9)[0], np.nonzero(z < 1e-9)[0]
    s.pin(np.concatenate([top, bottom]))
    loads = [NodalVelocity("top", top, np.array([0, 1, 2]), np.array([0.0, 0.0, 1.0]),
                           SmoothRampFunction(velocity, 2.0e-5)),
             NodalVelocity("bottom", bottom, np.array([0, 1, 2]), np.zeros(3), ConstantFunction(0.0))]
    integ = ExplicitIntegrator(s, [], loads, 0.9 * stable_time_step(s).dt_stable)
    worst = 0.0
    for k in range(1, int(round(t_end / 2.0e-6)) + 1):
        integ.advance_to(k * 2.0e-6)
        led = integ.measure()
        if integ.state.time > 2.0e-5:  # past the start-up of the prescribed velocity (its own O(dt) transient)
            worst = max(worst, abs(led.residual) / led.largest)
    return s, integ, worst


def test_a_bar_pulled_apart_on_one_plane_dissipates_G_c_times_its_area():
    """Insertion allowed on the mid-plane only: the faces insert there, the bar splits in two, every
    face separates fully, and the energy dissipated is G_c x the cross-section (the law is exact);
    the ledger (with the energy the insertions put in, t_start^2 / 2K per area) closes throughout."""
    probe = AdaptiveSystem(bar(10), CONCRETE, _law(), _params())
    mid = plane_faces(probe, 0.025)
    s, integ, worst = _pulled_bar(insertable=mid)
    led = integ.ledger
    assert s.n_inserted == mid.sum() == 8 and set(s.live) == set(np.nonzero(mid)[0])
    assert pieces(s) == 2 and s.n_nodes == s.mesh.n_points + 9
    damage = s.state_old[s._damage_index][:, s.live]
    assert np.all(damage == 1.0)
    area = 0.01 * 0.01
    assert led.bond_dissipated == pytest.approx(50.0 * area, rel=1e-9)
    assert 0.0 < led.inserted < 0.05 * 50.0 * area
    assert worst < 1e-3
    # the insertion log: one row per face, at the plane, with its traction at insertion
    rows = np.array(s.insertions)
    assert rows.shape == (8, 12)
    np.testing.assert_allclose(rows[:, 4], 0.025, atol=1e-12)
    assert np.all(rows[:, 10] >= rows[:, 11]) and np.all(rows[:, 11] == 3.0e6)


def test_a_uniformly_pulled_bar_localises_and_its_ledger_closes():
    """Insertion everywhere: every cross-section reaches sigma_c together and is inserted, one of
    them separates (the others unload along their secant), and the ledger still closes."""
    s, integ, worst = _pulled_bar()
    led = integ.ledger
    damage = s.state_old[s._damage_index][:, s.live].min(axis=0)
    broken = s.live[damage >= 1.0]
    assert s.n_inserted > 8 and broken.size >= 8
    area = s.face_area
    assert 50.0 * area[broken].sum() <= led.bond_dissipated <= 50.0 * area[s.live].sum()
    assert worst < 1e-3


def _strained_moving_bar(seed=3):
    """A bar in an arbitrary (random) state: displacements of a few 1e-6 m, velocities of 1 m/s."""
    from gdem_fracture.integrator import ExplicitIntegrator

    mesh = bar()
    s = AdaptiveSystem(mesh, CONCRETE, _law(), _params(penalty=1.0e13))
    integ = ExplicitIntegrator(s, [], [], 1.0e-8)
    rng = np.random.default_rng(seed)
    integ.state.u[:] = 1e-6 * rng.standard_normal(integ.state.u.shape)
    integ.state.v[:] = rng.standard_normal(integ.state.v.shape)
    integ.compute_forces()
    return s, integ


@pytest.mark.parametrize("planes", [(0.015,), (0.01, 0.02)])
def test_a_split_keeps_every_nodes_acceleration(planes):
    """Time continuity (Papoulia, Sam & Vavasis 2003; adaptive.continuity): the node pairs a split
    separates start from the tractions that give every copy of a split node the acceleration the
    node had, whatever the stress field (here an arbitrary one: the mean-stress traction would not
    do it); so the forces after the split are those before, shared by mass."""
    s, integ = _strained_moving_bar()
    a_before = integ.state.f / s.mass
    s._f_internal = integ.state.f.copy()
    cut = np.nonzero(np.any([plane_faces(s, z) for z in planes], axis=0))[0]
    s._insert(cut, time=0.0)
    s._split(cut, integ.state.u)
    integ.sync_nodes(resync_forces=True)
    assert s.n_nodes == s.mesh.n_points + 9 * len(planes) and s.n_continuous_pairs == 3 * cut.size
    a_after = integ.state.f / s.mass
    np.testing.assert_allclose(a_after, a_before[:, s.mesh_node], rtol=1e-9, atol=1e-9 * np.abs(a_before).max())
    # the same split with the pairs starting from the insertion traction (the old rule) jumps
    s2, integ2 = _strained_moving_bar()
    s2._continuous = False
    s2._f_internal = integ2.state.f.copy()
    s2._insert(cut, time=0.0)
    s2._split(cut, integ2.state.u)
    integ2.sync_nodes(resync_forces=True)
    jump = np.abs(integ2.state.f / s2.mass - a_before[:, s2.mesh_node]).max()
    assert jump > 1e-2 * np.abs(a_before).max()


def test_mass_scaling_scales_the_corners_so_a_split_keeps_the_scaled_mass():
    from gdem_fracture.stable_dt import mass_scaling, stable_time_step

    s = AdaptiveSystem(bar(), CONCRETE, _law(), _params(penalty=1.0e13))
    m0 = s.mass.sum()
    dt0 = stable_time_step(s).dt_stable
    target = 3.0 * dt0
    info = mass_scaling(s, target, 0.9)
    assert info["added_fraction"] > 0.5
    np.testing.assert_allclose(np.bincount(s.node_of, weights=s._corner_mass), s.mass, rtol=1e-14)
    scaled = s.mass.sum()
    assert scaled == pytest.approx(m0 * (1 + info["added_fraction"]), rel=1e-12)
    assert stable_time_step(s).dt_stable > 2.5 * dt0  # (the Lanczos + contact bound, not the per-node one)
    cut = np.nonzero(plane_faces(s, 0.015))[0]
    s._insert(cut, time=None)
    s._split(cut)
    assert s.n_nodes > s.mesh.n_points and s.mass.sum() == pytest.approx(scaled, rel=1e-14)


def test_an_intrinsic_interface_on_a_plane_splits_at_once_and_dissipates_G_c_times_its_area():
    """An intrinsic law on pre-designated faces (``bonded``): the plane's vertices are split from
    the start (nothing else ever is), the stable-step estimate leaves the faces' law state alone,
    and a bar pulled apart on the plane dissipates G_c x its cross-section (linear softening:
    G_c = sigma_c delta_c / 2, exact) with its ledger closed."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import NodalVelocity
    from gdem_fracture.loads.time_functions import ConstantFunction, SmoothRampFunction
    from gdem_fracture.stable_dt import stable_time_step

    mesh = structured_box((2, 2, 10), (0.01, 0.01, 0.05))
    law = constitutive.get_law("linear_softening")
    params = dict(sigma_c=3.0e6, delta_c=2.0e-5, beta=1.0, kappa=1.0, stiffness=6.0e12, penalty=6.0e12)
    probe = AdaptiveSystem(mesh, CONCRETE, _law(), _params())
    mid = plane_faces(probe, 0.025)
    s = AdaptiveSystem(mesh, CONCRETE, law, params, bonded=mid)
    assert s.n_bonded == 8 and s.n_nodes == mesh.n_points + 9 and pieces(s) == 2
    assert not s.candidate.any()
    state = s.state_old.copy()
    dt = 0.9 * stable_time_step(s).dt_stable
    np.testing.assert_array_equal(s.state_old, state)
    z = mesh.points[:, 2]
    top, bottom = np.nonzero(z > 0.05 - 1e-9)[0], np.nonzero(z < 1e-9)[0]
    loads = [NodalVelocity("top", top, np.array([0, 1, 2]), np.array([0.0, 0.0, 1.0]),
                           SmoothRampFunction(0.2, 2.0e-5)),
             NodalVelocity("bottom", bottom, np.array([0, 1, 2]), np.zeros(3), ConstantFunction(0.0))]
    integ = ExplicitIntegrator(s, [], loads, dt)
    worst = 0.0
    for k in range(1, 151):
        integ.advance_to(k * 2.0e-6)
        led = integ.measure()
        if integ.state.time > 2.0e-5:
            worst = max(worst, abs(led.residual) / led.largest)
    assert s.n_nodes == mesh.n_points + 9  # nothing inserted or split during the run
    assert np.all(s.state_old[s._damage_index][:, s.live] == 1.0)
    G_c = 0.5 * params["sigma_c"] * params["delta_c"]
    assert led.bond_dissipated == pytest.approx(G_c * 0.01 * 0.01, rel=1e-9)
    assert worst < 1e-3


def test_the_front_vertex_traction_of_a_uniform_stress_is_the_stress_on_the_plane():
    """adaptive.front: at a vertex inside the body that a plane of faces splits, the traction the
    vertex would start from (its force balance over the plane's tributary area) is sigma . n when
    the stress is uniform (the divergence theorem on each side's fan of tets); the face's current
    frame at rest is its reference frame (normal out of the owner, first-edge axis)."""
    from gdem_fracture.adaptive.front import vertex_tractions
    from gdem_fracture.integrator import ExplicitIntegrator

    mesh = structured_box((3, 3, 4), (0.03, 0.03, 0.04))
    s = AdaptiveSystem(mesh, CONCRETE, _law(), _params())
    eps = np.array([[1.0e-4, 2.0e-5, -1.0e-5], [2.0e-5, -3.0e-5, 4.0e-5], [-1.0e-5, 4.0e-5, 5.0e-5]])
    integ = ExplicitIntegrator(s, [], [], 1.0e-8)
    integ.state.u[:] = (s.reference.T @ eps.T).T
    integ.compute_forces()
    lam, mu = lame(CONCRETE.young_modulus, CONCRETE.poisson_ratio)
    sigma = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    plane = plane_faces(s, 0.02)
    s.front[:] = plane
    vertex_tractions(np.nonzero(plane)[0], s.front, s._front_row, s.topology.corners, s.topology.vertices, s.topology.vertex_ptr,
                     s.topology.vertex_corner, s.node_of, s._f_exp, s._corner_mass, s._front_offset, s._front_side,
                     s._front_weight, s.reference, integ.state.u, s._tvert, s._von)
    pts = mesh.points[s.topology.vertices]  # (nf, 3, 3)
    interior = (pts[..., 0] > 1e-9) & (pts[..., 0] < 0.03 - 1e-9) & (pts[..., 1] > 1e-9) & (pts[..., 1] < 0.03 - 1e-9)
    from gdem_fracture.adaptive.continuity import face_frames

    co = s.topology.corners
    n_now, a_now, b_now = face_frames(s.reference, integ.state.u, s.node_of[co[:, 0, :]], s.node_of[co[:, 1, :]])
    rest = face_frames(s.reference, 0.0 * integ.state.u, s.node_of[co[:, 0, :]], s.node_of[co[:, 1, :]])
    np.testing.assert_allclose(rest[0], s.face_normal, atol=1e-14)
    np.testing.assert_allclose(rest[1], s.face_axis, atol=1e-14)
    checked = 0
    for b in np.nonzero(plane)[0]:
        want = sigma @ s.face_normal[b]  # the force per reference area across the plane (small strain)
        for i in range(3):
            if interior[b, i]:
                assert s._von[b, i] == 1
                tn, t1, t2 = s._tvert[b, i]
                got = tn * n_now[b] + t1 * a_now[b] + t2 * b_now[b]  # back from the face's current frame
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(sigma).max())
                checked += 1
    assert checked >= 8
    assert not s._von[~plane].any()


@pytest.mark.parametrize("how", ["one", "two", "plane", "random", "all"])
def test_a_vertex_of_20_plus_tets_splits_into_its_connected_groups(how):
    """Pandolfi-Ortiz splitting at a vertex shared by 20+ tets: after cracking 1, 2, a plane's worth,
    a random half or all of the faces around it, the vertex has as many nodes as the tets around it
    form groups connected through its uncracked faces (scipy's connected components), each tet
    corner on its group's node."""
    mesh = structured_box((2, 2, 2), (0.02, 0.02, 0.02))
    s = AdaptiveSystem(mesh, CONCRETE, _law(), _params())
    top = s.topology
    valence = np.diff(top.vertex_ptr)
    v = int(np.argmax(valence))
    assert valence[v] >= 20
    around = np.nonzero((top.vertices == v).any(axis=1))[0]  # interior faces containing v
    rng = np.random.default_rng(7)
    if how == "one":
        cut = around[:1]
    elif how == "two":
        cut = around[[0, len(around) // 2]]
    elif how == "plane":
        cut = around[np.abs(np.abs(s.face_normal[around, 2]) - 1) < 1e-12]
        cut = cut[np.abs(s.face_centroid[cut, 2] - mesh.points[v, 2]) < 1e-12]
    elif how == "random":
        cut = around[rng.random(around.size) < 0.5]
    else:
        cut = around
    s._insert(cut, time=None)
    s._split(cut)
    corners = top.vertex_corner[top.vertex_ptr[v]:top.vertex_ptr[v + 1]]
    tets = corners % s.n_tets
    index = {t: k for k, t in enumerate(tets)}
    keep = [b for b in around if not s.cracked[b]]
    rows = [index[top.pairs[b, 0]] for b in keep]
    cols = [index[top.pairs[b, 1]] for b in keep]
    graph = sp.coo_matrix((np.ones(len(keep)), (rows, cols)), shape=(tets.size, tets.size))
    n_groups, label = connected_components(graph, directed=False)
    nodes = s.node_of[corners]
    assert np.unique(nodes).size == n_groups
    # the same group <=> the same node
    assert np.array_equal(label[:, None] == label[None, :], nodes[:, None] == nodes[None, :])
    expected = {"one": 1, "all": tets.size, "plane": 2}
    if how in expected:
        assert n_groups == expected[how]


def _element_path(s, u):
    """The tets' nodal forces, stresses and corner forces of system ``s`` at u by the element
    kernel on the exploded corners (the path of co-rotated kinematics)."""
    from gdem_fracture.kernels import continuum as ck

    T = s.n_tets
    ue = np.ascontiguousarray(u[:, s.node_of])
    fe = np.zeros((3, 4 * T))
    sig = np.zeros((6, T))
    energy = np.zeros(T)
    element_forces(ue, fe, s.geometry.grad, s.geometry.volume, s.lam, s.mu, False, energy, sig)
    f = np.zeros((3, s.n_nodes))
    ck.scatter_sum(fe, s.indptr, s.members, f)
    return f, sig, fe, float(energy.sum())


def test_small_strain_tets_take_the_assembled_stiffness_equal_to_the_element_kernel_through_splits():
    """Small strain: the adaptive system's tets act through the assembled stiffness f = -K u,
    rebuilt at each split, and compute the stresses (the insertion check's) and corner forces (the
    front vertex check's) for the tets that need them only. Against the element kernel on the
    exploded corners: forces and energy to round-off, stresses and corner forces bitwise, before
    and after a plane of faces is inserted and its vertices split."""
    mesh = bar()
    s = AdaptiveSystem(mesh, CONCRETE, _law(), _params(), corotational=False)
    assert s.assembled
    rng = np.random.default_rng(3)
    for stage in ("whole", "split"):
        if stage == "split":
            cut = np.nonzero(plane_faces(s, 0.015))[0]
            s._insert(cut, time=None)
            s._split(cut)
            s.new_parent = np.zeros(0, dtype=np.int64)
            assert s.n_nodes > mesh.n_points and s._any_front and s._front_tets.size
        u = 1.0e-5 * rng.standard_normal((3, s.n_nodes))
        f = np.zeros((3, s.n_nodes))
        strain, _, _ = s._internal(u, f, np.zeros(s.n_tets), commit=True)
        f_ref, sig_ref, fe_ref, e_ref = _element_path(s, u)
        scale = np.abs(f_ref).max()
        # the inserted faces' forces are in f too: take them out by the same kernel
        if s.live.size:
            from gdem_fracture.kernels.cohesive_faces import scatter_face_forces
            s._module.cohesive_forces(s.reference, u, s.node_of, s.topology.corners, s.face_area, s.live, s._params,
                                      s._pfield, s.state_old, s.state_new.copy(), s._fq, s._eb, False)
            scatter_face_forces(s.node_of, s.topology.corners, s.live, s._fq, f_ref)
        assert np.abs(f - f_ref).max() < 1e-12 * scale
        assert strain == pytest.approx(e_ref, rel=1e-12)
        c = s._check_tets
        assert c.size and np.array_equal(s._sig[:, c], sig_ref[:, c])
        if s._any_front:
            T = s.n_tets
            cols = (np.arange(4)[:, None] * T + s._front_tets[None, :]).ravel()
            assert np.array_equal(s._f_exp[:, cols], fe_ref[:, cols])
        # the stable step's product: the tets alone
        ft = np.zeros_like(f)
        s.tet_forces(u, ft)
        ft_ref = _element_path(s, u)[0]
        assert np.abs(ft - ft_ref).max() < 1e-12 * scale


def test_the_compiled_block_structure_is_the_numpy_one():
    """kernels.continuum.bsr_structure_of (compiled, from the corner -> node map; the adaptive mode
    rebuilds it at every split) gives the arrays of bsr_structure (numpy, from the cells)."""
    from gdem_fracture.kernels import continuum as ck

    mesh = structured_box((5, 4, 3), (0.05, 0.04, 0.03))
    node_of = np.ascontiguousarray(mesh.tets.T.reshape(-1), dtype=np.int64)
    order = np.argsort(node_of, kind="stable").astype(np.int64)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(node_of, minlength=mesh.n_points))]).astype(np.int64)
    want = ck.bsr_structure(mesh.tets, mesh.n_points)
    got = ck.bsr_structure_of(node_of, mesh.n_points, ptr, order)
    for a, b in zip(want, got):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def test_the_step_bound_of_the_face_contacts_holds_on_the_lighter_side_of_a_crack():
    """stable_dt._bond_row_sums: the contact penalty of a cracked face couples each node pair
    (owner copy q, partner copy p) by k A / 3, whose block's largest frequency is
    k A / 3 (1/m_q + 1/m_p); the Gershgorin rows must bound it on both sides. With the rows on
    the owner's nodes only (as before), a partner copy lighter than its owner was missed: measured
    on the adaptive DCB at 0.667 mm, whose mass scaling then left those nodes unscaled and whose
    energy balance broke in the first 0.1 ms. Checked against the exact largest eigenvalue of
    M^-1 K of the faces' pairs, on a pre-cracked bar where no other face may crack, its owner-side
    copies four times heavier (as mass scaling may leave them)."""
    from gdem_fracture import stable_dt

    mesh = bar()
    probe = AdaptiveSystem(mesh, CONCRETE, _law(), _params(penalty=1.0e14))
    cut = plane_faces(probe, 0.015)
    s = AdaptiveSystem(mesh, CONCRETE, _law(), _params(penalty=1.0e14), precracked=cut,
                       insertable=np.zeros(probe.n_faces, dtype=bool))
    heavy = np.unique(s.node_of[s.topology.corners[s.cracked != 0, 0, :].ravel()])
    s.mass[heavy] *= 4.0
    k = s.contact_stiffness
    assert k > 0
    N = s.n_nodes
    L = np.zeros((N, N))
    co = s.topology.corners
    for b in np.nonzero(s.cracked)[0]:
        for i in range(3):
            q, p = s.node_of[co[b, 0, i]], s.node_of[co[b, 1, i]]
            kk = k * s.face_area[b] / 3.0
            L[q, q] += kk; L[p, p] += kk; L[q, p] -= kk; L[p, q] -= kk
    r = 1.0 / np.sqrt(s.mass)
    w2 = np.linalg.eigvalsh(r[:, None] * L * r[None, :]).max()
    rows = stable_dt._bond_row_sums(s)
    assert (rows / s.mass).max() >= w2 * (1.0 - 1e-12)
