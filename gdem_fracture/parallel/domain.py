"""One rank's piece of a scene: its own tets, the ghost tets it reads, the exchange plan.

Ownership. METIS gives every tet a part (``partition.partition_tets``); rank r *owns* the tets
of part r and the nodes the serial system would integrate for them:

* particle mode: the four nodes of each own tet (every tet owns its nodes);
* continuum mode: a shared node is owned by the part of the lowest-numbered tet around it.

Ghosts. A rank also holds the tets it must read to compute the complete force on every node it
owns: in the particle mode the partners of its tets across their bonds (one layer of face
neighbours); in the continuum every tet around an owned node. The rank's system is the serial
system (``ParticleSystem`` / ``ContinuumSystem``, unchanged compiled kernels) built on the
sub-mesh of own + ghost tets, *in the global order of the tets and of the points*. That order is
what makes the run bitwise the serial one:

* a bond's owner is its lower-numbered tet (``face_adjacency``) and its pairs follow the owner's
  face: the same in the sub-mesh, so every bond sees the same frame and the same numbers;
* every force on an owned node is the same products summed in the same order: the particle
  mode's kernels gather per tet (no sum across tets), the continuum's scatter sums a node's
  corners in corner order (local corner, then tet), which the sub-mesh keeps.

Each step the ghosts' displacements are received from their owners (the nodes of the ghost tets
that this rank does not own); nothing else crosses ranks inside a step. The per-bond law
parameters (random fields, regions), the tets' materials (``[[bodies]]``) and the lumped masses
(scaled or not) are taken from the global system, never re-drawn.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gdem_fracture.mesh.tet_mesh import TetMesh


@dataclass
class Domain:
    """Rank ``rank`` of ``size``: the local system and how it maps to the global one."""

    rank: int
    size: int
    kind: str  # "particles" | "continuum" | "adaptive"
    tets: np.ndarray  # (Tl,) global ids of the local tets, ascending
    own_tet: np.ndarray  # (Tl,) bool: tets of this part
    node: np.ndarray  # (Nl,) global node of each local node
    own_node: np.ndarray  # (Nl,) bool: nodes this rank integrates and reports
    recv: list = field(default_factory=list)  # [(peer, local nodes)] ghosts' displacements from their owner
    send: list = field(default_factory=list)  # [(peer, local nodes)] own nodes a peer holds as ghosts
    system: object = None  # the local system (serial class, sub-mesh)
    bonds: np.ndarray | None = None  # particles: (nbl,) global bond of each local bond

    @property
    def n_own_tets(self) -> int:
        return int(self.own_tet.sum())

    def halo_bytes(self) -> int:
        """Bytes this rank receives per step (3 doubles per ghost node)."""
        return int(sum(24 * n.size for _, n in self.recv))


def _sub_mesh(mesh: TetMesh, tets: np.ndarray) -> tuple[TetMesh, np.ndarray]:
    """The sub-mesh of ``tets`` (ascending global ids), its points renumbered in their global order;
    returns (mesh, global point of each local point)."""
    cells = mesh.tets[tets]
    points = np.unique(cells)
    local = np.searchsorted(points, cells)
    return TetMesh(points=mesh.points[points], tets=local.astype(np.int64), groups={},
                   source=f"{mesh.source} (part)"), points


def peers(owner: np.ndarray, needed_by: np.ndarray, nodes: np.ndarray, rank: int, local_of) -> tuple[list, list]:
    """Exchange lists from (node, rank that needs it) pairs: recv from each owner the nodes this
    rank needs and does not own, send to each rank the own nodes it needs; both sorted by global
    node id (so each pair of lists matches element by element)."""
    pairs = np.unique(np.stack([needed_by, nodes], axis=1), axis=0)  # sorted by rank, then node
    pairs = pairs[owner[pairs[:, 1]] != pairs[:, 0]]
    recv, send = [], []
    mine = pairs[pairs[:, 0] == rank, 1]
    for q in np.unique(owner[mine]):
        recv.append((int(q), local_of(mine[owner[mine] == q])))
    theirs = pairs[owner[pairs[:, 1]] == rank]
    for q in np.unique(theirs[:, 0]):
        send.append((int(q), local_of(theirs[theirs[:, 0] == q, 1])))
    return recv, send


def particle_domain(system, parts: np.ndarray, rank: int, size: int) -> Domain:
    """Rank ``rank``'s piece of the global ParticleSystem ``system`` (every rank calls it with
    the same arguments and gets its own piece; no communication)."""
    from gdem_fracture.systems import ParticleSystem

    mesh, T = system.mesh, system.n_tets
    bt = np.asarray(system.assembly.bonds.tets, dtype=np.int64)  # (nb, 2) owner < other
    pa, pb = parts[bt[:, 0]], parts[bt[:, 1]]
    own = np.nonzero(parts == rank)[0]
    ghost = np.concatenate([bt[(pa == rank) & (pb != rank), 1], bt[(pb == rank) & (pa != rank), 0]])
    tets = np.union1d(own, ghost)
    Tl = tets.size
    sub, _ = _sub_mesh(mesh, tets)

    # the local bonds are the global ones between local tets, in the global order
    from gdem_fracture.mesh.checks import face_adjacency

    lpairs, _ = face_adjacency(sub.tets)
    gkey = bt[:, 0] * T + bt[:, 1]
    lkey = tets[lpairs[:, 0]] * T + tets[lpairs[:, 1]]
    gb = np.searchsorted(gkey, lkey)
    if lkey.size and (gb.max() >= gkey.size or np.any(gkey[np.minimum(gb, gkey.size - 1)] != lkey)):
        raise AssertionError("a face of the sub-mesh is no bond of the global mesh")
    params = {k: (np.asarray(v)[gb] if np.ndim(v) > 0 else v) for k, v in system.law_parameters.items()}
    unbonded = system.active[gb] == 0
    local = ParticleSystem(sub, system.material, system.law, params, corotational=system.corotational,
                           failure=system.failure, unbonded=unbonded if unbonded.any() else None,
                           bodies=system.tet_material.take(tets))
    own_tet = parts[tets] == rank
    local.counted_tets = own_tet
    # nodes: local a * Tl + i is global a * T + tets[i]
    a = np.repeat(np.arange(4), Tl)
    node = a * T + np.tile(tets, 4)
    local.mass = np.ascontiguousarray(system.mass[node])
    own_node = np.tile(own_tet, 4)

    # who needs which node: every tet's nodes are needed by its part and by the parts of its
    # face neighbours (they hold it as a ghost)
    gnode_of = lambda t: (np.arange(4)[None, :] * T + t[:, None]).ravel()  # noqa: E731
    t_need = np.concatenate([bt[pa != pb, 0], bt[pa != pb, 1]])
    r_need = np.concatenate([pb[pa != pb], pa[pa != pb]])
    nodes = gnode_of(t_need)
    needed_by = np.repeat(r_need, 4)
    owner_of_node = lambda n: parts[n % T]  # noqa: E731
    g2l = np.full(4 * T, -1, dtype=np.int64)
    g2l[node] = np.arange(node.size)

    class _Owner:  # owner[n] for a global node array, without a (4T,) table
        def __getitem__(self, n):
            return owner_of_node(np.asarray(n))

    recv, send = peers(_Owner(), needed_by, nodes, rank, lambda n: g2l[n])
    return Domain(rank=rank, size=size, kind="particles", tets=tets, own_tet=own_tet, node=node, own_node=own_node,
                  recv=recv, send=send, system=local, bonds=gb)


def continuum_domain(system, parts: np.ndarray, rank: int, size: int) -> Domain:
    """Rank ``rank``'s piece of the global ContinuumSystem ``system``."""
    from gdem_fracture.systems import ContinuumSystem

    mesh = system.mesh
    cells = np.asarray(mesh.tets, dtype=np.int64)
    T, N = cells.shape[0], mesh.n_points
    # a node is owned by the part of the lowest-numbered tet around it
    first = np.full(N, T, dtype=np.int64)
    np.minimum.at(first, cells.ravel(), np.repeat(np.arange(T), 4))
    owner = parts[first]
    # tet t is needed by its part and by the owner of each of its nodes
    holders = np.concatenate([parts[:, None], owner[cells]], axis=1)  # (T, 5)
    local_tet = np.any(holders == rank, axis=1)
    tets = np.nonzero(local_tet)[0]
    sub, points = _sub_mesh(mesh, tets)
    local = ContinuumSystem(sub, system.material, corotational=system.corotational,
                            bodies=system.tet_material.take(tets))
    local.mass = np.ascontiguousarray(system.mass[points])
    own_tet = parts[tets] == rank
    own_node = owner[points] == rank
    local.counted_tets, local.counted_nodes = own_tet, own_node
    g2l = np.full(N, -1, dtype=np.int64)
    g2l[points] = np.arange(points.size)
    # node n of tet t is needed by every holder of t
    nodes = np.repeat(cells, 5, axis=0).reshape(T, 5, 4)  # (T, 5 holders, 4 nodes)
    needed_by = np.broadcast_to(holders[:, :, None], nodes.shape)
    recv, send = peers(owner, needed_by.ravel(), nodes.ravel(), rank, lambda n: g2l[n])
    return Domain(rank=rank, size=size, kind="continuum", tets=tets, own_tet=own_tet, node=points,
                  own_node=own_node, recv=recv, send=send, system=local)


def build_domain(system, parts: np.ndarray, rank: int, size: int) -> Domain:
    """The piece of ``system`` (particles or continuum) that rank ``rank`` of ``size`` holds."""
    if system.kind == "particles":
        return particle_domain(system, parts, rank, size)
    if system.kind == "continuum":
        return continuum_domain(system, parts, rank, size)
    if system.kind == "adaptive":
        from gdem_fracture.parallel.adaptive_piece import AdaptivePiece

        return AdaptivePiece(system, parts, rank, size).domain
    raise NotImplementedError(f"{system.kind} mode does not run on several ranks")


# ---------------------------------------------------------------- checkpoints
def own_history(domain: Domain) -> dict:
    """What this rank contributes to the global system's history (a checkpoint): per bond the law
    state and the active flag of the bonds whose owner tet it owns (global bond ids), per tet the
    bond and contact coefficients of its own tets (global tet ids); adaptive: the law state of the
    inserted faces it owns. Empty for the continuum."""
    if domain.kind == "adaptive":
        return domain.system.own_history()
    if domain.kind != "particles":
        return {}
    sy = domain.system
    owner = np.asarray(sy.assembly.bonds.tets[:, 0], dtype=np.int64)
    mine = domain.own_tet[owner]
    h = sy.history()
    out = {"bonds": domain.bonds[mine], "active": h["active"][mine], "tets": domain.tets[domain.own_tet],
           "bond_coef": h["bond_coef"][:, domain.own_tet]}
    if h["law_state"].shape[0]:
        out["law_state"] = h["law_state"][:, :, mine]
    if h["contact"].shape[1]:
        out["contact"] = h["contact"][:, domain.own_tet]
    return out


def restore_domain_history(domain: Domain, history: dict) -> None:
    """Put the global history (a checkpoint's) into this rank's system: its bonds' law state and
    flags, its tets' bond and contact coefficients where the face has its partner on this rank
    (a ghost's faces towards tets this rank does not hold keep their zero)."""
    if domain.kind != "particles" or not history:
        return
    sy = domain.system
    mine = sy.history()
    paired = (mine["bond_coef"] != 0.0) | (mine["contact"] != 0.0 if mine["contact"].shape[1] else False)
    local = {"active": history["active"][domain.bonds],
             "bond_coef": np.where(paired, history["bond_coef"][:, domain.tets], 0.0),
             "law_state": history["law_state"][:, :, domain.bonds] if mine["law_state"].shape[0]
             else mine["law_state"],
             "contact": np.where(paired, history["contact"][:, domain.tets], 0.0) if mine["contact"].shape[1]
             else mine["contact"]}
    sy.restore_history(local)
