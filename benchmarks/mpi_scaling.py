"""Strong scaling of the distributed run on this machine: 1 process vs 1 and 2 MPI ranks.

    python benchmarks/mpi_scaling.py [--element-size 0.00108] [--steps 300] [--with-staged] [--json PATH]
        [--measured PATH] [--markdown docs/mpi-speed.md] [--kind continuum]
    python benchmarks/mpi_scaling.py --from-json PATH [--markdown docs/mpi-speed.md]   # no runs: re-render

Builds the thesis rod (particle mode; ``--kind continuum``: shared nodes, small strain) at the
given element size (0.00108 m: 10^6 tets; the mesh is cached after the first build) and times,
side by side, 1 numba thread per process:

* the one-process run, fused step (what `gdem run` takes) -- the baseline;
* `mpiexec -n 1` and `mpiexec -n 2` (gdem_fracture.parallel.driver.RankRun): the fused step on
  each rank, split around the halo (the blocks a neighbour reads first, their nodes sent, the
  other blocks swept while the messages travel: kernels.fused.FusedStepper._run_split);
* with --with-staged: the one-process and the 2-rank staged step too (halo exchanged before each
  force evaluation, nothing overlapped; the continuum's ranks take the staged step in any case),

each over the same ``--steps`` after a warm-up, and prints us per step, the speed-ups against
the one-process fused run and the 1-rank run, per rank the halo bytes received per step and the
time spent waiting for it (the MPI wait), and one halo exchange timed on its own (200 after the
steps, ranks synchronised: what the messages cost, apart from the ranks' imbalance). Setup (mesh, system, partition, compilation) is not
timed. Needs `pip install -e '.[mpi]'`. About 10 minutes at 10^6 tets (the mesh's first build
and the compilation are most of it).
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
EXCHANGES = 200  # halo exchanges timed on their own after the steps


KIND = {"particles": [], "continuum": ["model.kind=continuum", "model.kinematics=small_strain"]}


def _scene(element_size: float, kind: str = "particles"):
    """The rod scenario with an element size instead of its tet count (a file next to the
    scenario's text in the temp folder; the mesh cache keys on the generator's parameters)."""
    import re
    import tempfile

    import gdem_fracture as gf

    text = re.sub(r"(?m)^n_tets = .*$", f"element_size = {element_size!r}", SCENARIO.read_text(), count=1)
    path = Path(tempfile.gettempdir()) / f"gdem_mpi_scaling_rod_{element_size}.toml"
    path.write_text(text)
    return gf.Simulation.from_toml(path, ["output.plots=false", *KIND[kind]]).scene


def serial(element_size: float, steps: int, fused: bool, kind: str = "particles") -> dict:
    """One process: the serial integrator (fused or staged)."""
    from gdem_fracture.integrator import ExplicitIntegrator
    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step

    scene = _scene(element_size, kind)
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


def worker(element_size: float, steps: int, staged: bool, kind: str = "particles") -> None:
    """Under mpiexec: time RankRun's steps (``staged``: the staged step); rank 0 prints one JSON line."""
    from mpi4py import MPI

    from gdem_fracture.parallel.driver import RankRun

    comm = MPI.COMM_WORLD
    run = RankRun.build(_scene(element_size, kind), comm, fused=False if staged else None)
    dt = run.dt
    run.advance_to(20 * dt)
    comm.Barrier()
    run.halo.wait_s = 0.0
    t0 = time.perf_counter()
    run.advance_to(run.integ.state.time + steps * dt)
    wall = time.perf_counter() - t0
    wait = run.halo.wait_s
    comm.Barrier()
    # the halo exchange on its own (no sweep between: what the messages cost, not the ranks' imbalance)
    u = run.integ.state.u
    t1 = time.perf_counter()
    for _ in range(EXCHANGES):
        run.halo.exchange(u)
    exchange = (time.perf_counter() - t1) / EXCHANGES
    per = comm.gather({"own_tets": run.domain.n_own_tets, "ghost_tets": int(run.domain.tets.size - run.domain.n_own_tets),
                       "halo_bytes_per_step": run.halo.bytes_per_exchange, "wait_us_per_step": 1e6 * wait / steps,
                       "exchange_us": 1e6 * exchange, "step_us": 1e6 * wall / steps}, root=0)
    if comm.Get_rank() == 0:
        step = "fused" if run.fused else "staged"
        print(json.dumps({"case": f"{comm.Get_size()} rank(s), {step} step", "tets": run.global_system.n_tets,
                          "step_us": max(p["step_us"] for p in per), "exchange_us": max(p["exchange_us"] for p in per),
                          "ranks": per}))


def machine_text() -> str:
    from error_vs_time import machine

    return machine()


def _speedups(rows: list[dict]) -> tuple[float, float]:
    one = next(r for r in rows if r["case"].startswith("1 rank"))
    return rows[0]["step_us"], one["step_us"]


def table_text(rows: list[dict], meta: dict) -> str:
    """The rows as the benchmark prints them."""
    base, one = _speedups(rows)
    out = [f"thesis rod, {meta.get('kind', 'particles')}, {rows[0]['tets']} tets, {meta.get('steps', '?')} steps each, 1 numba thread per "
           f"process; load average {meta.get('load_average', float('nan')):.2f}"]
    for r in rows:
        line = (f"  {r['case']:<28} {r['step_us']:10.1f} us/step  speed-up vs 1-process fused {base / r['step_us']:.2f}x,"
                f" vs 1 rank {one / r['step_us']:.2f}x")
        for i, q in enumerate(r.get("ranks", [])):
            line += (f"\n      rank {i}: {q['own_tets']} own + {q['ghost_tets']} ghost tets, halo "
                     f"{q['halo_bytes_per_step']} B/step, waiting {q['wait_us_per_step']:.1f} us/step; "
                     f"one exchange on its own {q['exchange_us']:.1f} us")
        out.append(line)
    return "\n".join(out)


def _shown(path: Path) -> str:
    """``path`` relative to the repository where it lies in it."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def markdown(rows: list[dict], meta: dict, json_path: Path | None) -> str:
    """docs/mpi-speed.md: the table with the command that made it at its top."""
    base, one = _speedups(rows)
    shown = json_path
    if json_path is not None and Path(json_path).resolve().is_relative_to(ROOT):
        shown = Path(json_path).resolve().relative_to(ROOT)
    src = f" (figures in `{shown}`)" if json_path else ""
    cmd = meta.get("command", "python benchmarks/mpi_scaling.py --with-staged")
    outputs = meta.get("outputs", {"json": "benchmarks/results/mpi_scaling_1e6.json",
                                   "measured": "benchmarks/results/mpi_measured.json", "markdown": "docs/mpi-speed.md"})
    given = "".join(f" --{k} {v}" for k, v in outputs.items())
    L = [f"Generated by `{cmd}{given}`" + src + "; do not edit by hand. "
         f"Re-rendered from the JSON without running: `python benchmarks/mpi_scaling.py --from-json "
         f"{outputs.get('json', 'PATH')} --markdown {outputs.get('markdown', 'PATH')}`.", "",
         "# Strong scaling on one machine: 1 process, 1 and 2 MPI ranks", "",
         f"The thesis rod in {'particle' if meta.get('kind', 'particles') == 'particles' else 'continuum (small strain)'}"
         f" mode at {rows[0]['tets']:,} tets, {meta.get('steps', '?')} steps per case after a "
         "warm-up, 1 numba thread per process, the cases side by side in one benchmark "
         f"({meta.get('date', 'date not recorded')}; {meta.get('machine', 'machine not recorded')}; load average "
         f"{meta.get('load_average', float('nan')):.2f} at the end, the benchmark's own processes). Setup (mesh, "
         "system, partition, compilation) is not timed. See [parallel.md](parallel.md) for which step a rank takes.", "",
         "| case | us per step | vs one process (fused) | vs 1 rank | own + ghost tets per rank | halo received per "
         "rank (B/step) | in the MPI wait per step (us) | one exchange on its own (us) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ranks = r.get("ranks", [])
        cells = [r["case"], f"{r['step_us']:,.0f}", f"{base / r['step_us']:.2f}x", f"{one / r['step_us']:.2f}x",
                 " / ".join(f"{q['own_tets']:,} + {q['ghost_tets']}" for q in ranks),
                 " / ".join(f"{q['halo_bytes_per_step']:,}" for q in ranks),
                 " / ".join(f"{q['wait_us_per_step']:,.0f}" for q in ranks),
                 " / ".join(f"{q['exchange_us']:,.0f}" for q in ranks)]
        L.append("| " + " | ".join(cells) + " |")
    two = [r for r in rows if r["case"].startswith("2 rank") and "fused" in r["case"]]
    if two:
        floor = " (issue 16's floor: 1.6x at 10^6 tets, particles)" if meta.get("kind", "particles") == "particles" else ""
        L += ["", f"2 fused ranks: {base / two[0]['step_us']:.2f}x the one-process fused run{floor}. The fused ranks "
              "sweep the blocks (the continuum: the node rows) a neighbour reads first, post the messages, sweep the "
              "other blocks in 4 pieces with the messages' progress polled between them, then wait: the exchange "
              "overlaps the interior sweep; the staged ranks exchange before the forces, with nothing to overlap. "
              "\"One exchange on its own\": 200 exchanges after the steps, no sweep between (what the messages "
              "cost on this machine, apart from the ranks' imbalance); the cost model of [scaling.md](scaling.md) "
              "takes its latency from it."]
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--element-size", type=float, default=0.00108)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--with-staged", action="store_true", help="also the one-process and the 2-rank staged step")
    ap.add_argument("--staged", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--measured", type=Path, default=None,
                    help="write the 1- and 2-rank figures for the cost model (python -m gdem_fracture.parallel.cost_model "
                         "--measured PATH)")
    ap.add_argument("--markdown", type=Path, default=None, help="write the table as a generated report (docs/mpi-speed.md)")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="no runs: the table of a --json file written before (with --markdown: re-render the report)")
    ap.add_argument("--kind", choices=sorted(KIND), default="particles", help="the rod's mode (default particles)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        rows, meta = (saved, {}) if isinstance(saved, list) else (saved["rows"], saved["meta"])
        print(table_text(rows, meta))
        if args.markdown:
            args.markdown.write_text(markdown(rows, meta, args.from_json))
        return
    if args.worker:
        from mpi4py import MPI

        try:
            worker(args.element_size, args.steps, args.staged, args.kind)
        except BaseException:  # one rank's error must not leave the others waiting
            import traceback

            traceback.print_exc()
            MPI.COMM_WORLD.Abort(1)
        return
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    numba.set_num_threads(1)
    rows = [serial(args.element_size, args.steps, True, args.kind)]
    if args.with_staged:
        rows.append(serial(args.element_size, args.steps, False, args.kind))
    mpiexec = str(Path(sys.executable).parent / "mpiexec")
    ranks = {}
    # the continuum's ranks take the staged step anyway (parallel.driver.RankRun): no second 2-rank case
    staged_ranks = args.with_staged and args.kind == "particles"
    for n, staged in ((1, False), (2, False)) + (((2, True),) if staged_ranks else ()):
        cmd = [mpiexec, "-n", str(n), sys.executable, __file__, "--worker", "--element-size", str(args.element_size),
               "--steps", str(args.steps), "--kind", args.kind] + (["--staged"] if staged else [])
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
        if p.returncode != 0:
            sys.exit(f"mpiexec -n {n} failed:\n{p.stderr[-2000:]}")
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
        if not staged:
            ranks[n] = rows[-1]
    meta = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "steps": args.steps, "kind": args.kind,
            "element_size": args.element_size, "load_average": os.getloadavg()[0], "machine": machine_text(),
            "command": "python benchmarks/mpi_scaling.py" + (" --with-staged" if args.with_staged else "")
            + (f" --element-size {args.element_size}" if args.element_size != 0.00108 else "")
            + (f" --steps {args.steps}" if args.steps != 300 else "")
            + (f" --kind {args.kind}" if args.kind != "particles" else ""),
            "outputs": {k: _shown(v) for k, v in (("json", args.json), ("measured", args.measured),
                                                  ("markdown", args.markdown)) if v is not None}}
    print(table_text(rows, meta))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "meta": meta}, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(markdown(rows, meta, args.json))
    if args.measured:  # the cost model's input (gdem_fracture.parallel.cost_model.model_from_measured)
        one, two = ranks[1], ranks[2]
        measured = {"one_rank": [{"step_seconds": one["step_us"] * 1e-6, "tets": one["tets"]}],
                    "multi_rank": [{"step_seconds": two["step_us"] * 1e-6, "ranks": 2,
                                    "tets_max": max(q["own_tets"] for q in two["ranks"]),
                                    "halo_bytes_max": max(q["halo_bytes_per_step"] for q in two["ranks"]),
                                    "neighbours_max": 1, "exchange_seconds": two["exchange_us"] * 1e-6,
                                    "wait_seconds": [q["wait_us_per_step"] * 1e-6 for q in two["ranks"]]}],
                    "source": f"python benchmarks/mpi_scaling.py --element-size {args.element_size} --steps {args.steps}",
                    "load_average": os.getloadavg()[0]}
        args.measured.write_text(json.dumps(measured, indent=2) + "\n")


if __name__ == "__main__":
    main()
