"""General contact among free surfaces: node-to-face penalty contact (the ``[contact]`` section).

Opt-in (a scene without ``contact`` has none). The free surface is

* continuum: the mesh's boundary triangles (shared nodes);
* particles: every tet face without a bond: each tet's own boundary faces and the faces of
  unbonded and deleted bonds (rebuilt when bonds are deleted: :meth:`GeneralContact.surface_changed`);
* adaptive: the mesh's boundary faces and both sides of every inserted face, on the current nodes
  (rebuilt when faces are inserted; where vertices split, a pair of the split node is shared by its
  copies: :meth:`GeneralContact.nodes_split`).

A surface node that is behind a surface triangle of another tet (gap g < 0, |g| <= ``skin``), inside
the triangle's projection, with its normal opposed to the triangle's, is paired with it. The pair
remembers the gap it began at, g0 (the first evaluation that sees the node behind the face), and
the node's stiffness then, k = k_c A_node (A_node: a third of its surface triangles' reference
areas); it pushes the node with f = -k e n, e = min(0, g - g0), and the triangle's nodes with -f by
the barycentric weights of the projection (momentum conserved exactly). A node is never in contact
with a triangle of a tet that has the node's mesh vertex (its own tet; in particle mode the bonded
neighbours' copies of its vertex, and the faces of its deleted bonds, whose compression is the
bond law's contact).

Energy. The pair's potential 1/2 k e^2 is recoverable, and it is zero when the pair begins, however
deep the node already is: a contact first seen at depth (a node that crossed the face within the
step, a node whose normal test flips, a face exposed behind a node by a deletion, a node back
inside the skin) creates no energy. A node that slides onto a neighbouring face keeps its
penetration or less (e_new = max(g_new, e)); one that leaves every face's projection ends its
pair. The potential such a switch or end drops is counted as lost (``energy_lost_J`` in the
summary): the ledger's ``contact`` row is the pairs' potential plus what was lost, so it closes
and the contact never creates energy. The pair history (face, g0, k per node) is kept in
checkpoints (resume is bitwise).

Broad phase: a hashed uniform cell grid (``kernels.contact.build_pairs``), candidates within
2 x skin of a triangle's box, rebuilt when a surface node has moved more than skin / 2 since the
last build (Verlet-list style); the narrow phase runs every step (``kernels.contact.contact_forces``).
Coulomb friction (``friction`` = mu > 0): each pair also carries a tangential spring as stiff as its
normal one, cut back to mu |f_n| when it slides (``kernels.contact.contact_forces``); its energy is
recoverable and the slip's work beyond it is ``friction_dissipated_J`` (in the ledger's ``contact``
row with the pairs' potential and the energy lost). Edge-to-edge contact is not handled
(docs/method.md).
"""
from __future__ import annotations

import math

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.kernels import contact as kc
from gdem_fracture.mesh.checks import FACE_NODES, boundary_faces
from gdem_fracture.scene import ContactSpec

# default penalty k_c = PENALTY_MULTIPLE x E / h (h: the median tet edge): a 10 m/s impact of two
# aluminium blocks penetrates ~0.1 % of h (tests/test_general_contact.py); the step it costs: below
PENALTY_MULTIPLE = 0.25
SKIN_FRACTION = 0.2  # default skin = SKIN_FRACTION x h; also the deepest penetration looked for
COS_MAX = -0.3  # a node's normal and the triangle's must be more than ~107 degrees apart
BARYCENTRIC_TOL = 0.02  # a node just outside every triangle (a convex vertex's gap, a surface's edge) still in contact


def validate(contact, material) -> ContactSpec | None:
    """A Python ``Contact`` checked, its penalty in N/m^3 (``{"multiple_of_E": n, "per_length": h}``
    is n E / h); one InputError line per bad value."""
    if contact is None:
        return None
    if not isinstance(contact, ContactSpec):
        raise InputError(f"contact must be a gdem_fracture.Contact, got {type(contact).__name__}",
                         "pass contact=Contact(penalty=None, skin=None)")
    k = contact.penalty
    if isinstance(k, dict):
        if set(k) != {"multiple_of_E", "per_length"}:
            raise InputError(f"contact penalty table must have the keys multiple_of_E and per_length, got {sorted(k)}",
                             "pass penalty={'multiple_of_E': 10.0, 'per_length': 1.0e-3}")
        k = _positive("penalty multiple_of_E", k["multiple_of_E"], "") * material.young_modulus / \
            _positive("penalty per_length", k["per_length"], "m")
    elif k is not None:
        k = _positive("penalty", k, "N/m^3")
    skin = None if contact.skin is None else _positive("skin", contact.skin, "m")
    mu = contact.friction
    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or mu < 0.0:
        raise InputError(f"contact friction must be a finite number >= 0, got {mu!r}", "pass friction=0.0")
    return ContactSpec(penalty=k, friction=float(mu), skin=skin)


def _positive(key, value, unit):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
        raise InputError(f"contact {key} must be a finite number > 0{' in ' + unit if unit else ''}, got {value!r}",
                         f"pass {key.split()[0]}=<a positive number{' in ' + unit if unit else ''}> or leave it out")
    return float(value)


def tet_size(mesh) -> float:
    """The median edge length of the mesh's tets (m): the h of the defaults."""
    p = mesh.points
    t = mesh.tets
    edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    lengths = np.concatenate([np.linalg.norm(p[t[:, a]] - p[t[:, b]], axis=1) for a, b in edges])
    return float(np.median(lengths))


class GeneralContact:
    """The general-contact stage of one system (attached as ``system.general_contact``)."""

    def __init__(self, system, spec: ContactSpec):
        self.system = system
        self.kind = system.kind
        self.h = tet_size(system.mesh)
        E = system.material.young_modulus
        self.penalty_given = spec.penalty is not None
        self.penalty = float(spec.penalty) if spec.penalty is not None else PENALTY_MULTIPLE * E / self.h
        self.skin = float(spec.skin) if spec.skin is not None else SKIN_FRACTION * self.h
        self.friction = float(spec.friction)
        self.friction_dissipated = 0.0  # work of friction beyond the tangential springs' energy (J)
        self.n_builds = 0
        self.max_penetration = 0.0
        self.active = 0
        self.energy = 0.0
        self.lost = 0.0  # potential dropped at pair switches and ends so far (J)
        self.max_onset_depth = 0.0  # the deepest a pair began at (m)
        self._ref = np.ascontiguousarray(system.reference, dtype=np.float64)
        if self.kind == "adaptive":  # the mesh's boundary faces (the cracked ones are added as they come)
            _, bt, bl = boundary_faces(system.mesh.tets)
            self._boundary = (bl.astype(np.int64), bt.astype(np.int64))
        self.pairs_dropped = 0
        self.surface_changed()

    # ------------------------------------------------------------------ the free surface
    def _free_faces(self):
        """(faces (nf, 3) system nodes, tet (nf,), reference areas (nf,), keys (nf,) ascending: a
        face's name that stays when the surface grows)."""
        s = self.system
        mesh = s.mesh
        if self.kind == "continuum":
            faces, tet, _ = boundary_faces(mesh.tets)
            faces = faces.astype(np.int64)
            key = np.arange(faces.shape[0], dtype=np.int64)
        elif self.kind == "adaptive":  # the boundary faces and both sides of every cracked face, now
            T = s.n_tets
            free = np.zeros((4, T), dtype=bool)
            free[self._boundary] = True
            cracked = np.nonzero(s.cracked)[0]
            if cracked.size:
                c = s.topology.corners[cracked]  # (k, 2, 3) corners a*T + t of each side
                free[(6 - (c // T).sum(axis=2)).ravel(), (c[:, :, 0] % T).ravel()] = True  # face a: opposite corner a
            fa, tet = np.nonzero(free)
            faces = np.ascontiguousarray(s.node_of[FACE_NODES[fa] * T + tet[:, None]], dtype=np.int64)
            key = fa.astype(np.int64) * T + tet
        else:
            T = s.n_tets
            fa, tet = np.nonzero(s.assembly.face_table.coef == 0.0)
            faces = (FACE_NODES[fa] * T + tet[:, None]).astype(np.int64)
            key = fa.astype(np.int64) * T + tet
        p = self._ref[:, faces]  # (3, nf, 3)
        c = np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0], axis=0)
        return faces, tet.astype(np.int64), 0.5 * np.linalg.norm(c, axis=0), key

    def surface_changed(self, pairs=None):
        """Rebuild the free surface (bonds deleted, a checkpoint restored, faces inserted) and force
        a new pair list; the pairs in place go on (their nodes and faces stay on the surface as it
        grows), or ``pairs`` (a :meth:`pair_state`) instead."""
        s = self.system
        if pairs is None:
            pairs = self.pair_state() if hasattr(self, "faces") else None
        if self.kind == "adaptive":  # nodes split: the reference grows
            self._ref = np.ascontiguousarray(s.reference, dtype=np.float64)
            self._n_cracked = s.n_bonds  # the faces carrying the law: they change when faces are inserted
        faces, tet, area, key = self._free_faces()
        self.faces = np.ascontiguousarray(faces)
        self.face_key = key
        self.snodes = np.unique(faces)
        self.floc = np.ascontiguousarray(np.searchsorted(self.snodes, faces), dtype=np.int64)
        self.svert = np.ascontiguousarray(np.asarray(s.mesh_node)[self.snodes], dtype=np.int64)
        self.fvert = np.ascontiguousarray(s.mesh.tets[tet], dtype=np.int64)
        self.node_area = np.bincount(self.floc.ravel(), weights=np.repeat(area / 3.0, 3),
                                     minlength=self.snodes.size)
        self.ka = np.ascontiguousarray(self.penalty * self.node_area)
        self._normal = np.zeros((3, self.snodes.size))
        self._u_build = None
        ns = self.snodes.size
        self._pairs = [(np.full(ns, -1, dtype=np.int64), np.zeros(ns), np.zeros(ns)) for _ in range(2)]
        nf = ns if self.friction > 0.0 else 0  # friction's history: tangential force, face point
        self._slip = [(np.zeros((3, nf)), np.zeros((3, nf))) for _ in range(2)]
        if pairs is not None:
            self.set_pair_state(pairs)

    # ------------------------------------------------------------------ the pair history
    def pair_state(self) -> dict[str, np.ndarray]:
        """The pairs in place by name, not position: their system nodes, face keys, onset gaps and
        stiffnesses (what a checkpoint keeps), with the energy lost so far."""
        face, onset, k = self._pairs[0]
        on = face >= 0
        out = {"node": self.snodes[on], "face_key": self.face_key[face[on]], "onset": onset[on].copy(),
               "stiffness": k[on].copy(), "lost": np.array([self.lost]),
               "max_penetration": np.array([self.max_penetration]), "max_onset_depth": np.array([self.max_onset_depth])}
        if self.friction > 0.0:
            ft, bary = self._slip[0]
            out.update(tangential_force=ft[:, on].copy(), face_point=bary[:, on].copy(),
                       friction_dissipated=np.array([self.friction_dissipated]))
        return out

    def set_pair_state(self, data: dict) -> None:
        """Put back pairs saved by :meth:`pair_state` (onto this free surface)."""
        node = np.asarray(data["node"], dtype=np.int64)
        fkey = np.asarray(data["face_key"], dtype=np.int64)
        i = np.searchsorted(self.snodes, node)
        j = np.searchsorted(self.face_key, fkey)
        ok = (i < self.snodes.size) & (j < self.face_key.size)
        ok[ok] = (self.snodes[i[ok]] == node[ok]) & (self.face_key[j[ok]] == fkey[ok])
        if not ok.all():  # (not seen: a split keeps every copy of a surface vertex on the surface)
            if self.kind != "adaptive":
                raise RuntimeError(f"{int((~ok).sum())} contact pairs name a node or face no longer on the surface")
            self.pairs_dropped += int((~ok).sum())
        i, j = i[ok], j[ok]
        face, onset, k = self._pairs[0]
        face[:] = -1
        onset[:] = 0.0
        k[:] = 0.0
        face[i], onset[i], k[i] = j, np.asarray(data["onset"])[ok], np.asarray(data["stiffness"])[ok]
        if self.friction > 0.0 and "tangential_force" in data:
            ft, bary = self._slip[0]
            ft[:] = 0.0
            bary[:] = 0.0
            ft[:, i], bary[:, i] = np.asarray(data["tangential_force"])[:, ok], np.asarray(data["face_point"])[:, ok]
            self.friction_dissipated = float(np.asarray(data["friction_dissipated"]).ravel()[0])
        self.lost = float(np.asarray(data["lost"]).ravel()[0])
        self.max_penetration = float(np.asarray(data["max_penetration"]).ravel()[0])
        self.max_onset_depth = float(np.asarray(data["max_onset_depth"]).ravel()[0])

    def row_sums(self) -> np.ndarray:
        """(N,) Gershgorin rows of the contact: 4 k_c A_node per node that is or may become a surface
        node (particles: every node, A_node from all three of its tet's faces through it; adaptive: every
        node, A_node from every face of every tet at its vertex, as any of them may crack). A node's own
        pair gives 2 k_c A_node (k_c A_node on it, the same again to the triangle's nodes); as a node of
        the triangles the other body's nodes penetrate (contact is two-way) it gets as much again."""
        s = self.system
        rows = np.zeros(s.n_nodes)
        if self.kind == "continuum":
            rows[self.snodes] = 4.0 * self.ka
            return rows
        T = s.n_tets
        p = self._ref
        node = (lambda corners: corners) if self.kind == "particles" else (lambda corners: s.node_of[corners])
        for fa in range(4):  # every face of every tet, a third of its area to each of its nodes (adaptive:
            idx = node(FACE_NODES[fa][:, None] * T + np.arange(T)[None, :])  # every face may crack) (3, T)
            c = np.cross(p[:, idx[1]] - p[:, idx[0]], p[:, idx[2]] - p[:, idx[0]], axis=0)
            a3 = np.linalg.norm(c, axis=0) / 6.0
            for j in range(3):
                np.add.at(rows, idx[j], 4.0 * self.penalty * a3)
        return rows

    # ------------------------------------------------------------------ the stage
    def _build(self, u):
        self.ptr, self.cand, self.cell = kc.build_pairs(self._ref, u, self.snodes, self.svert, self.faces, self.floc,
                                                        self.fvert, 2.0 * self.skin)
        self._u_build = np.ascontiguousarray(u[:, self.snodes])
        self.n_builds += 1

    def nodes_split(self, u, f_before, parent) -> np.ndarray:
        """After the adaptive system split vertices (new node n_old + i copies node ``parent[i]``;
        u already on the new nodes): a pair of a split node is shared by its copies, on the same
        face from the same onset, each with the pair's stiffness times its share of the copies' areas
        (their forces and energies add up to the pair's); any change of the pairs' energy is counted
        as lost. Returns what f must gain so that it holds this step's contact forces on the new
        surface instead of ``f_before`` (those on the old surface, (3, N_old))."""
        held = self.energy
        parent = np.asarray(parent, dtype=np.int64)
        n_old = f_before.shape[1]
        pairs = self.pair_state()
        per_pair = [k for k, v in pairs.items() if k not in ("lost", "max_penetration", "max_onset_depth",
                                                             "friction_dissipated")]
        node = pairs["node"]
        copies_of = {int(p): [int(p)] for p in np.unique(parent)}
        for i, p in enumerate(parent):
            copies_of[int(p)].append(n_old + i)
        rows, share_of = [], []
        for j, n in enumerate(node):
            for c in copies_of.get(int(n), [int(n)]):
                rows.append(j)
                share_of.append(c)
        rows = np.asarray(rows, dtype=np.int64)
        new = dict(pairs)
        for k in per_pair:
            new[k] = pairs[k][..., rows]
        new["node"] = np.asarray(share_of, dtype=np.int64)
        order = np.argsort(new["node"], kind="stable")
        for k in per_pair:
            new[k] = new[k][..., order]
        self.surface_changed(pairs=new)
        # each copy's share of its pair's stiffness (and friction force): its area over the copies'
        face, onset, k = self._pairs[0]
        on = np.nonzero(face >= 0)[0]
        if on.size:
            nodes = self.snodes[on]
            root = np.where(nodes >= n_old, parent[np.maximum(nodes - n_old, 0)], nodes)
            split_root = np.isin(root, parent)
            if split_root.any():
                a = self.node_area[on]
                total = np.bincount(np.searchsorted(np.unique(root), root), weights=a)
                share = a / total[np.searchsorted(np.unique(root), root)]
                share = np.where(split_root, share, 1.0)
                k[on] *= share
                if self.friction > 0.0:
                    self._slip[0][0][:, on] *= share[None, :]
        f_new = np.zeros((3, u.shape[1]))
        self.energy = self.peek(u, f_new) if self.snodes.size else 0.0
        self.lost += held - self.energy
        f_new[:, :n_old] -= f_before
        return f_new

    def forces(self, u, f) -> float:
        """The contact forces at displacement u added into f, the pairs' history moved on; returns
        the ledger's contact energy (J): the pairs' potential plus the energy lost so far."""
        if self.kind == "adaptive" and self.system.n_bonds != self._n_cracked:
            self.surface_changed()  # faces were inserted (and vertices split) since the last step
        if self.snodes.size == 0:
            return self.lost + self.friction_dissipated
        e, n, deepest, lost, dissipated = self._evaluate(u, f, self._pairs[1], self._slip[1])
        self._pairs.reverse()  # the new history is the current one
        self._slip.reverse()
        self.lost += lost
        self.friction_dissipated += dissipated
        self.energy, self.active = e, n
        if deepest > self.max_penetration:
            self.max_penetration = deepest
        face, onset, _ = self._pairs[0]
        if face.size:
            depth = -float(onset.min())
            if depth > self.max_onset_depth:
                self.max_onset_depth = depth
        return e + self.lost + self.friction_dissipated

    def peek(self, u, f) -> float:
        """The same forces into f without moving the history on (a recorder's second look at the
        state the step left: the same forces the step used); returns the pairs' potential (J)."""
        if self.snodes.size == 0:
            return 0.0
        ns = self.snodes.size
        nf = self._slip[0][0].shape[1]
        return self._evaluate(u, f, (np.zeros(ns, dtype=np.int64), np.zeros(ns), np.zeros(ns)),
                              (np.zeros((3, nf)), np.zeros((3, nf))))[0]

    def _evaluate(self, u, f, out, slip_out):
        if self._u_build is None or kc.max_moved2(u, self.snodes, self._u_build) > (0.5 * self.skin) ** 2:
            self._build(u)
        face, onset, k = self._pairs[0]
        ft, bary = self._slip[0]
        return kc.contact_forces(self._ref, u, f, self.snodes, self.faces, self.floc, self.ptr, self.cand, self.ka,
                                 self.skin, COS_MAX, BARYCENTRIC_TOL, self._normal, face, onset, k, *out,
                                 self.friction, ft, bary, *slip_out)

    def describe(self) -> str:
        return (f"node-to-face penalty contact of the free surfaces, k_c = {self.penalty:.3g} N/m^3, "
                f"skin {self.skin:.3g} m, " + (f"Coulomb friction mu = {self.friction:g}" if self.friction > 0.0
                                                else "frictionless"))

    def summary(self) -> dict:
        return {"penalty_N_per_m3": self.penalty, "penalty_default": not self.penalty_given,
                "penalty_multiple_of_E_per_h": self.penalty * self.h / self.system.material.young_modulus,
                "skin_m": self.skin, "tet_size_m": self.h, "friction": self.friction,
                "surface_nodes": int(self.snodes.size), "surface_faces": int(self.faces.shape[0]),
                "pair_list_builds": self.n_builds, "active_pairs_last": int(self.active), "pairs_dropped": self.pairs_dropped,
                "max_penetration_m": self.max_penetration, "max_penetration_rel": self.max_penetration / self.h,
                "max_onset_depth_m": self.max_onset_depth, "energy_lost_J": self.lost,
                "friction_dissipated_J": self.friction_dissipated}


__all__ = ["GeneralContact", "validate", "tet_size", "PENALTY_MULTIPLE", "SKIN_FRACTION"]
