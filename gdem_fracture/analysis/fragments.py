"""Fragments of a particle run with general contact: the connected components of the tets over
the bonds still in place, the contact pairs between them (fragments that were never bonded
colliding), and the same read back from a run folder (issue 15, the projectile scene:
:mod:`gdem_fracture.mesh.projectile`, tests/test_projectile_impact.py)."""
from __future__ import annotations

import numpy as np


def fragment_labels(n_tets: int, bond_tets: np.ndarray, intact: np.ndarray) -> tuple[int, np.ndarray]:
    """(number of fragments, (n_tets,) fragment label of each tet): the connected components of
    the tets over the bonds still in place (``bond_tets`` (n_bonds, 2), ``intact`` (n_bonds,) bool).
    A tet without an intact bond is a fragment of its own."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    b = np.asarray(bond_tets)[np.asarray(intact, bool)]
    g = coo_matrix((np.ones(b.shape[0], np.int8), (b[:, 0], b[:, 1])), shape=(n_tets, n_tets))
    n, labels = connected_components(g, directed=False)
    return int(n), labels.astype(np.int64)


def contact_pairs(gc, u: np.ndarray) -> dict:
    """Every (surface node, surface triangle) pair of the general contact ``gc``
    (:class:`gdem_fracture.contact.GeneralContact` of a particle system) that its narrow phase
    counts as penetrating at displacement ``u`` (3, N): the node behind the triangle (gap < 0, no
    deeper than the skin), inside its projection (barycentric weights >= -BARYCENTRIC_TOL), the
    node's normal opposed to the triangle's (cosine < COS_MAX) -- the tests of
    ``kernels.contact.contact_forces``, for all candidates instead of the one the kernel picks per
    node (pairs seen afresh: no pair history, so the normal test applies to all). The candidates come from the engine's broad phase (``kernels.contact.build_pairs``, built
    here for ``u``; ``gc``'s own pair list is left alone). Returns ``node_tet``, ``face_tet`` (the
    tets of node and triangle), ``gap`` (m), per pair, ``nodes`` (how many distinct nodes
    penetrate) and ``kernel_nodes`` (the nodes ``kernels.contact.contact_forces`` pairs for the same
    candidates without a history: equal to ``nodes`` when this function reads the kernel right)."""
    from gdem_fracture.contact import BARYCENTRIC_TOL, COS_MAX
    from gdem_fracture.kernels import contact as kc

    u = np.ascontiguousarray(u, dtype=np.float64)
    T = gc.system.n_tets
    empty = {"node_tet": np.zeros(0, np.int64), "face_tet": np.zeros(0, np.int64), "gap": np.zeros(0), "nodes": 0,
             "kernel_nodes": 0}
    if gc.snodes.size == 0:
        return empty
    ptr, cand, _ = kc.build_pairs(gc._ref, u, gc.snodes, gc.svert, gc.faces, gc.floc, gc.fvert, 2.0 * gc.skin)
    ns = gc.snodes.size
    paired = np.full(ns, -1, dtype=np.int64)
    kc.contact_forces(gc._ref, u, np.zeros_like(u), gc.snodes, gc.faces, gc.floc, ptr, cand, gc.ka, gc.skin,
                      COS_MAX, BARYCENTRIC_TOL, np.zeros((3, ns)), np.full(ns, -1, dtype=np.int64), np.zeros(ns),
                      np.zeros(ns), paired, np.zeros(ns), np.zeros(ns), 0.0, np.zeros((3, 0)), np.zeros((3, 0)),
                      np.zeros((3, 0)), np.zeros((3, 0)))  # no history: every pair new
    kernel_nodes = int(np.count_nonzero(paired >= 0))
    empty["kernel_nodes"] = kernel_nodes
    x = gc._ref + u
    node = np.repeat(np.arange(gc.snodes.size), np.diff(ptr))
    face = np.asarray(cand, np.int64)
    if face.size == 0:
        return empty
    fx = x[:, gc.faces]  # (3, nf, 3)
    area_vec = np.cross(fx[:, :, 1] - fx[:, :, 0], fx[:, :, 2] - fx[:, :, 0], axis=0)  # (3, nf)
    normal = np.zeros((3, gc.snodes.size))
    for j in range(3):
        np.add.at(normal.T, gc.floc[:, j], area_vec.T)
    nn = np.linalg.norm(normal, axis=0)
    m = normal / np.where(nn > 0, nn, 1.0)
    fn = area_vec / np.linalg.norm(area_vec, axis=0)
    xs = x[:, gc.snodes[node]]
    a, e1, e2 = fx[:, face, 0], fx[:, face, 1] - fx[:, face, 0], fx[:, face, 2] - fx[:, face, 0]
    w = xs - a
    n_f = fn[:, face]
    g = np.einsum("ij,ij->j", w, n_f)
    cos = np.einsum("ij,ij->j", m[:, node], n_f)
    d00, d01, d11 = (np.einsum("ij,ij->j", p, q) for p, q in ((e1, e1), (e1, e2), (e2, e2)))
    d20, d21 = np.einsum("ij,ij->j", w, e1), np.einsum("ij,ij->j", w, e2)
    den = d00 * d11 - d01 * d01
    l1 = (d11 * d20 - d01 * d21) / den
    l2 = (d00 * d21 - d01 * d20) / den
    lmin = np.minimum(np.minimum(1.0 - l1 - l2, l1), l2)
    hit = (g < 0.0) & (g >= -gc.skin) & (cos <= COS_MAX) & (lmin >= -BARYCENTRIC_TOL) & (nn[node] > 0)
    if not hit.any():
        return empty
    return {"node_tet": (gc.snodes[node[hit]] % T).astype(np.int64),
            "face_tet": (gc.faces[face[hit], 0] % T).astype(np.int64), "gap": g[hit],
            "nodes": int(np.unique(node[hit]).size), "kernel_nodes": int(kernel_nodes)}


def fragment_state(system, u: np.ndarray, plate_tets: np.ndarray, projectile_tets: np.ndarray,
                   min_tets: int = 1) -> dict:
    """The fragments of a particle ``system`` with general contact, now (its bonds' ``active``
    flags, the free surface of ``system.general_contact`` as it stands), at displacement ``u``:

    * ``fragments``: number of connected components of the tets over the bonds in place;
      ``plate_fragments`` / ``projectile_fragments``: of those, the ones in each body (the bodies
      are never bonded to each other); ``plate_fragments_min_tets``: plate fragments of at least
      ``min_tets`` tets; ``largest_plate_fragment_tets``;
    * ``contact_pairs``: penetrating (node, triangle) pairs (:func:`contact_pairs`);
      ``projectile_plate_pairs``; ``fragment_pairs``: pairs between two plate tets in different
      fragments (fragments colliding); ``fragment_pairs_bonded``: of those, how many join two tets
      that were ever bonded (0: the kernel never pairs tets that share a mesh vertex);
      ``colliding_fragment_pairs``: distinct (fragment, fragment) pairs in contact;
    * ``fragment_face_contacts``: deleted bonds between two plate fragments whose faces overlap now
      (a partner node behind the owner face's current plane): former neighbours in contact through
      the bond law's compression contact, which the general contact leaves to it;
    * ``labels`` (n_tets,) each tet's fragment, ``pairs``: the :func:`contact_pairs` dict."""
    b = system.assembly.bonds
    T = system.n_tets
    n, lab = fragment_labels(T, b.tets, system.active.astype(bool))
    in_plate = np.zeros(T, bool)
    in_plate[plate_tets] = True
    in_proj = np.zeros(T, bool)
    in_proj[projectile_tets] = True
    plate_labels, plate_sizes = np.unique(lab[in_plate], return_counts=True)
    cp = contact_pairs(system.general_contact, u)
    a, f = cp["node_tet"], cp["face_tet"]
    pp = in_plate[a] & in_plate[f]
    frag = pp & (lab[a] != lab[f])
    bonded = {(int(min(p, q)), int(max(p, q))) for p, q in b.tets}
    ever = sum((int(min(p, q)), int(max(p, q))) in bonded for p, q in zip(a[frag], f[frag]))
    couples = {(int(min(lab[p], lab[q])), int(max(lab[p], lab[q]))) for p, q in zip(a[frag], f[frag])}
    # fragments touching their former neighbours: a deleted bond between two plate fragments whose
    # faces overlap (a node pair closed past the owner face's current plane: the bond law's own
    # compression contact, [failure] contact = true, pushes them apart)
    bt = np.asarray(b.tets)
    gone = np.flatnonzero((system.active == 0) & in_plate[bt[:, 0]] & in_plate[bt[:, 1]]
                          & (lab[bt[:, 0]] != lab[bt[:, 1]]))
    face_touch = 0
    if gone.size:
        ref = system.reference
        x = ref + u
        q, pn = b.nodes[gone, 0, :], b.nodes[gone, 1, :]
        xq, rq = x[:, q], ref[:, q]  # (3, k, 3)
        c = np.cross(xq[:, :, 1] - xq[:, :, 0], xq[:, :, 2] - xq[:, :, 0], axis=0)
        cr = np.cross(rq[:, :, 1] - rq[:, :, 0], rq[:, :, 2] - rq[:, :, 0], axis=0)
        sgn = np.sign(np.einsum("ik,ki->k", cr, np.asarray(b.normal)[gone]))
        normal = c * (sgn / np.linalg.norm(c, axis=0))[None, :]
        dn = np.einsum("ikj,ik->kj", x[:, pn] - xq, normal)
        face_touch = int(np.count_nonzero((dn < 0.0).any(axis=1)))
    return {"fragments": n, "plate_fragments": int(plate_labels.size),
            "projectile_fragments": int(np.unique(lab[in_proj]).size),
            "plate_fragments_min_tets": int(np.count_nonzero(plate_sizes >= min_tets)),
            "largest_plate_fragment_tets": int(plate_sizes.max()) if plate_sizes.size else 0,
            "contact_pairs": int(a.size), "contact_nodes": cp["nodes"], "kernel_contact_nodes": cp["kernel_nodes"],
            "projectile_plate_pairs": int(np.count_nonzero((in_proj[a] & in_plate[f]) | (in_plate[a] & in_proj[f]))),
            "plate_plate_pairs": int(np.count_nonzero(pp)), "fragment_pairs": int(np.count_nonzero(frag)),
            "fragment_pairs_bonded": int(ever), "colliding_fragment_pairs": len(couples),
            "fragment_face_contacts": face_touch, "pairs": cp,
            "labels": lab}


def state_from_run(system, run_dir, snapshot: int = -1, min_tets: int = 2) -> dict:
    """:func:`fragment_state` of a finished run of a projectile scene, read from its folder: the
    field snapshot ``snapshot`` (``fields/NNNNN.h5``, default the last) and the deletion log of
    ``results.h5`` (the bonds deleted up to the snapshot's time are taken out of ``system``, a
    freshly built system of the same scenario, and its general contact's free surface rebuilt; called
    again on the same system with a later snapshot, it takes out the bonds deleted since).
    Adds ``time_s`` and the projectile's mass-weighted mean velocity ``projectile_velocity_m_s``."""
    from pathlib import Path

    import h5py

    run_dir = Path(run_dir)
    from gdem_fracture.output.field_snapshots import read_snapshot, snapshot_names

    names = snapshot_names(run_dir)
    if not names:
        raise FileNotFoundError(f"{run_dir}: no field snapshots (set [output] field_interval)")
    t, a = read_snapshot(run_dir, names[snapshot])
    u = np.ascontiguousarray(a["displacement"].T)
    v = np.ascontiguousarray(a["velocity"].T)
    with h5py.File(run_dir / "results.h5", "r", locking=False) as f:
        if "deletions" in f:
            times, bonds = f["deletions/time"][...], f["deletions/bond"][...].astype(np.int64)
        else:
            times, bonds = np.zeros(0), np.zeros(0, np.int64)
    gone = bonds[times <= t]
    n_gone = int(gone.size)
    gone = gone[system.active[gone] != 0]  # those not deleted yet in ``system`` (a second call: the new ones)
    b = system.assembly.bonds
    ft = system.assembly.face_table
    system.active[gone] = 0
    for side in (0, 1):
        tt, fa = b.tets[gone, side], b.faces[gone, side]
        if system.contact.shape[1]:
            system.contact[fa, tt] = ft.coef[fa, tt]
        ft.coef[fa, tt] = 0.0
    system.general_contact.surface_changed()
    g = system.mesh.groups
    out = fragment_state(system, u, g["plate"].entities, g["projectile"].entities, min_tets=min_tets)
    T = system.n_tets
    nodes = (np.arange(4)[:, None] * T + g["projectile"].entities[None, :]).ravel()
    m = system.mass[nodes]
    out["time_s"] = t
    out["projectile_velocity_m_s"] = (v[:, nodes] * m).sum(axis=1) / m.sum()
    out["bonds_deleted"] = n_gone
    return out



FRAGMENT_COLUMNS = ("fragments", "plate_fragments", "projectile_fragments", "contact_pairs", "projectile_plate_pairs",
                    "plate_plate_pairs", "fragment_pairs", "fragment_pairs_bonded", "colliding_fragment_pairs",
                    "fragment_face_contacts", "contact_nodes_mismatch", "plate_fragments_min_tets",
                    "projectile_penetration_m", "plate_penetration_m")


def _recorder_base():
    from gdem_fracture.recording import SeriesRecorder

    return SeriesRecorder


class FragmentRecorder(_recorder_base()):
    """The series ``fragments`` of a projectile scene (groups ``plate`` and ``projectile``): per output
    step the largest value of each of ``FRAGMENT_COLUMNS`` (:func:`fragment_state`, plus the ball's and
    the plate's deepest pair penetration and whether the pair reading matches the kernel's count)
    over the force evaluations since the last output step: every ``every``-th evaluation (through the
    general contact's ``forces``; the run itself is unchanged), or with ``every`` = 0 only at the
    output steps."""

    name, units = "fragments", "1"

    def __init__(self, every: int = 1):
        self.every = every

    def prepare(self, system):
        self.system = system
        self.plate = system.mesh.groups["plate"].entities
        self.proj = system.mesh.groups["projectile"].entities
        self.row = np.zeros(len(FRAGMENT_COLUMNS))
        self.calls = 0
        if self.every:
            gc = system.general_contact
            original = gc.forces

            def forces(u, f):
                e = original(u, f)
                if self.calls % self.every == 0:
                    self.row = np.maximum(self.row, self.measure(u))
                self.calls += 1
                return e

            gc.forces = forces  # the integrator looks the method up on the object at every evaluation
        return (len(FRAGMENT_COLUMNS),)

    def labels(self):
        return list(FRAGMENT_COLUMNS)

    def measure(self, u):
        s = fragment_state(self.system, u, self.plate, self.proj, min_tets=2)
        cp = s["pairs"]
        in_proj = np.isin(cp["node_tet"], self.proj) | np.isin(cp["face_tet"], self.proj)
        s["projectile_penetration_m"] = float(-cp["gap"][in_proj].min()) if in_proj.any() else 0.0
        s["plate_penetration_m"] = float(-cp["gap"][~in_proj].min()) if (~in_proj).any() else 0.0
        s["contact_nodes_mismatch"] = float(cp["nodes"] != cp["kernel_nodes"])
        return np.array([float(s[k]) for k in FRAGMENT_COLUMNS])

    def sample(self, integ):
        row = np.maximum(self.row, self.measure(integ.state.u))
        self.row = np.zeros(len(FRAGMENT_COLUMNS))
        return row



class ContactWorkRecorder(_recorder_base()):
    """The series ``contact_work`` of a projectile scene (group ``projectile``), (10,): the ball's momentum (N s, 3); the impulse of the general contact on it so far (N s,
    3), by the trapezoidal rule of the velocity-Verlet kicks; the number of force evaluations seen;
    the work of the general contact's forces so far (J, trapezoidal: sum of (F_k + F_k+1) / 2 .
    (u_k+1 - u_k)); its ledger energy now and at the first evaluation (J: the pairs' potential
    plus the energy lost). For a conservative contact work + energy - energy0 = 0."""
    name, units = "contact_work", "SI"

    def prepare(self, system):
        T = system.n_tets
        tets = system.mesh.groups["projectile"].entities
        self.nodes = (np.arange(4)[:, None] * T + tets[None, :]).ravel()
        self.mass = system.mass[self.nodes]
        gc = system.general_contact
        original = gc.forces
        self.sum, self.first, self.last, self.calls = np.zeros(3), None, np.zeros(3), 0
        self.work, self.e, self.e0, self.f_prev, self.u_prev = 0.0, 0.0, None, None, None

        def forces(u, f):
            e = original(u, f)  # the engine's step, untouched
            scratch = np.zeros_like(f)
            gc.peek(u, scratch)  # the same contact forces again, alone
            F = scratch[:, self.nodes].sum(axis=1)
            if self.first is None:
                self.first, self.e0 = F.copy(), e
            else:
                self.work += 0.5 * float(np.sum((self.f_prev + scratch) * (u - self.u_prev)))
            self.sum += F
            self.last, self.e = F, e
            self.f_prev, self.u_prev = scratch, np.array(u)
            self.calls += 1
            return e

        gc.forces = forces  # the integrator looks the method up on the object at every evaluation
        return (10,)

    def labels(self):
        return ["px", "py", "pz", "impulse_x", "impulse_y", "impulse_z", "evaluations", "work_J", "energy_J",
                "energy0_J"]

    def sample(self, integ):
        p = (self.mass * integ.state.v[:, self.nodes]).sum(axis=1)
        impulse = integ.dt * (self.sum - 0.5 * self.first - 0.5 * self.last)
        return np.concatenate([p, impulse, [self.calls, self.work, self.e, self.e0]])


__all__ = ["state_from_run", "contact_pairs", "fragment_labels", "fragment_state", "FragmentRecorder",
           "FRAGMENT_COLUMNS", "ContactWorkRecorder"]
