"""Cost of one explicit step of a fracture scene (bilinear law + damage_reaches_one + contact).

    python benchmarks/bench_fracture_step.py [--scenarios coarse full] [--steps 2000] [--warm 2000] [--reps 5]

Builds scenarios/petersson_beam_coarse.toml and scenarios/petersson_beam.toml as `gdem run`
does (mesh, loads, mass scaling, dt), advances ``--warm`` steps (so the state holds some
damage), then times ``--steps`` full steps (integrator.advance_to, as a run takes them) ``--reps``
times (wall clock; the stepping thread's CPU time is printed too, it is less sensitive to other
jobs on the machine), and each stage on its own on the same state: element kernel, bond kernel (law +
contact, with the fused failure check where the engine has it), failure stage (fail_bonds after
the bond kernel, as in a step), and the rest (Verlet
update, loads, ledger, Python; the step's CPU time less the stages). Prints medians in ns per
tet-step and per bond-step (the stages in CPU time of the stepping thread).
One thread unless GDEM_NUM_THREADS says otherwise.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIOS = {"coarse": ROOT / "scenarios" / "petersson_beam_coarse.toml",
             "full": ROOT / "scenarios" / "petersson_beam.toml"}


def build(path):
    import numba

    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.kernels import threads_for
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step
    from gdem_fracture.scenario.loader import load_scenario
    from gdem_fracture.stable_dt import mass_scaling

    sc = load_scenario(path, ())
    system = build_model(sc).system
    numba.set_num_threads(threads_for(system.n_tets))
    tractions, velocities = resolve_loads(system, sc.loads)
    if sc.time.mass_scaling_dt:
        mass_scaling(system, sc.time.mass_scaling_dt, sc.time.safety_factor)
    dt, _ = choose_time_step(sc, system)
    integ = ExplicitIntegrator(system, tractions, velocities, dt, damping=sc.model.damping)
    return sc, system, integ


def timed(fn, n, clock=time.perf_counter):
    t0 = clock()
    for _ in range(n):
        fn()
    return (clock() - t0) / n


def timed_steps(integ, steps):
    """(wall, cpu) seconds per step of ``steps`` steps taken as a run takes them (advance_to)."""
    t0, c0 = time.perf_counter(), time.thread_time()
    n = integ.advance_to(integ.state.time + steps * integ.dt)
    return (time.perf_counter() - t0) / n, (time.thread_time() - c0) / n


def bench(name, path, steps, warm, reps):
    from gdem_fracture.kernels.tet_element import NO_STRESS, element_forces

    sc, system, integ = build(path)
    T, nb = system.n_tets, system.n_bonds
    integ.advance_to(integ.state.time + warm * integ.dt)
    s = integ.state
    runs = [timed_steps(integ, steps) for _ in range(reps)]
    full = [w for w, _ in runs]
    cpu = statistics.median(c for _, c in runs)

    g = system.geometry
    u, f = s.u, np.zeros_like(s.u)
    no_e = np.zeros(0)

    def element():
        element_forces(u, f, g.grad, g.volume, system.lam, system.mu, system.corotational, no_e, NO_STRESS)

    ft = system.assembly.face_table
    no_e4 = np.zeros((4, 0))

    def bonds():
        if hasattr(system, "_bond_stage"):
            system._bond_stage(u, f, no_e4)
        else:  # the engine before the fused kernels
            system._kernel(system.reference, u, f, ft.coef, ft.own, ft.partner, ft.bond, system.contact,
                           system.contact_stiffness, system._params, system._pfield, system.state_old,
                           system.state_new, no_e4)

    def bonds_and_failure():  # as a step does it: the bond kernel, then the deletion stage
        bonds()
        system.fail_bonds(u, s.time)

    stages = {}
    n_stage = max(50, steps // 4)
    # the failure stage deletes nothing more here: a second call on the same state finds no bond
    for label, fn in (("element kernel", element), ("bond kernel", bonds), ("failure stage", bonds_and_failure)):
        fn()
        stages[label] = statistics.median(timed(fn, n_stage, time.thread_time) for _ in range(reps))
    stages["failure stage"] = max(0.0, stages["failure stage"] - stages["bond kernel"])
    t_full = statistics.median(full)
    stages["rest (Verlet, loads, ledger, Python)"] = max(0.0, cpu - sum(stages.values()))
    print(f"{name}: {T} tets, {nb} bonds, {int((system.active == 0).sum())} bonds deleted or unbonded "
          f"after {warm} steps; {steps} steps x {reps} reps")
    print(f"  full step: {t_full * 1e6:8.1f} us = {t_full / T * 1e9:7.1f} ns/tet-step = "
          f"{t_full / nb * 1e9:7.1f} ns/bond-step  (wall: min {min(full) / T * 1e9:.1f}, max "
          f"{max(full) / T * 1e9:.1f}; CPU time of the stepping thread {cpu / T * 1e9:.1f} ns/tet-step)")
    print("  stages (CPU time of the stepping thread):")
    for label, t in stages.items():
        print(f"  {label:38s} {t * 1e6:8.1f} us  {t / T * 1e9:7.1f} ns/tet  {t / nb * 1e9:7.1f} ns/bond")
    return t_full / T


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["coarse", "full"], choices=list(SCENARIOS))
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--warm", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    for name in args.scenarios:
        bench(name, SCENARIOS[name], args.steps, args.warm, args.reps)


if __name__ == "__main__":
    main()
