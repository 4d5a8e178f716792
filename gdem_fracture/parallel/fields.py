"""Field snapshots of a run on MPI ranks: each rank writes its own piece, nothing is gathered.

Rank r writes the output points of the tets it owns (``output.field_snapshots``: its piece of
the output mesh once, then u and v at those points per snapshot); rank 0 writes ``fields.xdmf``
over every rank's piece once all have written. The output points are the system's nodes (a
continuum's shared nodes: the ghosts among them take their velocities from their owners first,
their displacements being current) or an adaptive run's tet corners, read through the rank's
current node of each corner. ``Results.fields`` puts the pieces back together: the arrays of a
one-process run, bit for bit (tests/test_mpi.py).
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.output.field_snapshots import write_piece, write_rank_snapshot
from gdem_fracture.output.xdmf import write_xdmf_pieces


class RankFieldRecorder:
    """The :class:`~gdem_fracture.recording.FieldRecorder` of a distributed run (collective: every
    rank constructs it and calls ``write`` at the same output steps)."""

    def __init__(self, comm, rank_run, system, out, every: int, snapshots=()):
        self.comm, self.rank_run, self.out = comm, rank_run, out
        self.rank = comm.Get_rank()
        self.every = int(every)
        self.snapshots: list[tuple[float, str]] = list(snapshots)
        self.pieces: list[tuple[str, int, int]] = []
        if not self.every:
            return
        d = rank_run.domain
        cells = np.asarray(system.output_cells if hasattr(system, "output_cells") else system.cells)
        reference = getattr(system, "output_reference", system.reference)
        own = cells[d.tets[d.own_tet]]
        self.entries = np.unique(own)
        piece = write_piece(out, self.rank, self.entries, np.searchsorted(self.entries, own),
                            reference[:, self.entries].T, reference.shape[1])
        self.pieces = comm.allgather((piece, int(self.entries.size), int(own.shape[0])))
        # the ghosts among the points (continuum, adaptive) need their velocity from their owner
        self._ghost_v = d.kind != "particles"

    def due(self, k: int) -> bool:
        return bool(self.every) and k % self.every == 0

    def write(self, t: float) -> None:
        """Every rank: its piece's u and v now; rank 0: fields.xdmf once all are written."""
        rr = self.rank_run
        s = rr.integ.state
        if self._ghost_v:
            rr.halo.exchange(s.v)  # a ghost's velocity is its owner's (the integrator leaves them as they are)
        nodes = rr.output_nodes(self.entries)
        name = write_rank_snapshot(self.out, len(self.snapshots), self.rank, t, np.ascontiguousarray(s.u[:, nodes].T),
                                   np.ascontiguousarray(s.v[:, nodes].T))
        self.comm.Barrier()  # every rank's file is in place before the index names it
        self.snapshots.append((t, name))
        if self.rank == 0:
            write_xdmf_pieces(self.out / "fields.xdmf", self.pieces, self.snapshots)
