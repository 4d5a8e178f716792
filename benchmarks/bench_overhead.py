"""What a run costs around its kernels: the engine's whole run against a plain scipy FE script.

    python benchmarks/bench_overhead.py [--n-tets 4600] [--end 2.6e-4] [--repeat 2]

Two measurements, side by side in one process (issue 13, "no overhead around the kernels"):

1. ``gdem run scenarios/thesis_rod_longitudinal.toml`` as a user runs it (the CLI's own code
   path, ``Simulation.from_toml(...).run(...)``), warm caches (a first run fills the numba and
   mesh caches): wall time of the whole run against the time of its stepping loop.
2. The same rod in continuum mode (shared nodes, small strain, K -> infinity), 4-5k tets over
   0.26 ms, against the baseline: a plain central-difference FE script in numpy + scipy on the
   *same* mesh -- linear-tet stiffness assembled into a scipy.sparse matrix, lumped mass, the
   traction of the same faces, ``u += dt v`` / ``v += dt M^-1 (f - K u)`` with ``K @ u`` per
   step, section velocities recorded each output interval. This is what a 60-line scikit-fem +
   scipy script does (scikit-fem would only assemble the same P1 matrix), written here with
   numpy alone so the benchmark needs no extra dependency. Both are scored with the engine's
   own reference comparison (the analytic semi-infinite rod at mid-rod), so "the same error"
   is checked, not assumed.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

ROOT = Path(__file__).resolve().parents[1]
ROD = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"


def engine_run(overrides, out):
    """Wall time of the whole run (what the user waits for) and the run's own summary."""
    import gdem_fracture as gf

    t0 = time.perf_counter()
    res = gf.Simulation.from_toml(ROD, overrides).run(out=out, progress=False)
    return time.perf_counter() - t0, res


def p1_stiffness(points, tets, E, nu):
    """The linear-tet (P1) elasticity matrix, (3n, 3n) CSR, dofs interleaved (x0 y0 z0 x1 ...)."""
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    X = points[tets]  # (T, 4, 3)
    J = X[:, 1:, :] - X[:, :1, :]  # rows: edges
    vol = np.linalg.det(J) / 6.0
    G = np.linalg.inv(J)  # grad of barycentrics 1..3 = columns of inv(J)
    grads = np.concatenate([-G.sum(axis=2, keepdims=True), G], axis=2).transpose(0, 2, 1)  # (T, 4, 3)
    # B (T, 6, 12), Voigt: xx yy zz yz xz xy
    T = len(tets)
    B = np.zeros((T, 6, 12))
    for a in range(4):
        gx, gy, gz = grads[:, a, 0], grads[:, a, 1], grads[:, a, 2]
        B[:, 0, 3 * a] = gx
        B[:, 1, 3 * a + 1] = gy
        B[:, 2, 3 * a + 2] = gz
        B[:, 3, 3 * a + 1], B[:, 3, 3 * a + 2] = gz, gy
        B[:, 4, 3 * a], B[:, 4, 3 * a + 2] = gz, gx
        B[:, 5, 3 * a], B[:, 5, 3 * a + 1] = gy, gx
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[np.arange(3), np.arange(3)] += 2 * mu
    D[np.arange(3, 6), np.arange(3, 6)] = mu
    Ke = np.einsum("tia,ij,tjb,t->tab", B, D, B, vol)
    dofs = (3 * tets[:, :, None] + np.arange(3)).reshape(T, 12)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    n = 3 * len(points)
    return sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(n, n)), vol


def baseline_run(mesh, material, box, pulse, dt, t_end, output_interval, sampler):
    """The plain scipy central-difference script; returns (wall s, loop s, times, section v (n_out, n_sec, 3))."""
    from gdem_fracture.mesh.checks import boundary_faces

    t0 = time.perf_counter()
    points, tets = mesh.points, mesh.tets
    K, vol = p1_stiffness(points, tets, material.young_modulus, material.poisson_ratio)
    n = len(points)
    mass = np.zeros(n)
    np.add.at(mass, tets.ravel(), np.repeat(material.density * vol / 4.0, 4))
    minv = 1.0 / np.repeat(mass, 3)
    faces, _, _ = boundary_faces(tets)
    p = points[faces]
    inside = np.all((p >= box[0]) & (p <= box[1]), axis=(1, 2))
    area = 0.5 * np.linalg.norm(np.cross(p[inside, 1] - p[inside, 0], p[inside, 2] - p[inside, 0]), axis=1)
    f_unit = np.zeros((n, 3))
    np.add.at(f_unit[:, 2], faces[inside].ravel(), np.repeat(-area / 3.0, 3))  # direction -z
    f_unit = f_unit.ravel()
    u, v = np.zeros(3 * n), np.zeros(3 * n)
    steps_per_out = int(round(output_interval / dt))
    n_out = int(round(t_end / output_interval))
    times, sec_v, sec_u = [0.0], [sampler @ v.reshape(n, 3)], [sampler @ u.reshape(n, 3)]
    t_loop0 = time.perf_counter()
    step, t = 0, 0.0
    a = minv * (pulse(0.0) * f_unit - K @ u)
    for _ in range(n_out):
        for _ in range(steps_per_out):  # velocity Verlet (the engine's scheme)
            v += 0.5 * dt * a
            u += dt * v
            step += 1
            t = step * dt
            a = minv * (pulse(t) * f_unit - K @ u)
            v += 0.5 * dt * a
        times.append(t)
        sec_v.append(sampler @ v.reshape(n, 3))
        sec_u.append(sampler @ u.reshape(n, 3))
    loop = time.perf_counter() - t_loop0
    return time.perf_counter() - t0, loop, np.array(times), np.array(sec_v), np.array(sec_u)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-tets", type=int, default=4600)
    ap.add_argument("--end", type=float, default=2.6e-4)
    ap.add_argument("--repeat", type=int, default=2, help="runs of each (the first warms the caches)")
    args = ap.parse_args(argv)

    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.reference.comparison import compare_with_reference
    from gdem_fracture.sampling import section_average_matrix
    from gdem_fracture.loads.time_functions import make_time_function

    work = Path(tempfile.mkdtemp(prefix="gdem-bench-overhead-"))
    print("1. the default scenario as `gdem run` runs it (plots and field snapshots included)")
    for i in range(args.repeat):
        wall, res = engine_run([], work / f"default{i}")
        s = res.summary
        print(f"   run {i + 1}: process {wall:6.2f} s, wall_time_s {s['wall_time_s']:6.2f} s, setup "
              f"{s['setup_time_s']:5.2f} s, loop {s['loop_time_s']:6.2f} s: wall / loop = "
              f"{s['wall_time_s'] / s['loop_time_s']:.2f}{'  (cold caches)' if i == 0 else ''}")

    import subprocess
    import sys

    for i in range(args.repeat):
        folder = work / f"cli{i}"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gdem_fracture.cli", "run", str(ROD), "--out", str(folder),
                        "--no-progress"], check=True, capture_output=True)
        process = time.perf_counter() - t0
        import json

        s = json.loads((folder / "summary.json").read_text())
        print(f"   `gdem run` process {i + 1}: {process:6.2f} s (interpreter, imports, run), wall_time_s "
              f"{s['wall_time_s']:6.2f} s, loop {s['loop_time_s']:6.2f} s: process / loop = "
              f"{process / s['loop_time_s']:.2f}")

    print(f"\n2. continuum rod, {args.n_tets} target tets, to t = {args.end:g} s, small strain")
    overrides = [f"mesh.n_tets={args.n_tets}", "model.kind=\"continuum\"", "model.kinematics=\"small_strain\"",
                 f"time.end={args.end}", "output.field_interval=0.0", "output.plots=false"]
    for i in range(args.repeat):
        wall, res = engine_run(overrides, work / f"continuum{i}")
    s = res.summary
    # the baseline on exactly the engine's mesh and step
    import gdem_fracture as gf

    scenario = gf.Simulation.from_toml(ROD, overrides).scene
    with contextlib.redirect_stdout(io.StringIO()):
        model = build_model(scenario)
    system = model.system
    tractions, _ = resolve_loads(system, scenario.loads)
    positions = list(scenario.output.sections)
    sampler = section_average_matrix(system.mesh, system.cells, system.n_nodes, 2, positions)
    load = scenario.loads[0]
    box = (np.array(load.faces.lo), np.array(load.faces.hi))
    tf = make_time_function(load.time_function)
    pulse = lambda t: float(tf(t))  # noqa: E731
    b_wall, b_loop, t, sec_v, sec_u = baseline_run(system.mesh, scenario.material, box, pulse, s["dt"], args.end,
                                                  scenario.time.output_interval, sampler)
    ref = compare_with_reference(scenario, system, tractions, t, sec_v, sec_u, positions).errors
    e = res.errors
    print(f"   {'':>22} {'wall s':>8} {'loop s':>8} {'steps':>6} {'arrival err':>12} {'peak err':>9} {'L2 err':>8}")
    print(f"   {'gdem (whole run)':>22} {wall:8.2f} {s['loop_time_s']:8.2f} {s['n_steps']:6d} "
          f"{e['arrival_time_rel']:+12.3%} {e['peak_velocity_rel']:+9.3%} {e['l2_velocity_rel']:8.3%}")
    print(f"   {'numpy+scipy baseline':>22} {b_wall:8.2f} {b_loop:8.2f} {len(t) and int(round(args.end / s['dt'])):6d} "
          f"{ref['arrival_time_rel']:+12.3%} {ref['peak_velocity_rel']:+9.3%} {ref['l2_velocity_rel']:8.3%}")
    print(f"   gdem / baseline wall time: {wall / b_wall:.2f} (issue 13 floor: at most 3); "
          f"{s['n_tets']} tets, {s['n_nodes']} nodes")


if __name__ == "__main__":
    main()
