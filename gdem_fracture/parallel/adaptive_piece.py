"""One rank's piece of an adaptive run (``model.kind = "adaptive"``, small strain) on several ranks.

Replicated topology. Every rank builds the whole scene, so every rank holds the global
:class:`~gdem_fracture.adaptive.system.AdaptiveSystem` ``G``: its faces, the corner -> node map,
the cracked and candidate flags, the inserted faces and their law state. The rank computes with
it only on its piece:

* **tets**: its own (METIS part) plus every tet that shares a mesh vertex with one of them (one
  vertex-neighbour layer). So both tets of every face it owns (a face's owner is the part of its
  first tet) and all tets around each vertex of an own tet are local;
* **nodes**: those of the local tets' corners (global numbers, ascending; a split appends the new
  ones, whose numbers are the largest). A node is owned by the part of the lowest-numbered tet
  around it (as in the continuum), so every tet and every inserted face that acts on an owned node
  is local;
* **forces**: the assembled small-strain stiffness of the local tets (their blocks summed in the
  global tet order, the columns in the global node order) and the local inserted faces, in
  insertion order: on an owned node the serial products, summed in the serial order, bit for bit;
* **the insertion check**: the candidate faces it owns, from the stresses of their two tets and,
  at the crack front, the corner forces of the tets around their vertices (all local), with the
  serial kernels on G's arrays.

Each step the ghosts' displacements come from their owners (``HaloExchange``) and one
``allreduce`` sums the faces over their strength. On a step where any face is (rare: the crack
grows a face or a few at a time), every rank receives every owner's u, v, f and the inserted faces'
law state, then runs the serial insertion and vertex split on G with the same numbers (so every
rank gets the same new nodes) and rebuilds its piece: nodes, masses, ownership, the stiffness and
the exchange lists. That step costs O(whole mesh) on every rank, as the serial split does.

The insertions are G's log (every rank has it; rank 0 writes it); the energy the inserted faces
hold at insertion is booked by rank 0, the tets' strain energy by the owner of each node, a
face's energies by its owner.
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.adaptive.front import vertex_tractions
from gdem_fracture.kernels import continuum as ck
from gdem_fracture.kernels.cohesive_faces import scatter_face_forces
from gdem_fracture.kernels.tet_element import subset_corner_forces, subset_stresses
from gdem_fracture.parallel.domain import Domain, peers
from gdem_fracture.systems import Energies


def tet_holders(cells: np.ndarray, parts: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(tet, rank) pairs, sorted: each tet is held by every part with a tet at one of its
    vertices (its own part included)."""
    cells = np.asarray(cells, dtype=np.int64)
    T = cells.shape[0]
    key = np.unique(cells.ravel() * size + np.repeat(parts, 4))  # (vertex, part) pairs
    v, r = key // size, key % size
    n_vert = int(cells.max()) + 1 if cells.size else 0
    ptr = np.zeros(n_vert + 1, dtype=np.int64)
    np.cumsum(np.bincount(v, minlength=n_vert), out=ptr[1:])
    corner_v = cells.ravel()
    counts = ptr[corner_v + 1] - ptr[corner_v]
    start = np.repeat(ptr[corner_v] - (np.cumsum(counts) - counts), counts)
    rr = r[start + np.arange(int(counts.sum()))]
    tt = np.repeat(np.repeat(np.arange(T), 4), counts)
    pair = np.unique(tt * size + rr)
    return pair // size, pair % size


class AdaptivePiece:
    """Rank ``rank``'s piece of the global small-strain AdaptiveSystem ``G`` (see the module
    docstring): the local system the rank's integrator advances. ``bind`` gives it the
    communicator, the halo exchange and the integrator before the first step."""

    kind = "adaptive"

    def __init__(self, G, parts: np.ndarray, rank: int, size: int):
        if not G.assembled:
            raise NotImplementedError("co-rotated adaptive tets do not run on several ranks yet (small strain does)")
        self.G, self.rank, self.size = G, rank, size
        self.parts = parts
        T = G.n_tets
        top = G.topology
        self._holder_t, self._holder_r = tet_holders(G.mesh.tets, parts, size)
        held = np.zeros(T, dtype=bool)
        held[self._holder_t[self._holder_r == rank]] = True
        self.tets = np.nonzero(held)[0]
        self._multi = np.bincount(self._holder_t, minlength=T)[self._holder_t] > 1  # the pairs that need an exchange
        own_tet = parts == rank
        self._own_face = own_tet[top.pairs[:, 0]]  # a face's owner: the part of its first tet
        self._local_face = held[top.pairs[:, 0]] & held[top.pairs[:, 1]]
        self.check_ids = G._check_ids[self._own_face[G._check_ids]].astype(np.int64)
        self.check_tets = np.unique(top.pairs[self.check_ids].ravel()).astype(np.int64)
        self._corner = (np.arange(4)[:, None] * T + self.tets[None, :]).ravel()  # local a*Tl+i -> global corner
        self._grad = np.ascontiguousarray(G.geometry.grad[:, self.tets])
        self._volume = np.ascontiguousarray(G.geometry.volume[self.tets])
        self.domain = Domain(rank=rank, size=size, kind="adaptive", tets=self.tets, own_tet=own_tet[self.tets],
                             node=np.zeros(0, dtype=np.int64), own_node=np.zeros(0, dtype=bool), system=self)
        self.comm = self.halo = self.integ = None
        self.version = 0  # +1 at every rebuild after a split (the gathers of the node state follow it)
        self._fq = np.zeros((0, 9))
        self._eb = np.zeros((0, 2))
        self.rebuild()

    def __getattr__(self, name):  # the law, the kinematics, the stages' facts: G's
        if name == "G":
            raise AttributeError(name)
        return getattr(self.G, name)

    def bind(self, comm, halo, integ) -> None:
        self.comm, self.halo, self.integ = comm, halo, integ
        self._over, self._over_sum = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)

    # ------------------------------------------------------------------ the piece
    @property
    def n_nodes(self) -> int:
        return int(self.node.size)

    @property
    def insertion_energy(self) -> float:
        """What the inserted faces held at insertion, booked once (by rank 0)."""
        return self.G.insertion_energy if self.rank == 0 else 0.0

    def rebuild(self) -> None:
        """The local nodes, maps, masses, stiffness, faces and exchange lists from G's topology now."""
        G, d = self.G, self.domain
        T, N = G.n_tets, G.n_nodes
        gnodes = G.node_of[self._corner]
        self.node = np.unique(np.concatenate([d.node, gnodes]))  # the old ones keep their place (appended)
        g2l = np.full(N, -1, dtype=np.int64)
        g2l[self.node] = np.arange(self.node.size)
        self.node_of_local = g2l[gnodes]  # local corner a*Tl + i -> local node
        self.node_of_global = g2l[G.node_of]  # global corner -> local node (-1: not on this rank)
        Nl = self.node.size
        # the lowest tet around each node: its corners' (G's corner lists per node, every node has one)
        first = np.minimum.reduceat(G.members % T, G.indptr[:-1])
        owner = self.parts[first]
        self.own_node = owner[self.node] == self.rank
        self.mass = np.ascontiguousarray(G.mass[self.node])
        self.reference = np.ascontiguousarray(G.reference[:, self.node])
        order = np.argsort(self.node_of_local, kind="stable")
        counts = np.bincount(self.node_of_local, minlength=Nl)
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        bp, bi, slot = ck.bsr_structure_of(self.node_of_local, Nl, indptr, order.astype(np.int64))
        vals = np.zeros((9, bi.shape[0]))
        ck.assemble_bsr(slot, self._grad, self._volume, G.lam, G.mu, vals)
        self._bsr = (bp, bi, vals)
        self._own_idx = np.nonzero(self.own_node)[0]
        self.refresh_faces()
        # node n of tet t is needed by every holder of t (only tets with several holders send)
        ht, hr = self._holder_t[self._multi], self._holder_r[self._multi]
        nodes = G.node_of[(np.arange(4)[None, :] * T + ht[:, None]).ravel()]
        recv, send = peers(owner, np.repeat(hr, 4), nodes, self.rank, lambda n: g2l[n])
        d.node, d.own_node, d.recv, d.send = self.node, self.own_node, recv, send

    def refresh_faces(self) -> None:
        """The inserted faces this rank evaluates (both tets local; in insertion order) and the
        front faces it checks (its own), with the tets around their vertices."""
        G = self.G
        self.live = G.live[self._local_face[G.live]].astype(np.int64)
        self._own_live = self._own_face[self.live]
        if self._fq.shape[0] != self.live.size:
            self._fq = np.zeros((self.live.size, 9))
            self._eb = np.zeros((self.live.size, 2))
        self.front_ids = G._front_ids[self._own_face[G._front_ids]].astype(np.int64)
        self.front_tets = G.tets_at_vertices(self.front_ids)

    # ------------------------------------------------------------------ forces
    def forces(self, u, f, with_energy: bool = False):
        """The serial ``AdaptiveSystem.forces`` on the piece: exact on the owned nodes; energies
        of the owned nodes (tets) and faces."""
        G = self.G
        g = G.geometry
        ck.bsr_forces(*self._bsr, u, f)
        strain = 0.0
        if with_energy:
            strain = float(ck.half_dot(np.ascontiguousarray(u[:, self._own_idx]),
                                       np.ascontiguousarray(f[:, self._own_idx])))
        subset_stresses(u, self.node_of_global, self.check_tets, g.grad, g.volume, G.lam, G.mu, G._sig)
        if self.front_tets.size:
            subset_corner_forces(u, self.node_of_global, self.front_tets, g.grad, g.volume, G.lam, G.mu, G._f_exp)
        rec = dis = 0.0
        if self.live.size:
            top = G.topology
            G._module.cohesive_forces(self.reference, u, self.node_of_global, top.corners, G.face_area, self.live,
                                      G._params, G._pfield, G.state_old, G.state_new, self._fq, self._eb, with_energy)
            scatter_face_forces(self.node_of_global, top.corners, self.live, self._fq, f)
            if with_energy:
                rec, dis = (float(x) for x in self._eb[self._own_live].sum(axis=0))
            if G.state_old.shape[0]:
                G.state_old[:, :, self.live] = G.state_new[:, :, self.live]
        if with_energy:
            return Energies(tet_strain=strain, bond_recoverable=rec, bond_dissipated=dis)
        return None

    # ------------------------------------------------------------------ insertion
    def fail_bonds(self, u, time: float) -> list[tuple]:
        """The serial check on the faces this rank owns; a face over its strength anywhere makes
        every rank insert and split (collective). Returns [] (insertions are G's log)."""
        G = self.G
        G._calls += 1
        if not G.extrinsic or G._calls % G.check_interval:
            return []
        top = G.topology
        if self.front_ids.size:
            vertex_tractions(self.front_ids, G.front, G._front_row, top.corners, top.vertices, top.vertex_ptr,
                             top.vertex_corner, self.node_of_global, G._f_exp, G._corner_mass, G._front_offset,
                             G._front_side, G._front_weight, self.reference, u, G._tvert, G._von)
        n_over = G._module.check_faces(G._sig, top.pairs, G.face_normal, G.face_axis, G.candidate, self.check_ids,
                                       G._params, G._pfield, G._margin, G._tloc, G.front, G._tvert, G._von)
        self._over[0] = n_over
        self.comm.Allreduce(self._over, self._over_sum)  # the faces over their strength, on every rank
        if self._over_sum[0] == 0:
            return []
        self._insert_everywhere(time)
        return []

    def _allgather_nodes(self, arrays) -> list[np.ndarray]:
        """Every global node's values of each (3, Nl) array, from the rank that owns it (3, N) each."""
        from mpi4py import MPI

        own = self._own_idx
        send = np.concatenate([np.ascontiguousarray(a[:, own]).ravel() for a in arrays])
        counts = np.asarray(self.comm.allgather(send.size), dtype=np.int64)
        recv = np.empty(int(counts.sum()))
        displs = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.comm.Allgatherv(send, [recv, counts, displs, MPI.DOUBLE])
        nodes = self.comm.allgather(self.node[own])
        N = self.G.n_nodes
        out = [np.zeros((3, N)) for _ in arrays]
        for q, g in enumerate(nodes):
            off = int(displs[q])
            for a in out:
                a[:, g] = recv[off:off + 3 * g.size].reshape(3, g.size)
                off += 3 * g.size
        return out

    def _allgather_law_state(self) -> None:
        """G's law state of every inserted face, from the face's owner (the others' copies of a
        face this rank does not evaluate are stale)."""
        G = self.G
        if not G.state_old.shape[0] or not G.live.size:
            return
        faces = self.live[self._own_live]
        got = self.comm.allgather((faces, G.state_old[:, :, faces]))
        for fs, st in got:
            G.state_old[:, :, fs] = st
            G.state_new[:, :, fs] = st

    def _insert_everywhere(self, time: float) -> None:
        """The serial ``fail_bonds`` after its check, on G with every rank's numbers, then the
        serial ``sync_nodes(resync_forces=True)`` on the whole state; the piece rebuilt from it."""
        G, s = self.G, self.integ.state
        mine = self.check_ids[G._margin[self.check_ids] >= 0.0]
        rows = self.comm.allgather((mine, G._tloc[mine], G._margin[mine]))
        idx = np.concatenate([r[0] for r in rows])
        order = np.argsort(idx)
        idx = idx[order]
        G._tloc[idx] = np.concatenate([r[1] for r in rows])[order]
        G._margin[idx] = np.concatenate([r[2] for r in rows])[order]
        U, V, F = self._allgather_nodes((s.u, s.v, s.f))
        self._allgather_law_state()
        G._f_internal = np.zeros((3, G.n_nodes))
        G._internal(U, G._f_internal, G._no_energy, commit=False)
        G._insert(idx, time)
        G.insertion_energy += G._face_energy(U, idx)
        G._split(idx, U)
        parent = G.new_parent
        G.new_parent = np.zeros(0, dtype=np.int64)
        if parent.size:  # the serial integrator's sync_nodes(resync_forces=True)
            U = np.ascontiguousarray(np.concatenate([U, U[:, parent]], axis=1))
            V = np.ascontiguousarray(np.concatenate([V, V[:, parent]], axis=1))
            F = np.ascontiguousarray(np.concatenate([F, np.zeros((3, parent.size))], axis=1))
            G.resync_forces(U, F)
            self.adopt(U, V, F)
        else:
            self.refresh_faces()

    def adopt(self, U, V, F) -> None:
        """Rebuild the piece from G's topology now and take the whole state (3, N) arrays: every
        local node's u, v, f (ghosts included; owners may have changed at the split)."""
        self.rebuild()
        self.halo.replan(self.domain)
        s, integ = self.integ.state, self.integ
        s.u = np.ascontiguousarray(U[:, self.node])
        s.v = np.ascontiguousarray(V[:, self.node])
        s.f = np.ascontiguousarray(F[:, self.node])
        integ.inv_m = np.where(self.own_node, 1.0 / self.mass, 0.0)
        integ.counted_mass = np.where(self.own_node, self.mass, 0.0)
        self.version += 1

    # ------------------------------------------------------------------ checkpoints
    def own_history(self) -> dict:
        """The law state of the inserted faces this rank owns (global face ids)."""
        faces = self.live[self._own_live]
        return {"faces": faces, "law_state": self.G.state_old[:, :, faces]}
