"""``mpiexec -n N gdem run SCENARIO.toml``: the run of :mod:`gdem_fracture.run` on N ranks.

Every rank builds the scene and its loads (the serial :class:`~gdem_fracture.run.Run` phases),
rank 0 chooses the step and the METIS partition and broadcasts them, each rank advances its
piece (:class:`~gdem_fracture.parallel.driver.RankRun`). At each output step the ledger is
summed on rank 0 and what the recorders read is gathered there: the nodes each recorder declares
(:meth:`~gdem_fracture.recording.SeriesRecorder.nodes_read`: the sections' u and v, the gauges'
u, the prescribed-velocity nodes' f; every node of u, v, f if a recorder does not say), each
node's values from the rank that owns it, at its global index (one ``Gatherv``; the index lists
are fixed at the start), so the recorders sum the numbers of a one-process run in its order. The
whole state is gathered only for a recorder that does not say what it reads. Field snapshots are
written by every rank, its own tets' piece (:mod:`gdem_fracture.parallel.fields`: nothing
gathered), under one fields.xdmf.
Rank 0 owns the output folder and writes the rest of what a serial run writes (results.h5,
fields.xdmf, plots, summary.json with ``ranks``, the halo sizes and
``record_bytes_per_output_step`` against ``full_state_bytes``): one result, readable by
``Results.open`` and ParaView.

Stops are collective. An instability (a NaN on any rank, or the summed ledger's energy growing)
is raised on every rank at the same output step, and a signal (Ctrl-C, SIGTERM: mpiexec
forwards it to every rank) is acted on at the first output step after any rank saw it; both
then end as a serial run does, results kept. Any other error on one rank prints one line naming
the rank and aborts the whole run (``MPI_Abort``: no rank is left waiting) with its exit code.

Checkpoints are not gathered either: every rank writes its own nodes' state and the history it
owns (``checkpoint_ranks/``), rank 0 the index naming them, with each rank's own ledger and the
partition (``parallel/``); ``checkpoint.read_checkpoint`` merges them into the serial format, and
``mpiexec -n N gdem run --resume DIR`` on the same N continues bit for bit; another N is refused.

Each rank takes the step a one-process run would (the fused sweep where the scene's stages allow,
split around the halo exchange). Not yet on several ranks: stiffness-proportional damping and
kinetic damping's correction, general contact, co-rotated adaptive tets (each refused with one
line). The adaptive mode's gathers follow its node count (``RankRun.version``: rebuilt at the first output step after a split).
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

from gdem_fracture.integrator import ExplicitIntegrator, Ledger, State
from gdem_fracture.run import Run


def world_size() -> int:
    """The number of ranks this process was started with by mpiexec (1 when not under MPI), read
    from the launcher's environment (MPICH/Hydra, Open MPI, Slurm's PMI) without importing MPI."""
    for key in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS", "PMIX_SIZE"):
        if key in os.environ:
            try:
                return int(os.environ[key])
            except ValueError:
                continue
    return 1


def local_ranks() -> int:
    """The ranks on this machine (the launcher's environment; the world size if it says nothing)."""
    for key in ("MPI_LOCALNRANKS", "OMPI_COMM_WORLD_LOCAL_SIZE", "PMIX_LOCAL_SIZE", "SLURM_NTASKS_PER_NODE"):
        if os.environ.get(key, "").isdigit():
            return int(os.environ[key])
    return world_size()


class GlobalView:
    """The whole run as the recorders and the summary read it, on rank 0: the state gathered from
    every rank (at an output step without a field snapshot, only the nodes the recorders read:
    NaN elsewhere), the summed ledger, the global system and loads; anything else is rank 0's
    integrator's (its stages, step, damping)."""

    def __init__(self, rank_run, system, velocities):
        self._integ = rank_run.integ
        self.system = system
        self.velocities = velocities
        self.state = State(np.zeros((3, system.n_nodes)), np.zeros((3, system.n_nodes)),
                           np.zeros((3, system.n_nodes)))
        self.ledger = Ledger()
        self.deletions: list[tuple] = []

    def __getattr__(self, name):
        return getattr(self._integ, name)

    def reactions(self) -> np.ndarray:
        return ExplicitIntegrator.reactions(self)

    def measure(self) -> Ledger:
        return self.ledger


class _CheckpointView:
    """What write_checkpoint reads of an integrator, for the whole run (rank 0)."""

    def __init__(self, view, history, ledgers, rows, rank_run):
        from gdem_fracture.checkpoint import LEDGER_SCALARS

        empty = np.zeros((3, 0))  # the state is in the ranks' parts (state_ranks)
        self.state = State(empty, empty, empty, view.state.time, view.state.step)
        total = ledgers.sum(axis=0)
        k = len(LEDGER_SCALARS)
        self.ledger = Ledger(**{n: float(total[i]) for i, n in enumerate(LEDGER_SCALARS) if n != "largest"})
        self.ledger.largest = rank_run._largest
        self.ledger.impulse, self.ledger.momentum = total[k:k + 3], total[k + 3:k + 6]
        self._violations, self._last_violation = rank_run._violations, rank_run._first_violation
        # the damping the index carries: kinetic damping's peak tracking (the same on every rank); the
        # last local damping forces are in the ranks' parts
        damper = rank_run.integ._damper
        self._damper = None if damper is None else _IndexDamper(damper)
        self.deletions = rows
        self.system = _History(history, view.system.n_nodes)


class _IndexDamper:
    """What checkpoint.checkpoint_state reads of a damper, for the index: its kinds, no nodes."""

    def __init__(self, damper):
        self._d = damper

    def checkpoint(self) -> dict:
        full = self._d.checkpoint()
        return {**full, "f_damping": full["f_damping"][:, :, :0]}


class _History:
    def __init__(self, history, n_nodes):
        self._h, self.n_nodes = history, n_nodes

    def history(self):
        return self._h


class DistributedRun(Run):
    """A :class:`~gdem_fracture.run.Run` whose steps are taken by the ranks of ``comm``."""

    def __init__(self, scenario, out, guard, comm, **kw):
        super().__init__(scenario, out, guard, **kw)
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.mode_note = f", {self.size} ranks"
        if self.rank != 0:
            self.log = lambda *a: None

    # ------------------------------------------------------------------ phases
    def go(self) -> dict:
        if self.rank == 0:
            return super().go()
        # ranks > 0: the same phases, no output folder
        self.build()
        self.choose_step()
        self.open_outputs()
        self.step_outputs()
        return self.finish()

    def build(self):
        """The serial build on every rank; then each rank's share of the cores: the threads a
        one-process run would take, divided among the ranks on this machine."""
        import numba

        super().build()
        local = local_ranks()
        if local > 1 and "GDEM_NUM_THREADS" not in os.environ:
            self.n_threads = max(1, self.n_threads // local)
            numba.set_num_threads(self.n_threads)

    def choose_step(self):
        """Mass scaling on every rank (the same masses); the step from rank 0, broadcast."""
        from gdem_fracture.stable_dt import mass_scaling

        sc = self.scenario
        self.mass_info = None
        if sc.time.mass_scaling_dt:
            self.mass_info = mass_scaling(self.system, sc.time.mass_scaling_dt, sc.time.safety_factor)
        if self.ckpt is not None:  # a resume: the checkpoint's step
            self.dt, self.stable_info = float(self.ckpt["dt"]), self.ckpt["stable"]
            return
        chosen = None
        if self.rank == 0:
            from gdem_fracture.plausibility import check_plausible
            from gdem_fracture.run import choose_time_step

            check_plausible(self.scenario, self.system, force=self.force, warn=self.log)
            dt, stable = choose_time_step(sc, self.system)
            check_plausible(self.scenario, self.system, dt, force=self.force, warn=None)
            chosen = (dt, stable.as_dict())
        self.dt, self.stable_info = self.comm.bcast(chosen, root=0)

    def open_outputs(self):
        """Rank 0: the recorders and results.h5 (as a serial run); every rank: its share."""
        from gdem_fracture.parallel.driver import RankRun
        from gdem_fracture.parallel.fields import RankFieldRecorder
        from gdem_fracture.parallel.partition import partition_tets

        ck = self.ckpt
        if ck is not None:  # a resume: the checkpoint's ranks and partition
            from gdem_fracture.errors import InputError

            par = ck.get("parallel")
            written = int(par["ledgers"].shape[0]) if par is not None else 1
            if written != self.size:
                by = f"{written} ranks" if par is not None else "one process"
                again = f"mpiexec -n {written} gdem run --resume DIR" if par is not None else "gdem run --resume DIR"
                raise InputError(f"the checkpoint was written by {by}, this run has {self.size} ranks",
                                 f"resume on the same number: {again}")
            parts = par["parts"]
        else:
            parts = partition_tets(self.system.mesh.tets, self.size) if self.rank == 0 else None
            parts = self.comm.bcast(parts, root=0)
        self.parts = np.asarray(parts, dtype=np.int64)
        self.rank_run = RankRun(self.comm, self.scenario, self.system, self.tractions, self.velocities,
                                None if ck is not None else self.initial, self.dt, self.parts, log=self.log)
        if self.rank == 0:
            self.open_files()
        self.integ = GlobalView(self.rank_run, self.system, self.velocities)
        self.open_record_gather()
        self.k_start, self.elapsed_before = 0, 0.0
        snapshots = ()
        if ck is not None:
            self.rank_run.restore(ck)
            if self.rank == 0:
                self.results.replay(ck["buffers"])
                self.integ.deletions = list(self.rank_run.integ.deletions)
            snapshots = ck["snapshots"]
            self.k_start = int(round(float(ck["time"]) / self.scenario.time.output_interval))
            self.elapsed_before = float(ck["elapsed"])
        spec = self.scenario.output
        every = int(round(spec.field_interval / self.scenario.time.output_interval)) if spec.field_interval > 0 else 0
        self.fields = RankFieldRecorder(self.comm, self.rank_run, self.system, self.out, every, snapshots)

    def open_record_gather(self):
        """Collective: the nodes the recorders read (rank 0 asks them, then broadcasts the union)
        and the gather of those, fixed for the run; None if a recorder does not say (then every
        output step gathers the whole state)."""
        from gdem_fracture.recording import STATE_ARRAYS, nodes_read_by

        wanted = None
        if self.rank == 0:
            wanted = nodes_read_by([self.sections, *self.series_recorders], self.system)
        wanted = self._wanted = self.comm.bcast(wanted, root=0)
        self._record_version = self.rank_run.version
        n = self.system.n_nodes
        self.full_state_bytes = len(STATE_ARRAYS) * 3 * 8 * n  # u, v, f of every node (the values)
        self.record_gather, self._record_out = None, None
        if wanted is None:
            self.record_bytes = self.full_state_bytes
            how = "every node (a recorder does not say which it reads: nodes_read)"
        else:
            self.record_gather = self.rank_run.node_gather(wanted)
            self.record_bytes = self.record_gather.nbytes
            if self.rank == 0:  # the gathered nodes are written into these; the others stay NaN
                self._record_out = {name: np.full((3, n), np.nan) for name in self.record_gather.names}
            how = ", ".join(f"{wanted[a].size} nodes of {a}" for a in STATE_ARRAYS)
        self.log(f"  record gathers {self.record_bytes:,} B per output step on rank 0 ({how}; the whole state: "
                 f"{self.full_state_bytes:,} B)")

    def record(self):
        """Collective: the summed ledger and what the recorders read; rank 0 records them."""
        rr = self.rank_run
        led = rr.ledger()
        if self.record_gather is not None and self._record_version != rr.version:  # an adaptive split
            self._record_version = rr.version
            self.record_gather = rr.node_gather(self._wanted)
            if self.rank == 0:
                n = self.system.n_nodes
                self._record_out = {name: np.full((3, n), np.nan) for name in self.record_gather.names}
        if self.record_gather is None:
            state = rr.gather_state(with_forces=True)
        else:
            got = rr.gather_nodes(self.record_gather, self._record_out)
            state = None if got is None else (got["u"], got["v"], got["f"])
        if self.rank != 0:
            return
        view, local = self.integ, rr.integ.state
        view.state.u, view.state.v, view.state.f = state
        view.state.time, view.state.step = local.time, local.step
        view.ledger = led
        sec_v, sec_u = self.sections.sample(view)
        self.results.append(local.time, led, sec_v, sec_u, {r.name: r.sample(view) for r in self.series_recorders})

    def save_checkpoint(self, k: int):
        """Collective: the whole run's checkpoint, nothing gathered but the ledgers: every rank
        writes its part (``checkpoint_ranks/step_S/rank_R.h5``), then rank 0 ``checkpoint.h5``
        naming that folder (``state_ranks``) with ``parallel/ledgers`` (each rank's own ledger)
        and ``parallel/parts`` (the partition), and removes the older parts. A kill at any point
        leaves a complete checkpoint: the last one's parts go only after the new index is in place."""
        import shutil

        from gdem_fracture.checkpoint import RANKS_FOLDER, write_checkpoint

        rr = self.rank_run
        folder = f"{RANKS_FOLDER}/step_{rr.integ.state.step:012d}"
        got = rr.write_checkpoint_part(self.out / folder)
        if self.rank != 0:
            return
        ledgers, rows = got
        view = _CheckpointView(self.integ, self.system.history(), ledgers, rows, rr)
        self.results.flush()
        write_checkpoint(self.out, scenario=self.scenario, dt=self.dt, stable=self.stable_info, integ=view,
                         k_out=k, buffers=self.results.buffers, snapshots=self.fields.snapshots,
                         elapsed=self.elapsed_before + time.perf_counter() - self.t_wall0,
                         mesh_fingerprint=self.mesh_fingerprint,
                         extra={"parallel/ledgers": ledgers, "parallel/parts": self.parts},
                         state_ranks=folder, n_nodes=self.system.n_nodes)
        for old in (self.out / RANKS_FOLDER).iterdir():
            if old.name != folder.rsplit("/", 1)[1]:
                shutil.rmtree(old, ignore_errors=True)

    def _checkpoint_due(self, last: float) -> bool:
        """Collective: rank 0's clock decides (every rank writes its part at the same step)."""
        every = self.scenario.output.checkpoint_interval
        due = every > 0 and time.monotonic() - last >= every if self.rank == 0 else None
        return bool(self.comm.bcast(due, root=0))

    def _stop_signal(self) -> int | None:
        """Collective: the signal any rank received (None: none did)."""
        seen = [n for n in self.comm.allgather(self.guard.signum) if n is not None]
        return seen[0] if seen else None

    def step_outputs(self):
        from gdem_fracture.errors import UnstableRunError
        from gdem_fracture.interrupts import RunInterrupted
        from gdem_fracture.run import resume_fix

        sc, guard = self.scenario, self.guard
        n_out = int(round(sc.time.end / sc.time.output_interval))
        self.t_loop0 = time.perf_counter()
        last_checkpoint = time.monotonic()
        k_done = self.k_start
        try:
            if self.ckpt is None:
                with guard.critical():
                    self.record()
            for k in range(self.k_start + 1, n_out + 1):
                with guard.critical():
                    self.rank_run.advance_to(k * sc.time.output_interval)
                    self.record()
                    if self.fields.due(k):  # every rank writes its piece (nothing gathered)
                        self.fields.write(self.rank_run.integ.state.time)
                        if self.rank == 0:
                            self.results.flush()
                    k_done = k
                    if self._checkpoint_due(last_checkpoint):
                        self.save_checkpoint(k)
                        last_checkpoint = time.monotonic()
                signum = self._stop_signal()
                if signum is not None:
                    raise RunInterrupted(signum, fix=resume_fix(self.out))
            self.status = "finished"
            if sc.output.checkpoint_interval > 0:  # the end state (the fracture report reads it)
                with guard.critical():
                    self.save_checkpoint(n_out)
        except UnstableRunError as exc:
            self.status, self.error = "unstable", exc
        except RunInterrupted as exc:
            self.status, self.error = "interrupted", exc
            with guard.critical():
                self.save_checkpoint(k_done)  # --resume continues from the last complete output step
        self.t_loop = time.perf_counter() - self.t_loop0
        # the deletion rows of every rank, each bond once (collective)
        rows = self.rank_run.deletions()
        if self.rank == 0:
            self.integ.deletions = rows

    def finish(self) -> dict:
        if self.rank != 0:
            if self.error is not None:
                raise self.error
            return {}
        return super().finish()

    def summary(self, series: dict, comparison) -> dict:
        summary = super().summary(series, comparison)
        summary["ranks"] = self.size
        summary["halo_bytes_per_step"] = self.rank_run.halo_bytes_per_step
        # what rank 0 gathers at an output step (the recorders' nodes) and at a field snapshot or
        # a checkpoint (the whole state), summed over the ranks that send it
        summary["record_bytes_per_output_step"] = self.record_bytes
        summary["full_state_bytes"] = self.full_state_bytes
        return summary


def execute_distributed(scenario, out, *, comm=None, progress=None, log=print, overwrite: bool = False,
                        recorders=(), force: bool = False, checkpoint=None, mesh=None, stop_after_outputs=None) -> dict:
    """:func:`gdem_fracture.run.execute` on the ranks of ``comm`` (MPI.COMM_WORLD by default).
    Rank 0 claims the output folder and writes; every rank returns (rank 0: the summary)."""
    from mpi4py import MPI

    from gdem_fracture.errors import InputError, UnstableRunError, as_gdem_error
    from gdem_fracture.interrupts import InterruptGuard, RunInterrupted
    from gdem_fracture.output.run_folder import claim
    from gdem_fracture.run import prepare_output_dir, resume_fix

    comm = comm if comm is not None else MPI.COMM_WORLD
    rank = comm.Get_rank()
    if mesh is not None or stop_after_outputs is not None:
        raise InputError("a mesh given from Python and stop_after_outputs do not run on several ranks yet",
                         "run on one process")
    try:
        if rank == 0:
            out = prepare_output_dir(out)
            with claim(out, overwrite=overwrite, resume=checkpoint is not None), \
                    InterruptGuard(fix=resume_fix(out), notify=log or None, raise_at_once=False) as guard:
                summary = DistributedRun(scenario, out, guard, comm, checkpoint=checkpoint, log=log,
                                         recorders=recorders, force=force).go()
            comm.Barrier()  # the other ranks return once the outputs are complete
            return summary
        with InterruptGuard(fix=resume_fix(out), notify=None, raise_at_once=False) as guard:
            DistributedRun(scenario, out, guard, comm, checkpoint=checkpoint, log=None, recorders=recorders,
                           force=force).go()
        comm.Barrier()
        return {}
    except (UnstableRunError, RunInterrupted) as exc:  # collective: every rank stopped at the same output step
        if rank == 0:
            raise  # reported once, by rank 0 (the command line prints its one line)
        sys.exit(exc.exit_code)
    except BaseException as exc:  # maybe one rank only: take the run down, nobody waits
        err = as_gdem_error(exc)
        code = err.exit_code if err is not None else 1
        if rank == 0:
            log_error = err.one_line() if err is not None else f"{type(exc).__name__}: {exc}"
            print(f"gdem: error: {log_error}", file=sys.stderr, flush=True)
        else:
            if isinstance(err, InputError):
                # bad input fails on every rank alike: let rank 0 say it (one line) and end the run
                time.sleep(2.0)
            text = err.one_line() if err is not None else f"{type(exc).__name__}: {exc}"
            print(f"gdem: error on rank {rank} of {comm.Get_size()}: {text}", file=sys.stderr, flush=True)
        comm.Abort(code)
        os._exit(code)  # MPI_Abort may return before the launcher ends this process
