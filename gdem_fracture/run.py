"""One run end to end, the driver behind :class:`gdem_fracture.api.Simulation`.

A run's phases, in the order :meth:`Run.go` takes them: build (mesh, system, loads, mass
scaling), choose the step, open the outputs (results.h5 and the recorders of
:mod:`gdem_fracture.recording`), step from output to output (each output step records, and
may write a field snapshot and a checkpoint), finish (deletion log, reference comparison,
plots, fracture report, summary.json). SIGINT / SIGTERM are polled between phases and output
steps (:mod:`gdem_fracture.interrupts`); the output folder is claimed for the run
(:mod:`gdem_fracture.output.run_folder`).
"""
from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import numpy as np

import gdem_fracture
from gdem_fracture.output.jsonable import jsonable
from gdem_fracture.errors import InputError, UnstableRunError
from gdem_fracture.interrupts import RunInterrupted
from gdem_fracture.plausibility import check_plausible
from gdem_fracture.quasi_static import kinetic_ratio_max, quasi_static_check
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.initial import apply_initial, resolve_initial
from gdem_fracture.loads.nodal import resolve_loads
from gdem_fracture.model_builder import build_model
from gdem_fracture.checkpoint import restore, write_checkpoint
from gdem_fracture.output.results_file import ENERGY_NAMES, ResultsFile
from gdem_fracture.systems import DELETION_FIELDS
from gdem_fracture.reference.comparison import compare_with_reference, momentum_errors
from gdem_fracture.recording import (DampingRecorder, FieldRecorder, GaugeRecorder, ReactionRecorder,
                                     SectionRecorder, gauge_values, resolve_gauges)
from gdem_fracture.scene import Scenario
from gdem_fracture.stages import describe as stages_described
from gdem_fracture.damping import summary as damping_summary
from gdem_fracture.stable_dt import StableStep, mass_scaling, stable_time_step


def choose_time_step(scenario: Scenario, system):
    """(dt, StableStep). A user dt above the stable limit is refused. Local and stiffness-proportional
    damping shorten the limit (gdem_fracture.damping.damped_stable_step)."""
    from gdem_fracture.damping import damped_stable_step

    stable = damped_stable_step(stable_time_step(system), scenario.model.local_damping,
                                scenario.model.stiffness_damping)
    spec = scenario.time
    if spec.dt is None:
        # safety factor x the limit, shortened so that every output interval is a whole number
        # of steps (outputs on a uniform time grid)
        dt = spec.safety_factor * stable.dt_stable
        steps_per_output = int(np.ceil(spec.output_interval / dt * (1.0 - 1e-12)))
        return spec.output_interval / steps_per_output, stable
    if spec.dt > stable.dt_stable:
        raise InputError(
            f"[time] dt = {spec.dt:.4g} s is above the stability limit {stable.dt_stable:.4g} s "
            f"(set by the {stable.limiting_part} of tet {stable.limiting_tet}"
            f"{'; shortened by the damping' if stable.dt_undamped is not None else ''})",
            f"use dt <= {stable.dt_stable:.4g} s, or remove dt to get {spec.safety_factor} x the limit automatically",
        )
    return spec.dt, stable


def prepare_output_dir(out: Path) -> Path:
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".gdem_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise InputError(f"cannot write to the output folder {out} ({exc.strerror or exc})",
                         "choose a writable folder with --out DIR") from None
    return out


def run_scenario(path=None, overrides=(), out=None, progress: bool | None = None, log=print,
                 resume: Path | None = None, stop_after_outputs: int | None = None) -> dict:
    """Run the scenario file ``path`` (or continue the run in folder ``resume``); the summary dict.

    A thin front-end over :class:`gdem_fracture.api.Simulation` (what ``gdem run`` calls).
    """
    from gdem_fracture.api import Simulation

    if resume is not None:
        sim = Simulation.resume(resume, overrides)
        out = Path(resume)
    else:
        sim = Simulation.from_toml(path, overrides)
        out = Path(out) if out else Path("results") / sim.scene.name
    return sim.run(progress=progress, out=out, log=log, stop_after_outputs=stop_after_outputs).summary


def execute(scenario: Scenario, out, *, mesh=None, checkpoint: dict | None = None, progress: bool | None = None,
            log=print, stop_after_outputs: int | None = None, overwrite: bool = False, recorders=(),
            force: bool = False) -> dict:
    """Build, choose the step, integrate, record, compare and report one run into folder ``out``.

    ``mesh``: a TetMesh given from Python (else the scenario's mesh is built); ``checkpoint``:
    a checkpoint read from ``out`` to continue from. Returns the summary dict (also written to
    out/summary.json). ``stop_after_outputs`` ends the run early after that many output steps
    (for tests of resuming). ``wall_time_s`` covers everything from here to the summary,
    plots included. ``recorders``: more :class:`~gdem_fracture.recording.SeriesRecorder` s.
    ``force``: run even beyond the plausibility limits (steps, wall time, memory, mesh size:
    :mod:`gdem_fracture.plausibility`), which otherwise refuse the run before it costs hours.

    The folder is claimed for this run (a lock; a folder holding another run's results is
    refused unless ``overwrite``), and SIGINT / SIGTERM end the run cleanly at the next output
    step: a final checkpoint, a readable results.h5 and summary.json with status
    "interrupted", then :class:`~gdem_fracture.interrupts.RunInterrupted` (exit code 130 / 143).
    """
    from gdem_fracture.interrupts import InterruptGuard
    from gdem_fracture.output.run_folder import claim
    from gdem_fracture.parallel.run import world_size

    if world_size() > 1:  # started by mpiexec -n N: the same run on N ranks (gdem_fracture.parallel)
        from gdem_fracture.parallel.run import execute_distributed

        return execute_distributed(scenario, out, checkpoint=checkpoint, mesh=mesh, progress=progress, log=log,
                                   stop_after_outputs=stop_after_outputs, overwrite=overwrite, recorders=recorders,
                                   force=force)
    out = prepare_output_dir(out)
    with claim(out, overwrite=overwrite, resume=checkpoint is not None), \
            InterruptGuard(fix=resume_fix(out), notify=log or None, raise_at_once=False) as guard:
        # raise_at_once=False: a signal only sets a flag, polled between the phases and output
        # steps, so no library call (gmsh, HDF5, a law) ever sees an exception in its middle
        return Run(scenario, out, guard, mesh=mesh, checkpoint=checkpoint, progress=progress, log=log,
                   stop_after_outputs=stop_after_outputs, recorders=recorders, force=force).go()


def _import_plots():
    try:
        import gdem_fracture.output.report_plots  # noqa: F401
    except Exception:  # the plots import it again when they are made, and report then
        pass


def resume_fix(out) -> str:
    return f"results so far are in {out}; continue with gdem run --resume {out}"


class Run:
    """One run in folder ``out``, phase by phase (see the module docstring)."""

    def __init__(self, scenario: Scenario, out: Path, guard, *, mesh=None, checkpoint=None, progress=None,
                 log=print, stop_after_outputs=None, recorders=(), force=False):
        self.t_wall0 = time.perf_counter()
        self.force = force
        self.user_recorders = list(recorders)
        self.scenario, self.out, self.guard, self.mesh = scenario, Path(out), guard, mesh
        self.ckpt, self.progress, self.stop_after_outputs = checkpoint, progress, stop_after_outputs
        self.log = log or (lambda *a: None)
        self.status, self.error = "running", None
        self.mode_note = ""  # after "<kind> mode" in the log (a distributed run: its ranks)

    def go(self) -> dict:
        if self.ckpt is None:  # what a run interrupted before its first checkpoint restarts from
            (self.out / "scenario.json").write_text(json.dumps(
                {"document": self.scenario.document, "source": str(self.scenario.source or "")}, default=str) + "\n")
        try:
            self.build()
            self.guard.check()
            self.choose_step()
            self.guard.check()
            self.open_outputs()
        except (RunInterrupted, UnstableRunError) as exc:  # e.g. a user law failing at t = 0
            status = "interrupted" if isinstance(exc, RunInterrupted) else "unstable"
            if getattr(self, "results", None) is not None:
                self.results.close(status)
            if not (self.out / "summary.json").exists():  # nothing to keep but the reason
                (self.out / "summary.json").write_text(json.dumps(
                    {"scenario": self.scenario.name, "status": status, "phase": "setup",
                     "error": exc.one_line()}) + "\n")
            raise
        self.step_outputs()
        with self.guard.critical():  # the outputs are written whole, whatever signal comes now
            return self.finish()

    # ------------------------------------------------------------------ phases
    def build(self):
        """The mesh and the system, its loads, the threads, mass scaling."""
        import numba

        from gdem_fracture.kernels import threads_for

        sc = self.scenario
        self.log(f"{sc.name}: building the mesh and the {sc.model.kind} system")
        check_plausible(sc, force=self.force, warn=None)  # the mesh target, a user dt: before meshing
        self.model = build_model(sc, self.mesh)
        system = self.system = self.model.system
        self.n_threads = threads_for(system.n_tets)
        numba.set_num_threads(self.n_threads)
        from gdem_fracture.resume_policy import array_fingerprint

        self.mesh_fingerprint = array_fingerprint(system.mesh.points, system.mesh.tets)
        saved = str(self.ckpt.get("mesh_fingerprint", "")) if self.ckpt is not None else ""
        if saved and saved != self.mesh_fingerprint:
            raise InputError(f"resume would run on another mesh than the checkpoint's ({system.mesh.source}: "
                             f"{system.mesh.n_tets} tets, points or tets changed since the run started)",
                             "restore the mesh file the run started from, or start the run again with --overwrite")
        self.tractions, self.velocities = resolve_loads(system, sc.loads)
        self.initial = resolve_initial(system, sc.initial)  # [[initial]]: applied at t = 0 (open_outputs)
        if hasattr(system, "pin"):  # adaptive: a loaded vertex never splits (its load would stay on one side)
            for load in (*self.tractions, *self.velocities):
                system.pin(load.nodes)

    def choose_step(self):
        """Mass scaling (if asked) and the time step (or the checkpoint's)."""
        sc, system = self.scenario, self.system
        if self.ckpt is None:
            # steps from a cheap bound, memory, the bond stiffness: before any Lanczos estimate
            check_plausible(self.scenario, self.system, force=self.force, warn=self.log)
        self.mass_info = None
        if sc.time.mass_scaling_dt:
            self.mass_info = mass_scaling(system, sc.time.mass_scaling_dt, sc.time.safety_factor)
        if self.ckpt is None:
            self.dt, stable = choose_time_step(self.scenario, self.system)
            self.stable_info = stable.as_dict()
        else:
            self.dt, self.stable_info = float(self.ckpt["dt"]), self.ckpt["stable"]
        # the exact step count (a resume's new end too)
        check_plausible(self.scenario, self.system, self.dt, force=self.force, warn=None)

    def open_outputs(self):
        """The recorders, results.h5 and the integrator (restored from the checkpoint if any)."""
        sc, system, spec = self.scenario, self.system, self.scenario.output
        self.open_files()
        from gdem_fracture.damping import settings as damping_settings

        self.integ = ExplicitIntegrator(system, self.tractions, self.velocities, self.dt,
                                        **damping_settings(sc.model))
        self.k_start, self.elapsed_before = 0, 0.0
        snapshots = ()
        if self.ckpt is None:  # a fresh run: the initial velocities (a resume has the checkpoint's)
            apply_initial(self.integ, self.initial, self.log)
        else:
            restore(self.integ, self.ckpt)
            self.results.replay(self.ckpt["buffers"])
            snapshots = self.ckpt["snapshots"]
            # the output step the checkpoint stands at, on this run's grid (resume may change the
            # output interval to one whose grid passes through the checkpoint: resume_policy)
            self.k_start = int(round(float(self.ckpt["time"]) / sc.time.output_interval))
            self.elapsed_before = float(self.ckpt["elapsed"])
        every = int(round(spec.field_interval / sc.time.output_interval)) if spec.field_interval > 0 else 0
        self.fields = FieldRecorder(self.out, every, snapshots)

    def open_files(self):
        """The recorders and results.h5 (a distributed run's rank 0 opens the same)."""
        sc, system, spec = self.scenario, self.system, self.scenario.output
        self.sections = SectionRecorder(spec.sections, spec.section_axis)
        self.series_recorders = [ReactionRecorder(self.velocities), GaugeRecorder(spec.gauges),
                                 DampingRecorder(), *self.user_recorders]
        taken = [r.name for r in self.series_recorders]
        for r in self.user_recorders:
            if not r.name or taken.count(r.name) > 1 or r.name in ("time", "momentum", "impulse") + ENERGY_NAMES:
                raise InputError(f"recorder {type(r).__name__} has the name {r.name!r}, empty or already taken",
                                 "give each recorder its own name")
        self.sections.prepare(system)
        extras = {r.name: (r.prepare(system), r.units) for r in self.series_recorders}
        self.t_setup = time.perf_counter() - self.t_wall0
        q = self.model.quality
        self.log(f"{sc.name}: {system.n_tets} tets, {system.n_bonds} bonds, {system.kind} mode{self.mode_note}; "
                 f"mesh quality min {q['min']:.3f} (tet {q['worst_tet']}), mean {q['mean']:.3f}")
        if getattr(system, "never_fails", False):
            self.log(f"  bond law '{system.law.name}' never fails: in adaptive mode no face becomes a bond, the mesh "
                     "stays continuous (the continuum's nodes and step)")
        self.log(f"  {StableStep(**self.stable_info).describe()}; dt = {self.dt:.4g} s "
                 f"(safety factor {self.dt / self.stable_info['dt_stable']:.3f})")
        self.results = ResultsFile(self.out / "results.h5", sc, system, self.sections.positions, spec.section_axis,
                                   gdem_fracture.__version__, extras=extras,
                                   provenance={"overrides": list(sc.overrides)} if sc.overrides else None)
        for r in self.series_recorders:
            if r.labels():
                self.results.f[f"series/{r.name}"].attrs["names"] = r.labels()

    def record(self):
        """The record stage: the ledger, the sections and every series recorder, one row."""
        led = self.integ.measure()
        sec_v, sec_u = self.sections.sample(self.integ)
        self.results.append(self.integ.state.time, led, sec_v, sec_u,
                            {r.name: r.sample(self.integ) for r in self.series_recorders})

    def save_checkpoint(self, k: int):
        self.results.flush()  # results.h5 holds every record the checkpoint does
        write_checkpoint(self.out, scenario=self.scenario, dt=self.dt, stable=self.stable_info, integ=self.integ,
                         k_out=k, buffers=self.results.buffers, snapshots=self.fields.snapshots,
                         elapsed=self.elapsed_before + time.perf_counter() - self.t_wall0,
                         mesh_fingerprint=self.mesh_fingerprint)

    def step_outputs(self):
        """From output step to output step until the end (or a stop, an instability, a signal)."""
        sc, spec, guard, integ = self.scenario, self.scenario.output, self.guard, self.integ
        n_out = int(round(sc.time.end / sc.time.output_interval))
        show = spec.progress if self.progress is None else self.progress
        bar = _progress_bar(integ, sc.time.end, show)
        bar.update(integ.state.step)
        if spec.plots:  # matplotlib's import (~0.5 s) overlaps the loop on the other core
            threading.Thread(target=_import_plots, daemon=True).start()
        self.t_loop0 = time.perf_counter()
        last_checkpoint = time.monotonic()
        k_done = self.k_start
        try:
            if self.ckpt is None:
                with guard.critical():
                    self.record()
            for k in range(self.k_start + 1, n_out + 1):
                with guard.critical():  # a signal here takes effect once this output step is complete
                    n = integ.advance_to(k * sc.time.output_interval)
                    self.record()
                    if self.fields.due(k):
                        self.fields.write(integ)
                        self.results.flush()
                    k_done = k
                    bar.update(n)
                    if spec.checkpoint_interval > 0 and time.monotonic() - last_checkpoint >= spec.checkpoint_interval:
                        self.save_checkpoint(k)
                        last_checkpoint = time.monotonic()
                guard.check()
                if self.stop_after_outputs is not None and k - self.k_start >= self.stop_after_outputs:
                    with guard.critical():
                        self.save_checkpoint(k)
                    self.status = "stopped"
                    break
            else:
                self.status = "finished"
                if spec.checkpoint_interval > 0:
                    # the end state, so that "the last checkpoint" (the fracture report reads the law
                    # state from it) does not depend on how fast the machine ran the steps
                    with guard.critical():
                        self.save_checkpoint(n_out)
        except UnstableRunError as exc:
            self.status, self.error = "unstable", exc
        except (RunInterrupted, KeyboardInterrupt) as exc:  # KeyboardInterrupt: no guard outside the main thread
            self.status = "interrupted"
            self.error = exc if isinstance(exc, RunInterrupted) else RunInterrupted(fix=resume_fix(self.out))
            with guard.critical():
                self.save_checkpoint(k_done)  # --resume continues from the last complete output step
        finally:
            bar.close()
        self.t_loop = time.perf_counter() - self.t_loop0

    def finish(self) -> dict:
        """Deletion log, reference comparison, plots, fracture report, summary.json; raises the
        run's error (unstable, interrupted) once everything is written."""
        sc, out, results, integ, system = self.scenario, self.out, self.results, self.integ, self.system
        positions, spec = self.sections.positions, sc.output
        series = {name: results.series(name) for name in ("time", "momentum", "impulse") + ENERGY_NAMES}
        if integ.deletions:
            results.write_deletions(integ.deletions, DELETION_FIELDS)
        if getattr(system, "insertions", None):
            from gdem_fracture.adaptive.system import INSERTION_FIELDS

            results.write_insertions(system.insertions, INSERTION_FIELDS)
        n_rec = len(series["time"])
        sec_v_all = results.series("section_velocity").reshape(n_rec, len(positions), 3)
        sec_u_all = results.series("section_displacement").reshape(n_rec, len(positions), 3)
        comparison = compare_with_reference(sc, system, self.tractions, series["time"], sec_v_all, sec_u_all,
                                            positions)
        comparison.errors.update(momentum_errors(self.tractions, series["momentum"], series["impulse"]))
        for name, data in comparison.reference_series.items():
            results.write_reference(name, data)
        results.close(self.status)
        if spec.plots and n_rec > 1:
            from gdem_fracture.output.report_plots import write_run_plots

            write_run_plots(out, series, positions, sec_v_all, sec_u_all, comparison, spec.section_axis)
        summary = self.summary(series, comparison)
        from gdem_fracture.report.fracture import fracture_summary

        summary = fracture_summary(out, sc, summary, model=self.model, log=self.log)
        from gdem_fracture.analysis.cracks import crack_summary

        summary = crack_summary(out, summary, plots=spec.plots, log=self.log)
        wall = self.elapsed_before + time.perf_counter() - self.t_wall0
        summary["wall_time_s"] = wall
        (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
        self.log(f"  {self.status}: {integ.state.step} steps in {self.t_loop:.2f} s loop, {wall:.2f} s wall; "
                 f"energy balance error {summary['energy_balance_error']:.2e}")
        for key, val in comparison.errors.items():
            self.log(f"  {key} = {val:.4g}" if isinstance(val, float) else f"  {key} = {val}")
        self.log(f"  results: {out}")
        qs = summary["quasi_static_check"]
        if qs and not qs["ok"]:
            self.log(f"gdem: warning: {qs['message']}")
        if self.error is not None:
            raise self.error
        return summary

    def summary(self, series: dict, comparison) -> dict:
        sc, integ, system, ckpt = self.scenario, self.integ, self.system, self.ckpt
        n_rec = len(series["time"])
        largest = max(float(np.max(np.abs(series[n]))) for n in ENERGY_NAMES if n != "balance_residual")
        balance = float(np.max(np.abs(series["balance_residual"])) / largest) if largest > 0 else 0.0
        steps_here = integ.state.step - (int(ckpt["step"]) if ckpt else 0)
        summary = {
            "scenario": sc.name,
            "status": self.status,
            "gdem_version": gdem_fracture.__version__,
            "mode": system.kind,
            "wall_time_s": None,  # set last, so that it covers everything
            "setup_time_s": self.t_setup,
            "loop_time_s": self.t_loop,
            "resumed": ckpt is not None,
            "n_tets": system.n_tets,
            "n_bonds": system.n_bonds,
            "n_nodes": system.n_nodes,
            "n_steps": integ.state.step,
            "t_end": integ.state.time,
            "dt": self.dt,
            "dt_stable": self.stable_info["dt_stable"],
            "safety_factor": self.dt / self.stable_info["dt_stable"],
            "stable_step": self.stable_info,
            "threads": self.n_threads,
            "fused_step": integ._fused is not None,
            "stages": stages_described(integ.stages),
            "tet_steps_per_s": system.n_tets * steps_here / self.t_loop if self.t_loop > 0 else None,
            "energy_balance_error": balance,
            "energy_ledger_J": {n: float(series[n][-1]) for n in ENERGY_NAMES} if n_rec else {},
            "initial_kinetic_J": integ.ledger.initial_kinetic,
            "kinetic_ratio_max": kinetic_ratio_max(series),
            "quasi_static_check": quasi_static_check(series, sc.model) if sc.model.quasi_static else None,
            "mass_scaling": self.mass_info,
            "damping_alpha": sc.model.damping,
            "damping": damping_summary(sc.model, integ),
            "n_bonds_deleted": len(integ.deletions),
            "n_bonds_unbonded": getattr(system, "n_unbonded", 0),
            "general_contact": integ._contact.summary() if integ._contact is not None else None,
            "bodies": (integ.system.tet_material.summary() if getattr(self.scenario, "bodies", ()) else None),
            "adaptive": system.summary() if system.kind == "adaptive" else None,
            "mesh_quality": {k: v for k, v in self.model.quality.items() if np.isscalar(v)},
            "loads": [{"name": tr.name, "faces": tr.n_faces, "area_m2": tr.area} for tr in self.tractions],
            "momentum_final": series["momentum"][-1].tolist() if n_rec else None,
            "impulse_applied": series["impulse"][-1].tolist() if n_rec else None,
            "errors": comparison.errors,
            "reference": comparison.description,
        }
        if self.error is not None:
            summary["error"] = self.error.one_line()
        return summary


__all__ = ["Run", "execute", "run_scenario", "choose_time_step", "resolve_gauges", "gauge_values"]


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress_bar(integ, t_end, show):
    if not show:
        return _NoBar()
    from tqdm import tqdm

    total = int(np.ceil(t_end / integ.dt))
    return tqdm(total=total, unit="step", file=sys.stderr, mininterval=0.5, dynamic_ncols=True,
                desc="simulating", bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} steps "
                "[{elapsed} elapsed, {remaining} left, {rate_fmt}]")
