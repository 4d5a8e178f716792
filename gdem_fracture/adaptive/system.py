"""The adaptive system: shared nodes until a face reaches its strength, then a cohesive crack.

``model.kind = "adaptive"``. The mesh runs as the continuum does (shared nodes: the FEM's dofs
and stable step, no bond compliance); every interior face is a potential crack. After each
step's forces, the candidate faces' tractions (mean stress of the two tets, see
``kernels.cohesive_faces``; at the crack front also the traction of the front vertex,
``adaptive.front``) are checked against the extrinsic law's strength; a face at or past it is
*inserted*: it gets the law and its vertices are split where the faces around them no longer
connect the tets (``adaptive.topology``); each node pair starts acting at its split, from the
traction that keeps the forces continuous (``adaptive.continuity``). An intrinsic law instead
sits on pre-designated faces (``bonded``) from the start. A split copies the node's displacement and velocity to the new node and
divides its lumped mass by the tets on each side, so mass and momentum are conserved (to
round-off) and no energy appears: the kinetic energy is unchanged, the tets' strain is
unchanged, and the new faces hold no energy at zero opening.

In small strain the tets act through the assembled stiffness (f = -K u, the continuum mode's
product, in 3x3 node blocks), rebuilt at every split (``kernels.continuum.bsr_structure_of``);
the check's stresses and the front's corner forces are computed for the tets that need them
alone (``tet_element.subset_stresses``, ``subset_corner_forces``). Measured on the 1 mm DCB
before its crack grows: 216 us a step against the continuum's 146 us (one thread). Co-rotated tets take the element kernel on the
exploded corners (gather, element forces with every stress, scatter).

The node count grows at splits: ``n_nodes`` is the current count; ``new_parent`` lists, for the
nodes added since the integrator last synchronised (``ExplicitIntegrator.sync_nodes``), the node
each one copies. Vertices under a load (``pin``) are never split.
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.adaptive.continuity import balancing_tractions, face_frames, separated_pairs
from gdem_fracture.adaptive.front import front_tables, vertex_tractions
from gdem_fracture.adaptive.topology import face_topology, split_vertices
from gdem_fracture.kernels import continuum as ck
from gdem_fracture.kernels.cohesive_faces import face_kernel_module, scatter_face_forces
from gdem_fracture.kernels.tet_element import NO_STRESS, element_forces, subset_corner_forces, subset_stresses
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.particles import TetGeometry
from gdem_fracture.scene import MaterialSpec
from gdem_fracture.systems import Energies, elastic_body, shared_node_surface

#: the columns of the insertion log (results.h5 /insertions)
INSERTION_FIELDS = ("time", "face", "x", "y", "z", "tet_a", "tet_b", "traction_normal", "traction_shear",
                    "mode_mixity", "effective_traction", "strength")


class AdaptiveSystem:
    kind = "adaptive"

    def __init__(self, mesh: TetMesh, material: MaterialSpec, law, law_parameters: dict,
                 corotational: bool = True, precracked: np.ndarray | None = None,
                 insertable: np.ndarray | None = None, check_interval: int = 1, bonded: np.ndarray | None = None):
        """``law``: an extrinsic TractionSeparationLaw (``law.extrinsic``), or an intrinsic one with
        ``bonded`` (n_faces,) bool, the pre-designated faces that carry it from the start (their
        vertices split at once; nothing is inserted later); ``law_parameters``:
        name -> value or (n_faces,) array (per-face fields, face_adjacency order).
        ``precracked`` (n_faces,) bool: faces cracked from the start (a pre-crack: inserted fully
        damaged, so they meet only in the law's contact). ``insertable`` (n_faces,) bool: where
        insertion may happen (default everywhere). ``check_interval``: check every n-th step."""
        self.extrinsic = bool(getattr(law, "extrinsic", False))
        if not self.extrinsic and (bonded is None or not np.any(bonded)) and law.damage_state:
            raise ValueError(f"law '{law.name}' is not extrinsic: it needs the faces it bonds (bonded)")
        # an intrinsic law that never fails (no damage) on no face: nothing is ever inserted
        self.never_fails = not self.extrinsic and (bonded is None or not np.any(bonded))
        elastic_body(self, mesh, material, corotational)
        self.law = law
        self.law_parameters = dict(law_parameters)
        self.geometry = TetGeometry.from_mesh(mesh)
        T = self.n_tets = mesh.n_tets
        self.failure = None
        self.check_interval = max(1, int(check_interval))
        self._calls = 0

        # nodes: the mesh's, growing at splits
        self.node_of = np.ascontiguousarray(mesh.tets.T.reshape(-1), dtype=np.int64)  # corner a*T+t -> node
        self._corner_mass = material.density * np.tile(self.geometry.volume / 4.0, 4)
        self.mass = np.bincount(self.node_of, weights=self._corner_mass, minlength=mesh.n_points)
        self.reference = np.ascontiguousarray(mesh.points.T)
        self.mesh_node = np.arange(mesh.n_points, dtype=np.int64)
        self.new_parent = np.zeros(0, dtype=np.int64)  # nodes added since the last sync
        # small strain: the tets' forces are f = -K u with the assembled stiffness (as the continuum
        # mode's), rebuilt at every split; the stresses of the tets next to candidate faces and the
        # corner forces around the crack front's vertices are computed for those tets alone
        self.assembled = not self.corotational
        self._bsr = None
        self._rebuild_scatter()
        # the exploded corners: u for the element path only; f also in small strain (the front's
        # corner forces are written into it)
        self._u_exp = None if self.assembled else np.zeros((3, 4 * T))
        self._f_exp = np.zeros((3, 4 * T))
        self._energy = np.zeros(T)
        self._no_energy = np.zeros(0)
        self._sig = np.zeros((6, T))
        self.pinned = np.zeros(mesh.n_points, dtype=np.bool_)

        # boundary faces (loads), as the continuum
        self.surface_faces, self.surface_area, self.surface_normal = shared_node_surface(mesh)
        self.surface_nodes = self.surface_faces

        # candidate faces: reference area, normal out of the owner and first-edge axis
        self.topology = top = face_topology(mesh)
        nf = self.n_faces = top.n_faces
        self.n_bonds = 0  # cohesive faces in place (the summary's n_bonds)
        pv = mesh.points[top.vertices]  # (nf, 3, 3)
        self.face_area = top.faces.area
        self.face_normal = np.ascontiguousarray(top.faces.normal)
        e1 = pv[:, 1] - pv[:, 0]
        self.face_axis = np.ascontiguousarray(e1 / np.linalg.norm(e1, axis=1)[:, None])
        self.face_centroid = pv.mean(axis=1)

        # law parameters (scalars; per-face fields) and state (per face and pair)
        self._fields = fields = [q.name for q in law.parameters if np.ndim(law_parameters[q.name]) > 0]
        self._params = np.array([0.0 if q.name in fields else float(law_parameters[q.name])
                                 for q in law.parameters], dtype=np.float64)
        self._pfield = (np.stack([np.asarray(law_parameters[n], dtype=np.float64) for n in fields])
                        if fields else np.zeros((0, 1)))
        self._strength_index = [q.name for q in law.parameters].index(law.strength) if self.extrinsic else -1
        scalar = {k: float(np.max(v)) for k, v in self.law_parameters.items()}
        # the largest stiffness an inserted face has (normal contact, or its secant in shear), N/m^3
        self.contact_stiffness = float(max(law.elastic_stiffness(scalar)))
        ns = len(law.state)
        self.state_old = np.zeros((ns, 3, max(nf, 1)))
        for j, s in enumerate(law.state):
            self.state_old[j] = s.initial
        self.state_new = self.state_old.copy()
        self._ins_index = [law.state_names.index(n) for n in law.insertion_state]
        self._damage_index = law.state_names.index(law.damage_state) if law.damage_state else -1
        self._module = face_kernel_module(law, tuple(fields))

        self.candidate = (np.zeros(nf, dtype=np.uint8) if not self.extrinsic else np.ones(nf, dtype=np.uint8)
                          if insertable is None else np.asarray(insertable, np.uint8).copy())
        self.cracked = np.zeros(nf, dtype=np.uint8)
        # the crack front's vertex check (adaptive.front): tables of the candidate faces
        cand = np.nonzero(self.candidate)[0]
        self._front_row = np.full(nf, -1, dtype=np.int64)
        self._front_row[cand] = np.arange(cand.size)
        (self._front_offset, self._front_side, self._front_weight, self._vface_ptr,
         self._vface) = front_tables(top, mesh, cand)
        self.front = np.zeros(nf, dtype=np.uint8)
        self._any_front = False
        self._front_ids = np.zeros(0, dtype=np.int64)  # the front faces (compact)
        self._front_tets = np.zeros(0, dtype=np.int64)  # the tets around their vertices
        self._tvert = np.zeros((nf, 3, 3))
        self._von = np.zeros((nf, 3), dtype=np.uint8)
        self.live = np.zeros(0, dtype=np.int64)  # inserted faces, in insertion order
        self._margin = np.full(nf, -1.0)
        self._tloc = np.zeros((nf, 3))
        self._fq = np.zeros((0, 9))
        self._eb = np.zeros((0, 2))
        self._f_internal = None  # internal forces before a split (the split corrects f by their change)
        self.insertions: list[tuple] = []  # rows of INSERTION_FIELDS
        self.n_inserted = 0
        self.insertion_energy = 0.0  # J: what the inserted faces held at insertion (the law's energy at zero opening)
        self.n_splits = 0
        self.n_precracked = 0
        # pairs start from the force-balancing traction at their split (adaptive.continuity): lumped laws
        self._continuous = law.quadrature == "lumped" and bool(self._ins_index)
        self.n_continuous_pairs = 0
        if precracked is not None and np.any(precracked):
            idx = np.nonzero(precracked)[0]
            self.n_precracked = int(idx.size)
            self.candidate[idx] = 0
            self._insert(idx, time=None)
            if self._damage_index >= 0:
                self.state_old[self._damage_index, :, idx] = 1.0
                self.state_new[self._damage_index, :, idx] = 1.0
            self._split(idx)
            self.new_parent = np.zeros(0, dtype=np.int64)  # before any integrator: nothing to sync
        self.n_bonded = 0
        if bonded is not None:  # an intrinsic law on pre-designated faces: in place from the start
            idx = np.nonzero(np.asarray(bonded, bool) & (self.cracked == 0))[0]
            self.n_bonded = int(idx.size)
            self._insert(idx, time=None)
            self._split(idx)
            self.new_parent = np.zeros(0, dtype=np.int64)
        # the faces the check visits (candidates only ever drop out) and the tets whose stresses it reads
        self._check_ids = np.nonzero(self.candidate)[0].astype(np.int64)
        self._check_tets = np.unique(self.topology.pairs[self._check_ids].ravel()).astype(np.int64)

    # ------------------------------------------------------------------ nodes
    @property
    def n_nodes(self) -> int:
        return int(self.mass.shape[0])

    @property
    def cells(self) -> np.ndarray:
        """(T, 4) current node of each tet corner."""
        return self.node_of.reshape(4, -1).T.copy()

    def _rebuild_scatter(self):
        order = np.argsort(self.node_of, kind="stable")
        counts = np.bincount(self.node_of, minlength=self.n_nodes)
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.members = order.astype(np.int64)
        if self.assembled:  # the stiffness on the current nodes (the continuum's, before any split)
            indptr, indices, slot = ck.bsr_structure_of(self.node_of, self.n_nodes, self.indptr, self.members)
            vals = np.zeros((9, indices.shape[0]))
            ck.assemble_bsr(slot, self.geometry.grad, self.geometry.volume, self.lam, self.mu, vals)
            self._bsr = (indptr, indices, vals)

    def rescale_masses(self, before: np.ndarray) -> None:
        """After ``self.mass`` was changed in place from ``before`` (mass scaling): every corner of
        a node takes the node's factor, so a later split divides the scaled mass by the tets on each
        side as it divides the physical one."""
        factor = self.mass / before
        self._corner_mass = self._corner_mass * factor[self.node_of]
        self.mass = np.bincount(self.node_of, weights=self._corner_mass, minlength=self.n_nodes)

    def pin(self, nodes) -> None:
        """Never split the vertices of these nodes (they carry a load: splitting would leave the
        load on one side only)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        self.pinned[self.mesh_node[nodes]] = True

    # ------------------------------------------------------------------ forces
    def _internal(self, u, f, energy, commit: bool):
        """f = internal forces (tets, inserted faces); ``commit``: a step's evaluation (the law
        state advances; the tets' stresses are kept for the insertion check of the step).
        Returns (the tets' strain energy, the faces' recoverable, dissipated) when ``energy`` has
        length T (else zeros)."""
        g = self.geometry
        strain = 0.0
        if self.assembled:
            ck.bsr_forces(*self._bsr, u, f)
            if energy.shape[0] != 0:
                strain = float(ck.half_dot(u, f))
            if commit:
                subset_stresses(u, self.node_of, self._check_tets, g.grad, g.volume, self.lam, self.mu, self._sig)
                if self._any_front:
                    subset_corner_forces(u, self.node_of, self._front_tets, g.grad, g.volume, self.lam, self.mu,
                                         self._f_exp)
        else:
            ck.gather(u, self.node_of, self._u_exp)
            element_forces(self._u_exp, self._f_exp, g.grad, g.volume, self.lam, self.mu, self.corotational, energy,
                           self._sig if commit else NO_STRESS)
            ck.scatter_sum(self._f_exp, self.indptr, self.members, f)
            if energy.shape[0] != 0:
                strain = float(energy.sum())
        rec = dis = 0.0
        if self.live.size:
            want = energy.shape[0] != 0
            self._module.cohesive_forces(self.reference, u, self.node_of, self.topology.corners, self.face_area,
                                         self.live, self._params, self._pfield, self.state_old, self.state_new,
                                         self._fq, self._eb, want)
            scatter_face_forces(self.node_of, self.topology.corners, self.live, self._fq, f)
            if want:
                rec, dis = (float(x) for x in self._eb.sum(axis=0))
            if commit and self.state_old.shape[0]:
                ids = self.live
                self.state_old[:, :, ids] = self.state_new[:, :, ids]
        return strain, rec, dis

    def tet_forces(self, u: np.ndarray, f: np.ndarray) -> None:
        """f = the tets' elastic forces alone (no cohesive face, no state advanced): the stable-step
        estimate's product."""
        if self.assembled:
            ck.bsr_forces(*self._bsr, u, f)
            return
        ck.gather(u, self.node_of, self._u_exp)
        g = self.geometry
        element_forces(self._u_exp, self._f_exp, g.grad, g.volume, self.lam, self.mu, self.corotational,
                       self._no_energy, NO_STRESS)
        ck.scatter_sum(self._f_exp, self.indptr, self.members, f)

    def forces(self, u: np.ndarray, f: np.ndarray, with_energy: bool = False) -> Energies | None:
        energy = self._energy if with_energy else self._no_energy
        strain, rec, dis = self._internal(u, f, energy, commit=True)
        if with_energy:
            return Energies(tet_strain=strain, bond_recoverable=rec, bond_dissipated=dis)
        return None

    # ------------------------------------------------------------------ insertion
    def fail_bonds(self, u: np.ndarray, time: float) -> list[tuple]:
        """Check the candidate faces (every ``check_interval``-th call) and insert those at their
        strength; split their vertices. Returns [] (nothing is deleted: the insertions are logged
        in ``insertions``); after a split ``n_nodes`` has grown and ``new_parent`` says how."""
        self._calls += 1
        if not self.extrinsic or self._calls % self.check_interval:
            return []
        # the tets' stresses of this step's forces (element_forces wrote them); at the front, the
        # vertex tractions of this step's element forces
        if self._any_front:
            vertex_tractions(self._front_ids, self.front, self._front_row, self.topology.corners, self.topology.vertices,
                             self.topology.vertex_ptr, self.topology.vertex_corner, self.node_of, self._f_exp,
                             self._corner_mass, self._front_offset, self._front_side, self._front_weight,
                             self.reference, u, self._tvert, self._von)
        n_over = self._module.check_faces(self._sig, self.topology.pairs, self.face_normal, self.face_axis,
                                          self.candidate, self._check_ids, self._params, self._pfield, self._margin, self._tloc,
                                          self.front, self._tvert, self._von)
        if n_over == 0:
            return []
        idx = np.nonzero(self._margin >= 0.0)[0]
        # the internal forces f was built with (this step's topology), for resync_forces after a split
        self._f_internal = np.zeros((3, self.n_nodes))
        self._internal(u, self._f_internal, self._no_energy, commit=False)
        self._insert(idx, time)
        # what the new faces hold at zero opening: t_start^2 / 2K per area for an extrinsic law
        self.insertion_energy += self._face_energy(u, idx)
        self._split(idx, u)
        return []

    def _insert(self, idx, time):
        """Faces ``idx`` get the law: insertion state = their local traction now; no longer candidates."""
        self.candidate[idx] = 0
        self.cracked[idx] = 1
        self._mark_front(idx)
        for j, s in enumerate(self._ins_index):
            self.state_old[s, :, idx] = self._tloc[idx, j][:, None]
            self.state_new[s, :, idx] = self._tloc[idx, j][:, None]
        self.live = np.concatenate([self.live, idx.astype(np.int64)])
        self._fq = np.zeros((self.live.size, 9))
        self._eb = np.zeros((self.live.size, 2))
        self.n_bonds = int(self.live.size)
        if time is None:
            return
        self.n_inserted += int(idx.size)
        tl = self._tloc[idx]
        ts = np.hypot(tl[:, 1], tl[:, 2])
        tot = np.hypot(np.maximum(tl[:, 0], 0.0), ts)
        mix = np.where(tot > 0, ts / np.where(tot > 0, tot, 1.0), 0.0)
        strength = (self._pfield[self._fields.index(self.law.strength)][idx] if self.law.strength in self._fields
                    else np.full(idx.size, self._params[self._strength_index]))
        c = self.face_centroid[idx]
        pr = self.topology.pairs[idx]
        self.insertions.extend(
            (float(time), int(idx[k]), *map(float, c[k]), int(pr[k, 0]), int(pr[k, 1]), float(tl[k, 0]),
             float(ts[k]), float(mix[k]), float(self._margin[idx[k]] + strength[k]), float(strength[k]))
            for k in range(idx.size))

    def _mark_front(self, idx):
        """The candidate faces that share a vertex with faces ``idx`` become front faces."""
        v = np.unique(self.topology.vertices[idx].ravel())
        lo, hi = self._vface_ptr[v], self._vface_ptr[v + 1]
        near = self._vface[np.concatenate([np.arange(a, b) for a, b in zip(lo, hi)])] if v.size else v
        self.front[near] = 1
        self.front &= self.candidate
        self._front_ids = np.nonzero(self.front)[0].astype(np.int64)
        self._any_front = bool(self._front_ids.size)
        # the tets at the front faces' vertices: their corner forces are what the vertex check reads
        self._front_tets = self.tets_at_vertices(self._front_ids)

    def tets_at_vertices(self, faces) -> np.ndarray:
        """The tets around the vertices of ``faces`` (sorted): whose corner forces the front's
        vertex check of those faces reads."""
        top = self.topology
        fv = np.unique(top.vertices[faces].ravel())
        cs = [top.vertex_corner[top.vertex_ptr[x]:top.vertex_ptr[x + 1]] for x in fv]
        return np.unique(np.concatenate(cs) % self.n_tets).astype(np.int64) if cs else np.zeros(0, dtype=np.int64)

    def _split(self, idx, u=None):
        """Split the vertices of faces ``idx`` where their tets no longer connect; with ``u`` (a
        step's displacements, not the pre-crack at construction) the node pairs that separate start
        from the tractions that keep the forces continuous (``adaptive.continuity``)."""
        verts = np.unique(self.topology.vertices[idx].ravel())
        top = self.topology
        before = self.node_of.copy()
        valence = top.vertex_ptr[verts + 1] - top.vertex_ptr[verts]
        parent = np.zeros(int(valence.sum()), dtype=np.int64)
        n_old = self.n_nodes
        n_new = split_vertices(verts, self.node_of, n_old, self.pinned, top.vertex_ptr, top.vertex_corner,
                               top.neighbour, top.pairs, self.cracked, self.n_tets, parent)
        if n_new == 0:
            return
        parent = parent[:n_new]
        self.n_splits += n_new
        self.mass = np.bincount(self.node_of, weights=self._corner_mass, minlength=n_old + n_new)
        self.reference = np.ascontiguousarray(np.concatenate([self.reference, self.reference[:, parent]], axis=1))
        self.mesh_node = np.concatenate([self.mesh_node, self.mesh_node[parent]])
        self.new_parent = np.concatenate([self.new_parent, parent])
        self._rebuild_scatter()
        if u is not None and self._continuous and self.live.size:
            self._start_separated_pairs(np.concatenate([u, u[:, parent]], axis=1), before, n_old, parent)

    def _start_separated_pairs(self, u, before, n_old, parent):
        """The insertion state of the pairs this split separated: the tractions that keep every
        copy's acceleration (``adaptive.continuity``); their energy change is booked as inserted."""
        live = self.live
        co = self.topology.corners[live]
        sep = separated_pairs(co, before, self.node_of)
        if not sep.any():
            return
        N = self.n_nodes
        f = np.zeros((3, N))  # each node's forces without the new pairs: its tets' and the older pairs'
        if self.assembled:  # the stiffness is the new topology's already (_split rebuilt it)
            ck.bsr_forces(*self._bsr, u, f)
        else:
            for d in range(3):
                f[d] = np.bincount(self.node_of, weights=self._f_exp[d], minlength=N)
        k = live.size
        fq = np.zeros((k, 9))
        eb = np.zeros((k, 2))
        self._module.cohesive_forces(self.reference, u, self.node_of, self.topology.corners, self.face_area, live,
                                     self._params, self._pfield, self.state_old, self.state_new.copy(), fq, eb, False)
        qn, pn = self.node_of[co[:, 0, :]], self.node_of[co[:, 1, :]]
        old = (~sep) & (qn != pn)
        for i in range(3):
            on = old[:, i]
            g = fq[on, 3 * i:3 * i + 3].T
            for d in range(3):
                f[d] += np.bincount(qn[on, i], weights=g[d], minlength=N)
                f[d] -= np.bincount(pn[on, i], weights=g[d], minlength=N)
        w = np.repeat(self.face_area[live][:, None] / 3.0, 3, axis=1)
        T = balancing_tractions(f, self.mass, parent, n_old, qn[sep], pn[sep], w[sep])
        rows = np.nonzero(sep.any(axis=1))[0]
        faces = live[rows]
        n, a, b = face_frames(self.reference, u, qn[rows], pn[rows])
        before_e = self._face_energy(u, faces)
        r_of = np.full(k, -1)
        r_of[rows] = np.arange(rows.size)
        kk, ii = np.nonzero(sep)
        fr = r_of[kk]
        local = np.stack([np.einsum("ij,ij->i", T, x[fr]) for x in (n, a, b)])  # (3, m)
        for j, slot in enumerate(self._ins_index):
            self.state_old[slot, ii, live[kk]] = local[j]
        for j, st in enumerate(self.law.state):  # the rest of the pair's state restarts
            if j not in self._ins_index:
                self.state_old[j, ii, live[kk]] = st.initial
        scratch = self.state_old.copy()
        self._module.cohesive_forces(self.reference, u, self.node_of, self.topology.corners, self.face_area,
                                     faces.astype(np.int64), self._params, self._pfield, self.state_old, scratch,
                                     np.zeros((faces.size, 9)), np.zeros((faces.size, 2)), False)
        self.state_old[:, ii, live[kk]] = scratch[:, ii, live[kk]]  # the law's state at zero opening
        self.state_new[:, ii, live[kk]] = self.state_old[:, ii, live[kk]]
        self.insertion_energy += self._face_energy(u, faces) - before_e
        self.n_continuous_pairs += int(kk.size)

    def _face_energy(self, u, faces) -> float:
        """Recoverable energy (J) of faces ``faces`` now (their state unchanged)."""
        if self.law.energy is None:
            return 0.0
        eb = np.zeros((faces.size, 2))
        self._module.cohesive_forces(self.reference, u, self.node_of, self.topology.corners, self.face_area,
                                     faces.astype(np.int64), self._params, self._pfield, self.state_old,
                                     self.state_new.copy(), np.zeros((faces.size, 9)), eb, True)
        return float(eb[:, 0].sum())

    def resync_forces(self, u, f):
        """After a split: f += (internal forces on the new topology) - (the ones f was built with),
        the external and damping parts staying where they were (on unsplit nodes). u, f already
        extended to the new node count."""
        f_int_old = np.zeros_like(f)
        f_int_old[:, :self._f_internal.shape[1]] = self._f_internal
        fresh = np.zeros_like(f)
        self._internal(u, fresh, self._no_energy, commit=False)
        f += fresh - f_int_old
        self._f_internal = fresh

    # ------------------------------------------------------------------ output and checkpoints
    def output_fields(self, u, v):
        """u, v at the tet corners (3, 4T), for field snapshots on the fixed exploded topology
        (cracks show as gaps in ParaView, whatever splits came later)."""
        return u[:, self.node_of], v[:, self.node_of]

    @property
    def output_reference(self) -> np.ndarray:
        return np.ascontiguousarray(self.mesh.points[self.mesh.tets.T.reshape(-1)].T)

    @property
    def output_cells(self) -> np.ndarray:
        return np.arange(4 * self.n_tets, dtype=np.int64).reshape(4, -1).T

    def history(self) -> dict[str, np.ndarray]:
        return {"law_state": self.state_old, "node_of": self.node_of, "candidate": self.candidate,
                "cracked": self.cracked, "live": self.live, "mass": self.mass, "reference": self.reference,
                "mesh_node": self.mesh_node,
                "counters": np.array([self.n_inserted, self.n_splits, self._calls, self.n_continuous_pairs],
                                     dtype=np.int64),
                "insertion_energy": np.array([self.insertion_energy]),
                "insertions": np.array(self.insertions, dtype=float).reshape(len(self.insertions), -1)
                if self.insertions else np.zeros((0, len(INSERTION_FIELDS)))}

    def restore_history(self, data: dict[str, np.ndarray]) -> None:
        self.state_old[...] = data["law_state"]
        self.state_new[...] = data["law_state"]
        self.node_of[...] = data["node_of"]
        self.candidate[...] = data["candidate"]
        self.cracked[...] = data["cracked"]
        self.front[...] = 0
        self._mark_front(np.nonzero(self.cracked)[0])
        self.live = np.asarray(data["live"], dtype=np.int64)
        self.mass = np.asarray(data["mass"], dtype=np.float64)
        self.reference = np.ascontiguousarray(data["reference"])
        self.mesh_node = np.asarray(data["mesh_node"], dtype=np.int64)
        counters = [int(x) for x in data["counters"]] + [0]  # (a checkpoint before the 4th counter)
        self.n_inserted, self.n_splits, self._calls, self.n_continuous_pairs = counters[:4]
        self.insertion_energy = float(data["insertion_energy"][0])
        self.insertions = [tuple(r) for r in data["insertions"]]
        self._fq = np.zeros((self.live.size, 9))
        self._eb = np.zeros((self.live.size, 2))
        self.n_bonds = int(self.live.size)
        self.new_parent = np.zeros(0, dtype=np.int64)
        self._rebuild_scatter()
        self._f_internal = None

    def summary(self) -> dict:
        return {"inserted_faces": self.n_inserted, "bonded_faces": self.n_bonded, "insertion_energy_J": self.insertion_energy, "precracked_faces": self.n_precracked,
                "node_splits": self.n_splits, "pairs_started_continuous": self.n_continuous_pairs, "n_nodes_end": self.n_nodes, "dofs_end": 3 * self.n_nodes,
                "candidate_faces": int(self.candidate.sum())}
