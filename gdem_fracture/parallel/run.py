"""``mpiexec -n N gdem run SCENARIO.toml``: the run of :mod:`gdem_fracture.run` on N ranks.

Every rank builds the scene and its loads (the serial :class:`~gdem_fracture.run.Run` phases),
rank 0 chooses the step and the METIS partition and broadcasts them, each rank advances its
piece (:class:`~gdem_fracture.parallel.driver.RankRun`). At each output step the ledger is
summed and the state gathered on rank 0, which alone owns the output folder and writes what a
serial run writes (results.h5, fields.xdmf, plots, summary.json with ``ranks`` and the halo
sizes): the same files, readable by ``Results.open`` and ParaView as one result.

Stops are collective. An instability (a NaN on any rank, or the summed ledger's energy growing)
is raised on every rank at the same output step, and a signal (Ctrl-C, SIGTERM: mpiexec
forwards it to every rank) is acted on at the first output step after any rank saw it; both
then end as a serial run does, results kept. Any other error on one rank prints one line naming
the rank and aborts the whole run (``MPI_Abort``: no rank is left waiting) with its exit code.

Not yet on several ranks: checkpoints and ``--resume``, the fused step, local/stiffness/kinetic
damping, general contact, the adaptive mode (each refused with one line, or for checkpoints a
note).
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


class GlobalView:
    """The whole run as the recorders and the summary read it, on rank 0: the state gathered from
    every rank, the summed ledger, the global system and loads; anything else is rank 0's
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


class DistributedRun(Run):
    """A :class:`~gdem_fracture.run.Run` whose steps are taken by the ranks of ``comm``."""

    def __init__(self, scenario, out, guard, comm, **kw):
        super().__init__(scenario, out, guard, **kw)
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.mode_note = f", {self.size} ranks"
        if self.rank != 0:
            self.log = lambda *a: None
        self._checkpoint_noted = False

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

    def choose_step(self):
        """Mass scaling on every rank (the same masses); the step from rank 0, broadcast."""
        from gdem_fracture.stable_dt import mass_scaling

        sc = self.scenario
        self.mass_info = None
        if sc.time.mass_scaling_dt:
            self.mass_info = mass_scaling(self.system, sc.time.mass_scaling_dt, sc.time.safety_factor)
        if self.ckpt is not None:
            from gdem_fracture.errors import InputError

            raise InputError("--resume does not run on several ranks yet (distributed runs write no checkpoint)",
                             "resume it on one process, or start the run again")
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
        from gdem_fracture.parallel.partition import partition_tets
        from gdem_fracture.recording import FieldRecorder

        parts = partition_tets(self.system.mesh.tets, self.size) if self.rank == 0 else None
        parts = self.comm.bcast(parts, root=0)
        self.rank_run = RankRun(self.comm, self.scenario, self.system, self.tractions, self.velocities,
                                self.initial, self.dt, parts, log=self.log)
        if self.rank == 0:
            self.open_files()
        self.integ = GlobalView(self.rank_run, self.system, self.velocities)
        self.k_start, self.elapsed_before = 0, 0.0
        spec = self.scenario.output
        every = int(round(spec.field_interval / self.scenario.time.output_interval)) if spec.field_interval > 0 else 0
        self.fields = FieldRecorder(self.out, every, ())

    def record(self):
        """Collective: the summed ledger and the gathered state; rank 0 records them."""
        rr = self.rank_run
        led = rr.ledger()
        state = rr.gather_state(with_forces=True)
        if self.rank != 0:
            return
        view, local = self.integ, rr.integ.state
        view.state.u, view.state.v, view.state.f = state
        view.state.time, view.state.step = local.time, local.step
        view.ledger = led
        sec_v, sec_u = self.sections.sample(view)
        self.results.append(local.time, led, sec_v, sec_u, {r.name: r.sample(view) for r in self.series_recorders})

    def save_checkpoint(self, k: int):
        if not self._checkpoint_noted:
            self.log("  note: distributed runs write no checkpoint yet (results.h5 is kept at every output step)")
            self._checkpoint_noted = True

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
        try:
            with guard.critical():
                self.record()
            for k in range(1, n_out + 1):
                with guard.critical():
                    self.rank_run.advance_to(k * sc.time.output_interval)
                    self.record()
                    if self.rank == 0 and self.fields.due(k):
                        self.fields.write(self.integ)
                        self.results.flush()
                signum = self._stop_signal()
                if signum is not None:
                    raise RunInterrupted(signum, fix=resume_fix(self.out))
            self.status = "finished"
        except UnstableRunError as exc:
            self.status, self.error = "unstable", exc
        except RunInterrupted as exc:
            self.status, self.error = "interrupted", exc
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
    except BaseException as exc:  # one rank only: take the run down, nobody waits
        err = as_gdem_error(exc)
        text = err.one_line() if err is not None else f"{type(exc).__name__}: {exc}"
        print(f"gdem: error on rank {rank} of {comm.Get_size()}: {text}", file=sys.stderr, flush=True)
        code = err.exit_code if err is not None else 1
        comm.Abort(code)
        raise
