"""The time loop of one rank of a distributed run (MPI through mpi4py).

Every rank builds the scene the serial way (mesh, global system, loads, mass scaling; the same
numbers on every rank), rank 0 partitions the tets with METIS and broadcasts the parts and the
time step, then each rank keeps its piece (:mod:`gdem_fracture.parallel.domain`) and advances
it with the serial :class:`~gdem_fracture.integrator.ExplicitIntegrator` (the compiled kernels
unchanged), taking the step a one-process run would:

* the staged step: before each force evaluation the ghost nodes' displacements are received
  from their owners (non-blocking sends and receives of each neighbour's nodes, then a wait);
* the fused sweep (particles, where the scene's stages allow it): each sweep first runs the
  blocks of tets whose nodes a neighbour holds, posts their sends and the ghosts' receives,
  sweeps the other blocks while the messages travel, then waits
  (``kernels.fused.FusedStepper._run_split``; no deep passes, each step needs the halo).

The forces on the nodes a rank owns are then the serial run's, bit for bit, and so are their
velocities and displacements (the fused ranks: those of the one-process fused run).

Ledger: each rank counts its own tets, nodes, loads and the bonds whose owner tet it owns;
rank 0 sums them (``reduce_ledger``), so the energies equal the serial run's to round-off (the
sums are taken in another order). A bond that crosses ranks is evaluated on both sides from the
same numbers, so both delete it at the same step; it is logged once, by the rank of its owner
tet (``rows``).

Gathers on rank 0 (:class:`NodeGather`, one buffer-based ``Gatherv`` per call): the whole state
(``gather_state``: for a recorder that does not say what it reads; field snapshots and
checkpoints are written by every rank instead) or only chosen nodes of u, v, f (the record stage:
what the recorders read), each node's values from the rank that owns it, placed at its global
index, so rank 0's sums over them are a one-process run's.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from gdem_fracture.integrator import ExplicitIntegrator, Ledger
from gdem_fracture.loads.nodal import NodalTraction, NodalVelocity
from gdem_fracture.parallel.domain import Domain, build_domain

#: Ledger fields summed over ranks (the rest: momentum and impulse, also summed, and ``largest``)
_SUMMED = tuple(f.name for f in dataclasses.fields(Ledger) if f.name not in ("impulse", "momentum", "largest"))


class HaloExchange:
    """Receive the ghost nodes' displacements from their owners (one message per neighbour and
    direction, posted together, then waited for).

    ``exchange(u)`` does it at once (the staged step, before each force evaluation); the fused
    step splits it (``start`` after sweeping the blocks a neighbour reads, ``finish`` after the
    others: ``kernels.fused.FusedStepper._run_split``), on u in the mesh's own layout or the
    padded one (row length S, ``kernels.fused.slot_stride``)."""

    def __init__(self, comm, domain: Domain):
        self.comm = comm
        self.n_exchanges = 0
        self.wait_s = 0.0  # time spent in the wait for the messages (s, summed)
        self._reqs: list = []
        from mpi4py import MPI

        self._waitall = MPI.Request.Waitall
        self._testall = MPI.Request.Testall
        self.replan(domain)

    def replan(self, domain: Domain) -> None:
        """Take ``domain``'s exchange lists (again: the adaptive mode's change at a split)."""
        self.recv = [(q, idx, np.empty((3, idx.size))) for q, idx in domain.recv]
        self.send = [(q, idx, np.empty((3, idx.size))) for q, idx in domain.send]
        self.bytes_per_exchange = sum(b.nbytes for _, _, b in self.recv)
        self._rows = domain.node.size // 4 if domain.kind == "particles" else None  # T: node a*T + t
        self._own_tet = domain.own_tet
        self._layouts: dict = {}

    def _layout(self, S):
        """The (recv, send) node indices in a layout of row length S (None: the mesh's own)."""
        T = self._rows
        if S is None or S == T:
            return [i for _, i, _ in self.recv], [i for _, i, _ in self.send]
        if S not in self._layouts:
            self._layouts[S] = tuple([i + (i // T) * (S - T) for _, i, _ in lst] for lst in (self.recv, self.send))
        return self._layouts[S]

    def start(self, u: np.ndarray, S: int | None = None) -> None:
        """Post the receives of the ghosts and the sends of the own nodes the neighbours hold."""
        recv_idx, send_idx = self._layout(S)
        self._reqs = [self.comm.Irecv(buf, source=q, tag=17) for q, _, buf in self.recv]
        for (q, _, buf), idx in zip(self.send, send_idx):
            np.take(u, idx, axis=1, out=buf)
            self._reqs.append(self.comm.Isend(buf, dest=q, tag=17))

    def progress(self) -> None:
        """Let MPI move the posted messages on (a test that does not wait)."""
        if self._reqs:
            self._testall(self._reqs)

    def finish(self, u: np.ndarray, S: int | None = None) -> None:
        """Wait for the messages and put the ghosts' displacements into u."""
        t0 = time.perf_counter()
        self._waitall(self._reqs)
        self.wait_s += time.perf_counter() - t0
        self._reqs = []
        for (_, _, buf), idx in zip(self.recv, self._layout(S)[0]):
            u[:, idx] = buf
        self.n_exchanges += 1

    def exchange(self, u: np.ndarray) -> None:
        self.start(u)
        self.finish(u)

    def blocks(self, load_tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Particle mode, the fused step's order: (the blocks of ``kernels.fused.BLOCK`` tets that
        hold a node a neighbour reads or one of ``load_tets``, the other blocks with own tets);
        blocks of ghosts only are not swept (their nodes are received)."""
        from gdem_fracture.kernels.fused import BLOCK

        T = self._rows
        sent = np.concatenate([i % T for _, i, _ in self.send] + [np.asarray(load_tets, dtype=np.int64)])
        first = np.unique(sent // BLOCK)
        own = np.unique(np.nonzero(self._own_tet)[0] // BLOCK)
        return first.astype(np.int64), np.setdiff1d(own, first).astype(np.int64)


class NodeGather:
    """Rank 0 receives chosen global nodes of this rank's state arrays from the ranks that own them.

    ``nodes``: {array name: the sorted global nodes rank 0 wants (None: every node)} (the same on
    every rank); an array left out is not gathered. The index lists are fixed at construction
    (each rank: its own nodes among the wanted; rank 0: every rank's, in global numbers, sent
    once), so each ``gather`` is one ``Gatherv`` of doubles: a rank sends its nodes' values of
    every array, (3, m) each, packed one after the other. ``nbytes``: the doubles all ranks send
    per gather (rank 0's own part included), on every rank. Collective (construction too)."""

    def __init__(self, comm, domain: Domain, n_nodes: int, nodes: dict):
        from mpi4py import MPI

        self.comm, self.rank, self.n_nodes = comm, comm.Get_rank(), int(n_nodes)
        self.names = tuple(nodes)
        own = domain.own_node
        every = np.nonzero(own)[0]
        self.local: list[np.ndarray] = []  # per array: the local indices sent, in that order
        for name in self.names:
            want = nodes[name]
            if want is None:
                self.local.append(every)
                continue
            mask = np.zeros(self.n_nodes, dtype=bool)
            mask[np.asarray(want, dtype=np.int64)] = True
            self.local.append(np.nonzero(own & mask[domain.node])[0])
        # rank 0: every rank's global indices (the same array object where a rank's lists coincide)
        globs = [domain.node[i] for i in self.local]
        if len(globs) > 1 and all(i is self.local[0] for i in self.local):
            globs = [globs[0]] * len(globs)
        counts = comm.allgather(sum(3 * i.size for i in self.local))
        self.counts = np.asarray(counts, dtype=np.int64)
        self.nbytes = int(self.counts.sum()) * 8
        if int(self.counts.sum()) > np.iinfo(np.int32).max:  # MPI counts and displacements are int32
            raise ValueError(f"a gather of {int(self.counts.sum())} doubles on rank 0: more than 2**31 - 1")
        everyone = comm.gather(globs, root=0)
        self.displs = np.concatenate([[0], np.cumsum(self.counts)[:-1]]).astype(np.int64)
        self.unpack: list[list[tuple[int, np.ndarray]]] = []  # rank 0, per rank: (offset, global nodes) per array
        if self.rank == 0:
            for q, lists in enumerate(everyone):
                off, rows = int(self.displs[q]), []
                for g in lists:
                    rows.append((off, g))
                    off += 3 * g.size
                self.unpack.append(rows)
        self._double = MPI.DOUBLE

    def gather(self, arrays, out: dict | None = None) -> dict | None:
        """{name: (3, N) array} on rank 0 (None elsewhere) from this rank's ``arrays`` {name: (3, n)}
        (local numbers): the wanted nodes' values, NaN at the others (``out``: arrays to write the
        wanted nodes into, their other entries left as they are). Collective."""
        send, off = np.empty(int(self.counts[self.rank])), 0  # buffers per call: no memory held between
        for name, idx in zip(self.names, self.local):
            m = 3 * idx.size
            np.take(arrays[name], idx, axis=1, out=send[off:off + m].reshape(3, idx.size))
            off += m
        if self.rank != 0:
            self.comm.Gatherv(send, None, root=0)
            return None
        recv = np.empty(int(self.counts.sum()))
        self.comm.Gatherv(send, [recv, self.counts, self.displs, self._double], root=0)
        if out is None:
            out = {name: np.full((3, self.n_nodes), np.nan) for name in self.names}
        for rows in self.unpack:
            for name, (off, g) in zip(self.names, rows):
                out[name][:, g] = recv[off:off + 3 * g.size].reshape(3, g.size)
        return out


class RankSystem:
    """The local system as the integrator sees it: the serial system's interface, with the ghost
    displacements refreshed before each force evaluation and the deletion rows in global numbers
    (kept by the rank that owns the bond's owner tet)."""

    def __init__(self, domain: Domain, halo: HaloExchange):
        self._inner = domain.system
        self._domain = domain
        self._halo = halo

    def __getattr__(self, name):  # everything else is the serial system's
        return getattr(self._inner, name)

    def forces(self, u, f, with_energy: bool = False):
        self._halo.exchange(u)
        return self._inner.forces(u, f, with_energy)

    def fail_bonds(self, u, time: float) -> list[tuple]:
        rows = self._inner.fail_bonds(u, time)
        if not rows:
            return rows
        d = self._domain
        kept = []
        for r in rows:  # (time, bond, x, y, z, tet_a, tet_b, ...): a handful per step at most
            if d.own_tet[r[5]]:
                kept.append((r[0], int(d.bonds[r[1]]), *r[2:5], int(d.tets[r[5]]), int(d.tets[r[6]]), *r[7:]))
        return kept


def local_tractions(tractions, g2l: np.ndarray, own_node: np.ndarray) -> list[NodalTraction]:
    """The traction loads on this rank's own nodes (local numbers)."""
    out = []
    for tr in tractions:
        loc = g2l[tr.nodes]
        keep = (loc >= 0) & own_node[np.maximum(loc, 0)]
        out.append(dataclasses.replace(tr, nodes=loc[keep], unit_force=np.ascontiguousarray(tr.unit_force[:, keep])))
    return out


def local_velocities(velocities, g2l: np.ndarray, own_node: np.ndarray) -> list[NodalVelocity]:
    """The prescribed velocities of this rank's own nodes (local numbers); a ghost node's
    displacement is its owner's, received before each force evaluation."""
    out = []
    for bc in velocities:
        loc = g2l[bc.nodes]
        keep = (loc >= 0) & own_node[np.maximum(loc, 0)]
        out.append(dataclasses.replace(bc, nodes=loc[keep]))
    return out


def _refuse_unsupported(scenario) -> None:
    from gdem_fracture.errors import InputError

    m = scenario.model
    if m.kind not in ("particles", "continuum", "adaptive"):
        raise InputError(f"[model] kind = \"{m.kind}\" does not run on several ranks",
                         "run it on one process, or use kind \"particles\", \"continuum\" or \"adaptive\"")
    if m.kind == "adaptive" and m.kinematics != "small_strain":
        raise InputError("co-rotated adaptive tets do not run on several ranks yet (kinematics = \"small_strain\" "
                         "does)", "run it on one process, or set [model] kinematics = \"small_strain\"")
    if m.stiffness_damping or m.kinetic_damping_correction:
        raise InputError("stiffness-proportional damping and kinetic damping's correction do not run on several "
                         "ranks yet (mass-proportional, local and kinetic damping do)",
                         "run it on one process, or use [model] damping, local_damping or kinetic_damping")
    if getattr(scenario, "contact", None) is not None:
        raise InputError("[contact] (general contact) does not run on several ranks yet",
                         "run it on one process, or remove [contact]")


class RankRun:
    """One rank's share of a run on the ranks of ``comm``: its domain and its integrator, from the
    global scene every rank built (``system``, loads, initial velocities; the same numbers on
    every rank), the step ``dt`` and the tets' ``parts`` (the same on every rank: rank 0's,
    broadcast). ``RankRun.build`` does the global part too (the Python entry point)."""

    def __init__(self, comm, scenario, system, tractions, velocities, initial, dt: float, parts: np.ndarray,
                 log=None, fused: bool | None = None):
        from gdem_fracture.initial import ResolvedInitial, apply_initial
        from gdem_fracture.stages import fusable

        _refuse_unsupported(scenario)
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.scenario, self.global_system, self.dt = scenario, system, float(dt)
        self.log = log if (log is not None and self.rank == 0) else (lambda *a: None)
        self.parts = np.asarray(parts, dtype=np.int64)
        d = self.domain = build_domain(system, self.parts, self.rank, self.size)
        self.g2l = np.full(system.n_nodes, -1, dtype=np.int64)
        self.g2l[d.node] = np.arange(d.node.size)
        self.halo = HaloExchange(comm, d)
        own = d.own_node
        m = scenario.model
        rank_velocities = local_velocities(velocities, self.g2l, own)
        integ = self.integ = ExplicitIntegrator(
            RankSystem(d, self.halo), local_tractions(tractions, self.g2l, own), rank_velocities, self.dt,
            damping=m.damping, fused=False, local_damping=m.local_damping, kinetic_damping=m.kinetic_damping)
        if integ._damper is not None:  # local, kinetic: on the owned nodes, the kinetic energy the run's
            from gdem_fracture.parallel.damping import RankDamper

            integ._damper = RankDamper(comm, lambda: d.own_node, integ.system, rank_velocities, self.dt,
                                       integ.inv_m, local=m.local_damping, kinetic=m.kinetic_damping,
                                       version=lambda: getattr(d.system, "version", 0))
        # the energy-growth guard judges the whole run's ledger (ledger()), not a rank's share
        self.energy_tolerance, integ.energy_tolerance = integ.energy_tolerance, np.inf
        self._largest, self._violations, self._first_violation = 0.0, 0, 0.0
        integ.counted_mass = np.where(own, d.system.mass, 0.0)
        integ.inv_m = np.where(own, integ.inv_m, 0.0)  # ghosts keep their velocity: their u is received
        if d.kind == "adaptive":  # its piece inserts and splits with the other ranks (collective)
            d.system.bind(comm, self.halo, integ)
        several = not d.system.tet_material.uniform  # [[bodies]]: the staged step, as in one process
        # the continuum's fused sweep is not split on ranks: its staged step measured faster there
        # (benchmarks/mpi_scaling.py --kind continuum; docs/parallel.md)
        self.fused = fused is not False and d.kind == "particles" and not several and fusable(integ.stages)
        if self.fused:  # the serial fused sweep, split around the halo (FusedStepper._run_split)
            from gdem_fracture.kernels.fused import FusedStepper

            stepper = FusedStepper(d.system, integ.inv_m)
            stepper.halo = self.halo
            integ.use_fused(stepper)
        if initial is not None:
            apply_initial(integ, ResolvedInitial(np.ascontiguousarray(initial.velocity[:, d.node]), initial.entries))
        counts = comm.allgather((d.n_own_tets, d.tets.size - d.n_own_tets, self.halo.bytes_per_exchange, len(d.recv)))
        self.halo_bytes_per_step = [c[2] for c in counts]
        self._full_gathers: dict = {}
        self.log(f"  {self.size} ranks (METIS parts of the face graph): own tets "
                 f"{', '.join(str(c[0]) for c in counts)}; ghost tets {', '.join(str(c[1]) for c in counts)}; "
                 f"halo received per step {', '.join(f'{c[2]} B' for c in counts)}")

    @classmethod
    def build(cls, scenario, comm=None, parts: np.ndarray | None = None, log=None,
              fused: bool | None = None) -> "RankRun":
        """Build the scene (every rank), choose the step and partition (rank 0, broadcast), then
        this rank's share (``fused``: as for ``ExplicitIntegrator``). Collective."""
        from mpi4py import MPI

        from gdem_fracture.initial import resolve_initial
        from gdem_fracture.loads.nodal import resolve_loads
        from gdem_fracture.model_builder import build_model
        from gdem_fracture.parallel.partition import partition_tets
        from gdem_fracture.run import choose_time_step
        from gdem_fracture.stable_dt import mass_scaling

        _refuse_unsupported(scenario)
        comm = comm if comm is not None else MPI.COMM_WORLD
        model = build_model(scenario)
        system = model.system
        tractions, velocities = resolve_loads(system, scenario.loads)
        initial = resolve_initial(system, scenario.initial)
        if scenario.time.mass_scaling_dt:
            mass_scaling(system, scenario.time.mass_scaling_dt, scenario.time.safety_factor)
        dt = None
        if comm.Get_rank() == 0:
            dt = choose_time_step(scenario, system)[0]
            if parts is None:
                parts = partition_tets(system.mesh.tets, comm.Get_size())
        dt, parts = comm.bcast((dt, parts), root=0)
        run = cls(comm, scenario, system, tractions, velocities, initial, dt, parts, log=log, fused=fused)
        run.model = model
        return run

    # ------------------------------------------------------------------ the loop
    def advance_to(self, t: float) -> int:
        return self.integ.advance_to(t)

    def ledger(self) -> Ledger:
        """The run's ledger, summed over ranks (every rank gets it). Collective. A NaN on any
        rank, or the whole run's energy growing (the serial guard's rule, on the summed ledger),
        raises UnstableRunError on every rank."""
        from mpi4py import MPI

        from gdem_fracture.errors import UnstableRunError

        try:
            led = self.integ.measure()
            problem = None
        except UnstableRunError as exc:
            led, problem = self.integ.ledger, (exc.problem, exc.fix)
        problems = [p for p in self.comm.allgather(problem) if p is not None]
        if problems:
            s = self.integ.state
            raise UnstableRunError(*problems[0], time=s.time, step=s.step)
        vec = np.array([getattr(led, n) for n in _SUMMED] + [*led.momentum, *led.impulse])
        total = np.zeros_like(vec)
        self.comm.Allreduce(vec, total, op=MPI.SUM)
        k = len(_SUMMED)
        out = Ledger(**{n: float(total[i]) for i, n in enumerate(_SUMMED)})
        out.momentum, out.impulse = total[k:k + 3].copy(), total[k + 3:k + 6].copy()
        self._guard(out)
        return out

    def _guard(self, led: Ledger) -> None:
        """The serial integrator's energy-growth rule (ExplicitIntegrator.measure) on the whole
        run's ledger: the same numbers on every rank, so every rank raises or none does."""
        from gdem_fracture.errors import UnstableRunError

        terms = (led.kinetic, led.tet_strain, led.bond, led.dissipated, led.released, led.contact, led.damping,
                 abs(led.external_work))
        self._largest = max(self._largest, *terms)
        led.largest = self._largest
        r = abs(led.residual)
        if self._largest > 0 and r > self.energy_tolerance * self._largest:
            if self._violations == 0:
                self._first_violation = r
            self._violations += 1
        else:
            self._violations, self._first_violation = 0, 0.0
        if self._violations >= 3 and r > 10.0 * self._first_violation:
            s = self.integ.state
            raise UnstableRunError(
                f"the energy balance broke at t = {s.time:.6g} s (step {s.step}): residual {led.residual:.3g} J is "
                f"{r / self._largest:.1%} of the largest energy {self._largest:.3g} J (energy is growing: the step "
                "is unstable)", "lower time.dt or time.safety_factor (or let dt be automatic)", time=s.time,
                step=s.step)

    def gather_state(self, with_forces: bool = False) -> tuple[np.ndarray, ...] | None:
        """(u, v) (and f) of every global node, (3, N) each (new arrays), on rank 0 (None
        elsewhere), each node's values from the rank that owns it. Collective."""
        names = ("u", "v", "f") if with_forces else ("u", "v")
        built = self._full_gathers.get(names)
        if built is None or built[0] != self.version:  # every rank builds it at the same call: collective
            self._full_gathers[names] = built = (self.version, self.node_gather({n: None for n in names}))
        out = built[1].gather(self._arrays())
        return None if out is None else tuple(out[n] for n in names)

    @property
    def version(self) -> int:
        """The node numbering's version: the same on every rank, +1 at each adaptive split (a
        :class:`NodeGather` built before it is out of date)."""
        return getattr(self.domain.system, "version", 0)

    def node_gather(self, nodes: dict) -> NodeGather:
        """A :class:`NodeGather` of this rank's state: ``nodes`` {"u", "v", "f": the global nodes
        rank 0 wants, None: every node} (the same on every rank). Collective."""
        return NodeGather(self.comm, self.domain, self.global_system.n_nodes, nodes)

    def gather_nodes(self, gather: NodeGather, out: dict | None = None) -> dict | None:
        """``gather``'s nodes of this rank's u, v, f, on rank 0 ({name: (3, N)}, NaN at the nodes
        not wanted, or written into ``out``); None elsewhere. Collective."""
        return gather.gather(self._arrays(), out)

    def output_nodes(self, entries: np.ndarray) -> np.ndarray:
        """The local node of each of the global system's output points ``entries`` (its nodes; an
        adaptive run's tet corners, through the current corner -> node map) that this rank holds."""
        if self.domain.kind == "adaptive":
            return self.domain.system.node_of_global[entries]
        return self.g2l[entries]

    def _arrays(self) -> dict:
        s = self.integ.state
        return {"u": s.u, "v": s.v, "f": s.f}

    # ------------------------------------------------------------------ checkpoints
    def write_checkpoint_part(self, folder) -> tuple | None:
        """Collective: this rank's part of a checkpoint, written by this rank into ``folder``
        (``checkpoint.write_rank_checkpoint``: its own nodes' u, v, f and its own history, nothing
        gathered); on rank 0, once every rank has written, (every rank's own ledger (ranks, n) in
        LEDGER_SCALARS order + impulse + momentum, the deletion rows); None elsewhere. The ranks'
        own ledgers let their sums continue bit for bit after a resume on the same number of ranks."""
        from gdem_fracture.checkpoint import LEDGER_SCALARS, write_rank_checkpoint
        from gdem_fracture.parallel.domain import own_history

        d, s = self.domain, self.integ.state
        own = np.nonzero(d.own_node)[0]
        damper = self.integ._damper
        write_rank_checkpoint(folder, self.rank, d.node[own], s.u[:, own], s.v[:, own], s.f[:, own],
                              own_history(d), None if damper is None else damper.own_checkpoint(own))
        led = self.integ.ledger
        vec = np.array([getattr(led, n) for n in LEDGER_SCALARS] + [*led.impulse, *led.momentum])
        ledgers = self.comm.gather(vec, root=0)  # also: every rank's part is in place
        rows = self.deletions()
        return None if self.rank != 0 else (np.array(ledgers), rows)

    def restore(self, data: dict) -> None:
        """Continue from a checkpoint of a run on the same number of ranks (``data``: read_checkpoint's)."""
        from gdem_fracture.checkpoint import LEDGER_SCALARS
        from gdem_fracture.errors import InputError
        from gdem_fracture.parallel.domain import restore_domain_history

        par = data.get("parallel")
        if par is None or int(par["ledgers"].shape[0]) != self.size:
            raise InputError(f"the checkpoint was not written by {self.size} ranks", "resume on the same number")
        d, integ = self.domain, self.integ
        self.global_system.restore_history(data["history"])
        restore_domain_history(d, data["history"])
        s = integ.state
        if d.kind == "adaptive":  # the checkpoint's topology: the piece rebuilt on it
            d.system.adopt(data["u"], data["v"], data["f"])
        else:
            for name, arr in (("u", s.u), ("v", s.v), ("f", s.f)):
                arr[...] = data[name][:, d.node]
        s.time, s.step = float(data["time"]), int(data["step"])
        if integ._damper is not None:  # the last local damping forces of this rank's nodes, kinetic damping's peak
            from gdem_fracture.damping import restore_state

            restore_state(integ, {**data, "f_damping": data["f_damping"][:, :, d.node]})
        vec = par["ledgers"][self.rank]
        k = len(LEDGER_SCALARS)
        for i, name in enumerate(LEDGER_SCALARS):
            setattr(integ.ledger, name, float(vec[i]))
        integ.ledger.impulse, integ.ledger.momentum = vec[k:k + 3].copy(), vec[k + 3:k + 6].copy()
        integ.deletions = [tuple(r) for r in data["deletions"]] if self.rank == 0 else []
        self._violations, self._first_violation = int(data["guard_violations"]), float(data["guard_last"])
        self._largest = float(data.get("ledger_largest", 0.0))
        for j, tr in enumerate(integ.tractions):  # the loads' values at the checkpoint time
            integ._amp[j] = float(tr.time_function(np.array([s.time]))[0])

    def deletions(self) -> list[tuple] | None:
        """Every rank's deletion rows (each bond once), by time, on rank 0. Collective."""
        rows = self.comm.gather(self.integ.deletions, root=0)
        if self.rank != 0:
            return None
        return sorted((r for part in rows for r in part), key=lambda r: (r[0], r[1]))
