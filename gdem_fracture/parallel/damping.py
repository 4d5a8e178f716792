"""Local and kinetic damping on a rank of a distributed run (``gdem_fracture.damping``).

Local damping acts on each free dof from that dof's force and velocity alone, so on a rank it
is the serial stage on the nodes the rank owns (its ghosts are masked out like prescribed dofs:
no force, no work booked); each owned node's force is the serial one, bit for bit, and the
ranks' damping work sums to the serial work (another order: round-off). Kinetic damping resets
the velocities when the kinetic energy of the free dofs passes a peak: the rank tests the whole
run's kinetic energy (its owned dofs' sum, summed over the ranks every step: one ``allreduce``),
so every rank resets at the same steps, each booking the kinetic energy its own dofs lose. The sums are taken in another order than one process's,
so a peak within round-off of a tie could be called one step apart (not seen in the tests).
Not on ranks yet: stiffness-proportional damping (it needs the ghosts' velocities) and kinetic
damping's correction (a second force evaluation and sums over the whole run inside the step).
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.damping import Damper


class RankDamper(Damper):
    """The serial :class:`~gdem_fracture.damping.Damper` of a rank: ``own_node()`` says which
    local nodes the rank owns (the adaptive mode's change at its splits), ``comm`` sums the
    kinetic energy."""

    def __init__(self, comm, own_node, system, velocities, dt, inv_m, local=0.0, kinetic=False, version=lambda: 0):
        self.comm, self._own_node, self._version = comm, own_node, version
        super().__init__(system, velocities, dt, inv_m, local=local, kinetic=kinetic)

    def _sync(self, integ):
        """As one process: the arrays restart at every split of the whole run (``version``: the
        adaptive piece's), whether or not this rank's node count changed."""
        if integ.state.f.shape[1] != self.n or self._version() != self._allocated_at:
            self._allocate(integ.velocities, integ.inv_m)

    def _allocate(self, velocities, inv_m):
        self._allocated_at = self._version()
        super()._allocate(velocities, inv_m)
        if self.free.shape[1] != self.n:  # every dof free: an explicit mask, to take the ghosts out
            self.free = np.ones((3, self.n), dtype=np.uint8)
        self.free[:, ~self._own_node()] = 0

    def whole_run(self, energy: float) -> float:
        """The ranks' ``energy`` summed (every rank gets the sum: the same peak test on every rank;
        each books the energy its own dofs lose at a reset)."""
        from mpi4py import MPI

        total = np.zeros(1)
        self.comm.Allreduce(np.array([energy]), total, op=MPI.SUM)
        return float(total[0])

    def own_checkpoint(self, own: np.ndarray) -> np.ndarray:
        """(kinds, 3, m) the last damping forces of the owned nodes ``own`` (local indices)."""
        return self.checkpoint()["f_damping"][:, :, own]
