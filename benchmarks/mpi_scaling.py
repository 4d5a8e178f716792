"""Strong scaling of the distributed run on this machine: 1 process vs 1 and 2 MPI ranks.

    python benchmarks/mpi_scaling.py [--element-size 0.0014] [--steps 400] [--json PATH]

Builds the thesis rod (particle mode) at the given element size (0.0014 m: about 10^6 tets;
the mesh is cached after the first build) and times, side by side:

* the one-process run: the fused step (what `gdem run` takes) and the staged step;
* `mpiexec -n 1` and `mpiexec -n 2` (gdem_fracture.parallel.driver.RankRun, the staged step on
  each rank, halo exchange before each force evaluation),

each over the same ``--steps`` after a warm-up, and prints us per step, the speed-up against the
one-process fused run, per rank the halo bytes received per step and the time spent waiting for
the halo (the MPI wait). Setup (mesh, system, partition) is not timed. Needs `pip install -e '.[mpi]'`.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"


def _scene(element_size: float):
    """The rod scenario with an element size instead of its tet count (a file next to the
    scenario's text in the temp folder; the mesh cache keys on the generator's parameters)."""
    import re
    import tempfile

    import gdem_fracture as gf

    text = re.sub(r"(?m)^n_tets = .*$", f"element_size = {element_size!r}", SCENARIO.read_text(), count=1)
    path = Path(tempfile.gettempdir()) / f"gdem_mpi_scaling_rod_{element_size}.toml"
    path.write_text(text)
    return gf.Simulation.from_toml(path, ["output.plots=false"]).scene


def serial(element_size: float, steps: int, fused: bool) -> dict:
    """One process: the serial integrator (fused or staged)."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step

    scene = _scene(element_size)
    system = build_model(scene).system
    tractions, velocities = resolve_loads(system, scene.loads)
    dt, _ = choose_time_step(scene, system)
    integ = ExplicitIntegrator(system, tractions, velocities, dt, fused=fused)
    integ.advance_to(20 * dt)  # warm-up
    t0 = time.perf_counter()
    integ.advance_to(integ.state.time + steps * dt)
    wall = time.perf_counter() - t0
    return {"case": f"1 process, {'fused' if integ._fused is not None else 'staged'} step", "tets": system.n_tets,
            "step_us": 1e6 * wall / steps}


def worker(element_size: float, steps: int) -> None:
    """Under mpiexec: time RankRun's steps; rank 0 prints one JSON line."""
    from mpi4py import MPI

    from gdem_fracture.parallel.driver import RankRun

    comm = MPI.COMM_WORLD
    run = RankRun.build(_scene(element_size), comm)
    dt = run.dt
    run.advance_to(20 * dt)
    comm.Barrier()
    run.halo.wait_s = 0.0
    t0 = time.perf_counter()
    run.advance_to(run.integ.state.time + steps * dt)
    wall = time.perf_counter() - t0
    comm.Barrier()
    per = comm.gather({"own_tets": run.domain.n_own_tets, "ghost_tets": int(run.domain.tets.size - run.domain.n_own_tets),
                       "halo_bytes_per_step": run.halo.bytes_per_exchange, "wait_us_per_step": 1e6 * run.halo.wait_s / steps,
                       "step_us": 1e6 * wall / steps}, root=0)
    if comm.Get_rank() == 0:
        print(json.dumps({"case": f"{comm.Get_size()} rank(s), staged step", "tets": run.global_system.n_tets,
                          "step_us": max(p["step_us"] for p in per), "ranks": per}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--element-size", type=float, default=0.0014)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--measured", type=Path, default=None,
                    help="write the 1- and 2-rank figures for the cost model (python -m gdem_fracture.parallel.cost_model "
                         "--measured PATH)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.element_size, args.steps)
        return
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    numba.set_num_threads(1)
    rows = [serial(args.element_size, args.steps, True), serial(args.element_size, args.steps, False)]
    mpiexec = str(Path(sys.executable).parent / "mpiexec")
    for n in (1, 2):
        p = subprocess.run([mpiexec, "-n", str(n), sys.executable, __file__, "--worker", "--element-size",
                            str(args.element_size), "--steps", str(args.steps)], capture_output=True, text=True,
                           env=env, cwd=ROOT)
        if p.returncode != 0:
            sys.exit(f"mpiexec -n {n} failed:\n{p.stderr[-2000:]}")
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    base = rows[0]["step_us"]
    print(f"thesis rod, particles, {rows[0]['tets']} tets, {args.steps} steps each, 1 numba thread per process; "
          f"load average {os.getloadavg()[0]:.2f}")
    for r in rows:
        line = f"  {r['case']:<32} {r['step_us']:10.1f} us/step  speed-up vs 1-process fused {base / r['step_us']:.2f}x"
        for i, q in enumerate(r.get("ranks", [])):
            line += (f"\n      rank {i}: {q['own_tets']} own + {q['ghost_tets']} ghost tets, halo "
                     f"{q['halo_bytes_per_step']} B/step, waiting {q['wait_us_per_step']:.1f} us/step")
        print(line)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    if args.measured:  # the cost model's input (gdem_fracture.parallel.cost_model.model_from_measured)
        one, two = rows[2], rows[3]
        measured = {"one_rank": [{"step_seconds": one["step_us"] * 1e-6, "tets": one["tets"]}],
                    "multi_rank": [{"step_seconds": two["step_us"] * 1e-6, "ranks": 2,
                                    "tets_max": max(q["own_tets"] for q in two["ranks"]),
                                    "halo_bytes_max": max(q["halo_bytes_per_step"] for q in two["ranks"]),
                                    "neighbours_max": 1}],
                    "source": f"python benchmarks/mpi_scaling.py --element-size {args.element_size} --steps {args.steps}",
                    "load_average": os.getloadavg()[0]}
        args.measured.write_text(json.dumps(measured, indent=2) + "\n")


if __name__ == "__main__":
    main()
