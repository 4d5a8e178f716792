"""One run end to end: build, choose the step, integrate, record, compare, report (the driver
behind :class:`gdem_fracture.api.Simulation`)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import gdem_fracture
from gdem_fracture.errors import GdemError, InputError, UnstableRunError
from gdem_fracture.interrupts import RunInterrupted
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.loads.nodal import resolve_loads
from gdem_fracture.model_builder import build_model
from gdem_fracture.checkpoint import restore, write_checkpoint
from gdem_fracture.output.results_file import ENERGY_NAMES, ResultsFile, write_field_snapshot
from gdem_fracture.systems import DELETION_FIELDS
from gdem_fracture.output.xdmf import write_xdmf
from gdem_fracture.reference.comparison import compare_with_reference, momentum_errors
from gdem_fracture.report.fracture import fracture_summary
from gdem_fracture.sampling import section_average_matrix
from gdem_fracture.scene import Scenario
from gdem_fracture.stable_dt import StableStep, mass_scaling, stable_time_step


def choose_time_step(scenario: Scenario, system):
    """(dt, StableStep). A user dt above the stable limit is refused."""
    stable = stable_time_step(system)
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
            f"(set by the {stable.limiting_part} of tet {stable.limiting_tet})",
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
            log=print, stop_after_outputs: int | None = None, overwrite: bool = False) -> dict:
    """Build, choose the step, integrate, record, compare and report one run into folder ``out``.

    ``mesh``: a TetMesh given from Python (else the scenario's mesh is built); ``checkpoint``:
    a checkpoint read from ``out`` to continue from. Returns the summary dict (also written to
    out/summary.json). ``stop_after_outputs`` ends the run early after that many output steps
    (for tests of resuming). ``wall_time_s`` covers everything from here to the summary,
    plots included.

    The folder is claimed for this run (a lock; a folder holding another run's results is
    refused unless ``overwrite``), and SIGINT / SIGTERM end the run cleanly at the next output
    step: a final checkpoint, a readable results.h5 and summary.json with status
    "interrupted", then :class:`~gdem_fracture.interrupts.RunInterrupted` (exit code 130 / 143).
    """
    from gdem_fracture.interrupts import InterruptGuard
    from gdem_fracture.output.run_folder import claim

    out = prepare_output_dir(out)
    fix = f"results so far are in {out}; continue with gdem run --resume {out}"
    with claim(out, overwrite=overwrite, resume=checkpoint is not None), \
            InterruptGuard(fix=fix, notify=log or None, raise_at_once=False) as guard:
        # raise_at_once=False: a signal only sets a flag, polled between the phases and output
        # steps, so no library call (gmsh, HDF5, a law) ever sees an exception in its middle
        return _execute(scenario, out, guard, mesh=mesh, checkpoint=checkpoint, progress=progress, log=log,
                        stop_after_outputs=stop_after_outputs)


def _execute(scenario: Scenario, out: Path, guard, *, mesh, checkpoint, progress, log, stop_after_outputs) -> dict:
    t_wall0 = time.perf_counter()
    log = log or (lambda *a: None)
    ckpt = checkpoint
    if ckpt is None:  # what a run interrupted before its first checkpoint restarts from
        (out / "scenario.json").write_text(json.dumps({"document": scenario.document, "source": str(
            scenario.source or "")}, default=str) + "\n")
    try:
        return _stepped(scenario, out, guard, t_wall0, mesh=mesh, ckpt=ckpt, progress=progress, log=log,
                        stop_after_outputs=stop_after_outputs)
    except RunInterrupted as exc:
        if not (out / "summary.json").exists():
            # stopped while meshing or choosing the step: nothing to keep but the reason
            (out / "summary.json").write_text(json.dumps({"scenario": scenario.name, "status": "interrupted",
                                                          "phase": "setup", "error": exc.one_line()}) + "\n")
        raise


def _stepped(scenario, out, guard, t_wall0, *, mesh, ckpt, progress, log, stop_after_outputs) -> dict:
    log(f"{scenario.name}: building the mesh and the {scenario.model.kind} system")
    model = build_model(scenario, mesh)
    guard.check()
    system = model.system
    import numba

    from gdem_fracture.kernels import threads_for

    n_threads = threads_for(system.n_tets)
    numba.set_num_threads(n_threads)
    tractions, velocities = resolve_loads(system, scenario.loads)
    mass_info = None
    if scenario.time.mass_scaling_dt:
        mass_info = mass_scaling(system, scenario.time.mass_scaling_dt, scenario.time.safety_factor)
    gauges = resolve_gauges(system, scenario.output.gauges)
    if ckpt is None:
        dt, stable = choose_time_step(scenario, system)
        stable_info = stable.as_dict()
    else:
        dt, stable_info = float(ckpt["dt"]), ckpt["stable"]
    guard.check()
    t_setup = time.perf_counter() - t_wall0
    q = model.quality
    log(f"{scenario.name}: {system.n_tets} tets, {system.n_bonds} bonds, {system.kind} mode; "
        f"mesh quality min {q['min']:.3f} (tet {q['worst_tet']}), mean {q['mean']:.3f}")
    log(f"  {StableStep(**stable_info).describe()}; dt = {dt:.4g} s "
        f"(safety factor {dt / stable_info['dt_stable']:.3f})")

    spec_out = scenario.output
    positions = list(spec_out.sections)
    sampler = section_average_matrix(system.mesh, system.cells, system.n_nodes, spec_out.section_axis, positions) \
        if positions else None
    extras = {"reactions": (len(velocities), 3), "gauges": (len(gauges),)}
    results = ResultsFile(out / "results.h5", scenario, system, positions, spec_out.section_axis,
                          gdem_fracture.__version__, extras=extras)
    for name, labels in (("gauges", [g[0] for g in gauges]), ("reactions", [v.name for v in velocities])):
        if labels:
            results.f[f"series/{name}"].attrs["names"] = labels
    integ = ExplicitIntegrator(system, tractions, velocities, dt, damping=scenario.model.damping)
    snapshots: list[tuple[float, str]] = []
    k_start, elapsed_before = 0, 0.0
    if ckpt is not None:
        restore(integ, ckpt)
        results.replay(ckpt["buffers"])
        snapshots = list(ckpt["snapshots"])
        # the output step the checkpoint stands at, on this run's grid (resume may change the
        # output interval to one whose grid passes through the checkpoint: resume_policy)
        k_start = int(round(float(ckpt["time"]) / scenario.time.output_interval))
        elapsed_before = float(ckpt["elapsed"])
    n_out = int(round(scenario.time.end / scenario.time.output_interval))
    field_every = (int(round(spec_out.field_interval / scenario.time.output_interval))
                   if spec_out.field_interval > 0 else 0)
    status = "running"
    error = None
    t_loop0 = time.perf_counter()
    last_checkpoint = time.monotonic()
    show = spec_out.progress if progress is None else progress
    bar = _progress_bar(integ, scenario.time.end, show)
    bar.update(integ.state.step)

    def record():
        led = integ.measure()
        s = integ.state
        if sampler is not None:
            sec_v, sec_u = sampler @ s.v.T, sampler @ s.u.T
        else:
            sec_v = sec_u = np.zeros((0, 3))
        results.append(s.time, led, sec_v, sec_u,
                       {"reactions": integ.reactions(), "gauges": gauge_values(gauges, s.u)})

    def save_checkpoint(k):
        results.flush()  # results.h5 holds every record the checkpoint does
        write_checkpoint(out, scenario=scenario, dt=dt, stable=stable_info, integ=integ, k_out=k,
                         buffers=results.buffers, snapshots=snapshots,
                         elapsed=elapsed_before + time.perf_counter() - t_wall0)

    k_done = k_start
    try:
        if ckpt is None:
            with guard.critical():
                record()
        for k in range(k_start + 1, n_out + 1):
            with guard.critical():  # a signal here takes effect once this output step is complete
                n = integ.advance_to(k * scenario.time.output_interval)
                record()
                if field_every and k % field_every == 0:
                    name = write_field_snapshot(out, len(snapshots), integ.state.time, integ.state.u, integ.state.v)
                    snapshots.append((integ.state.time, name))
                    write_xdmf(out / "fields.xdmf", "results.h5", system.n_nodes, system.n_tets, snapshots)
                    results.flush()
                k_done = k
                bar.update(n)
                if spec_out.checkpoint_interval > 0 and \
                        time.monotonic() - last_checkpoint >= spec_out.checkpoint_interval:
                    save_checkpoint(k)
                    last_checkpoint = time.monotonic()
            guard.check()
            if stop_after_outputs is not None and k - k_start >= stop_after_outputs:
                with guard.critical():
                    save_checkpoint(k)
                status = "stopped"
                break
        else:
            status = "finished"
            if spec_out.checkpoint_interval > 0:
                # the end state, so that "the last checkpoint" (the fracture report reads the law
                # state from it) does not depend on how fast the machine ran the steps
                with guard.critical():
                    save_checkpoint(n_out)
    except UnstableRunError as exc:
        status = "unstable"
        error = exc
    except (RunInterrupted, KeyboardInterrupt) as exc:  # KeyboardInterrupt: no guard outside the main thread
        status = "interrupted"
        error = exc if isinstance(exc, RunInterrupted) else RunInterrupted(fix=guard_fix(out))
        with guard.critical():
            save_checkpoint(k_done)  # --resume continues from the last complete output step
    finally:
        bar.close()
    t_loop = time.perf_counter() - t_loop0
    with guard.critical():  # the outputs are written whole, whatever signal comes now
        return _finish(scenario, out, locals())


def guard_fix(out) -> str:
    return f"results so far are in {out}; continue with gdem run --resume {out}"


def _finish(scenario, out, run) -> dict:
    """Everything after the loop: deletions, reference comparison, plots, summary.json."""
    results, integ, system, model = run["results"], run["integ"], run["system"], run["model"]
    positions, tractions, status, error = run["positions"], run["tractions"], run["status"], run["error"]
    ckpt, spec_out, dt, stable_info = run["ckpt"], run["spec_out"], run["dt"], run["stable_info"]
    t_setup, t_loop, t_wall0, elapsed_before = run["t_setup"], run["t_loop"], run["t_wall0"], run["elapsed_before"]
    n_threads, mass_info, log = run["n_threads"], run["mass_info"], run["log"]
    series = {name: results.series(name) for name in ("time", "momentum", "impulse") + ENERGY_NAMES}
    if integ.deletions:
        results.write_deletions(integ.deletions, DELETION_FIELDS)
    n_rec = len(series["time"])
    sec_v_all = results.series("section_velocity").reshape(n_rec, len(positions), 3)
    sec_u_all = results.series("section_displacement").reshape(n_rec, len(positions), 3)
    comparison = compare_with_reference(scenario, system, tractions, series["time"], sec_v_all, sec_u_all,
                                        positions)
    comparison.errors.update(momentum_errors(tractions, series["momentum"], series["impulse"]))
    for name, data in comparison.reference_series.items():
        results.write_reference(name, data)
    results.close(status)
    if spec_out.plots and len(series["time"]) > 1:
        from gdem_fracture.output.report_plots import write_run_plots

        write_run_plots(out, series, positions, sec_v_all, sec_u_all, comparison, spec_out.section_axis)

    largest = max(float(np.max(np.abs(series[n]))) for n in ENERGY_NAMES if n != "balance_residual")
    balance = float(np.max(np.abs(series["balance_residual"])) / largest) if largest > 0 else 0.0
    summary = {
        "scenario": scenario.name,
        "status": status,
        "gdem_version": gdem_fracture.__version__,
        "mode": system.kind,
        "wall_time_s": None,  # set last, so that it covers everything
        "setup_time_s": t_setup,
        "loop_time_s": t_loop,
        "resumed": ckpt is not None,
        "n_tets": system.n_tets,
        "n_bonds": system.n_bonds,
        "n_nodes": system.n_nodes,
        "n_steps": integ.state.step,
        "t_end": integ.state.time,
        "dt": dt,
        "dt_stable": stable_info["dt_stable"],
        "safety_factor": dt / stable_info["dt_stable"],
        "stable_step": stable_info,
        "threads": n_threads,
        "tet_steps_per_s": system.n_tets * (integ.state.step - (int(ckpt["step"]) if ckpt else 0)) / t_loop
        if t_loop > 0 else None,
        "energy_balance_error": balance,
        "energy_ledger_J": {n: float(series[n][-1]) for n in ENERGY_NAMES} if n_rec else {},
        "kinetic_ratio_max": _kinetic_ratio_max(series),
        "quasi_static_check": _quasi_static_check(series, scenario.model) if scenario.model.quasi_static else None,
        "mass_scaling": mass_info,
        "damping_alpha": scenario.model.damping,
        "n_bonds_deleted": len(integ.deletions),
        "n_bonds_unbonded": getattr(system, "n_unbonded", 0),
        "mesh_quality": {k: v for k, v in model.quality.items() if np.isscalar(v)},
        "loads": [{"name": tr.name, "faces": tr.n_faces, "area_m2": tr.area} for tr in tractions],
        "momentum_final": series["momentum"][-1].tolist() if len(series["time"]) else None,
        "impulse_applied": series["impulse"][-1].tolist() if len(series["time"]) else None,
        "errors": comparison.errors,
        "reference": comparison.description,
    }
    if error is not None:
        summary["error"] = error.one_line()
    summary = fracture_summary(out, scenario, summary, model=model, log=log)
    wall = elapsed_before + time.perf_counter() - t_wall0
    summary["wall_time_s"] = wall
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    log(f"  {status}: {integ.state.step} steps in {t_loop:.2f} s loop, {wall:.2f} s wall; "
        f"energy balance error {balance:.2e}")
    for key, val in comparison.errors.items():
        log(f"  {key} = {val:.4g}" if isinstance(val, float) else f"  {key} = {val}")
    log(f"  results: {out}")
    qs = summary["quasi_static_check"]
    if qs and not qs["ok"]:
        log(f"gdem: warning: {qs['message']}")
    if error is not None:
        raise error
    return summary


def resolve_gauges(system, specs) -> list[tuple]:
    """[(name, nodes, minus_nodes or None, unit direction)] on the system's nodes: the nodes a
    gauge's selector picks plus those at its points (the mesh node nearest to each point, within
    the gauge's tolerance; every particle copy of that mesh node)."""
    from gdem_fracture.selectors import describe, point_mask

    pts = system.mesh.points
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    in_body = np.unique(system.mesh_node)

    def at_points(g, points, key):
        tol = g.tolerance if g.tolerance is not None else 1e-6 * diag
        picked = []
        for p in points:
            dist = np.linalg.norm(pts[in_body] - np.asarray(p, float), axis=1)
            k = int(np.argmin(dist))
            if dist[k] > tol:
                raise InputError(f"[output] gauge '{g.name}' {key} {list(p)}: the nearest node is at "
                                 f"{[float(f'{c:.6g}') for c in pts[in_body[k]]]}, {dist[k]:.3g} m away "
                                 f"(tolerance {tol:.3g} m)",
                                 "give the coordinates of a mesh node, or set the gauge's tolerance = <m> "
                                 "to take the nearest node within it")
            picked.append(in_body[dist <= dist[k] + 1e-9 * diag])
        return np.isin(system.mesh_node, np.concatenate(picked))

    out = []
    for g in specs:
        sets = []
        for sel, points, key in ((g.nodes, getattr(g, "points", ()), "point"),
                                 (g.minus, getattr(g, "minus_points", ()), "minus_point")):
            if sel is None and not points:
                sets.append(None)
                continue
            mask = np.zeros(len(system.mesh_node), bool)
            if sel is not None:
                mask = point_mask(system.mesh, sel)[system.mesh_node]
                if not mask.any():
                    raise InputError(f"[output] gauge '{g.name}' ({describe(sel)}) selects no node",
                                     "widen the gauge's node selection")
            if points:
                mask = mask | at_points(g, points, key)
            sets.append(np.nonzero(mask)[0])
        d = np.asarray(g.direction, float)
        out.append((g.name, sets[0], sets[1], d / np.linalg.norm(d)))
    return out


def gauge_values(gauges, u) -> np.ndarray:
    vals = np.zeros(len(gauges))
    for i, (_, a, b, d) in enumerate(gauges):
        vals[i] = float(d @ u[:, a].mean(axis=1)) - (float(d @ u[:, b].mean(axis=1)) if b is not None else 0.0)
    return vals


def _internal_energy(series) -> np.ndarray:
    """Stored (recoverable) energy per record: tet strain + bond + contact."""
    return series["tet_strain"] + series["bond"] + series["contact"]


def _kinetic_ratio_max(series) -> float | None:
    """Largest kinetic / internal energy once the internal energy is established (> 1 % of its max)."""
    internal = _internal_energy(series)
    if len(internal) == 0 or internal.max() <= 0:
        return None
    on = internal > 0.01 * internal.max()
    return float(np.max(series["kinetic"][on] / internal[on]))


def _quasi_static_check(series, model) -> dict:
    """Is a run meant to be quasi-static ([model] quasi_static = true) slow enough? The largest
    kinetic / internal energy over the records from the internal energy's first reaching 1 % of
    its maximum up to that maximum (the pre-peak branch of a softening test), against
    [model] kinetic_ratio_limit."""
    internal = _internal_energy(series)
    limit = float(model.kinetic_ratio_limit)
    if len(internal) == 0 or internal.max() <= 0:
        return {"kinetic_ratio_prepeak": None, "limit": limit, "ok": True, "message": "no internal energy recorded"}
    peak = int(np.argmax(internal))
    on = np.flatnonzero(internal[: peak + 1] > 0.01 * internal.max())
    ratio = series["kinetic"][on] / internal[on]
    k = int(np.argmax(ratio))
    worst, t_worst = float(ratio[k]), float(series["time"][on[k]])
    ok = worst <= limit
    msg = (f"kinetic energy reached {worst:.1%} of the internal energy at t = {t_worst:.4g} s, before the internal "
           f"energy peaks (limit {limit:.0%}): the loading is too fast to be quasi-static. Fix: lengthen the loading "
           "(the ramp's duration, a lower velocity), or add mass-proportional damping ([model] damping)")
    return {"kinetic_ratio_prepeak": worst, "at_time_s": t_worst, "limit": limit, "ok": ok,
            "message": "kinetic ratio within the limit" if ok else msg}


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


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
