"""Run a scenario on the ranks of MPI.COMM_WORLD with gdem_fracture.parallel.driver.RankRun and
save, on rank 0, every output step's gathered u and v (u_K, v_K), the summed ledger, the
deletion log, the parts and an adaptive run's insertion log (an .npz), for tests/test_mpi.py to compare runs on 1 and 2 ranks.

    mpiexec -n 2 python tests/mpi_cases/rank_compare.py SCENARIO OUT.npz [--slab=AXIS:X] [--staged] [K=V ...]

--slab=z:0.45: the tets with centroid z > 0.45 go to rank 1 (a cut where the test wants one),
else METIS's partition. --staged: the staged step even where the fused one applies."""
import sys

import numpy as np
from mpi4py import MPI

import gdem_fracture as gf
from gdem_fracture.parallel.driver import RankRun

args = sys.argv[1:]
path, out = args[0], args[1]
slab = [a for a in args[2:] if a.startswith("--slab")]
staged = "--staged" in args[2:]
overrides = [a for a in args[2:] if not a.startswith("--")]
scene = gf.Simulation.from_toml(path, overrides).scene
comm = MPI.COMM_WORLD
parts = None
if slab and comm.Get_size() > 1:
    axis, x = slab[0].split("=", 1)[1].split(":")
    mesh = gf.Simulation.from_scene(scene).build().mesh
    c = mesh.points[mesh.tets].mean(axis=1)[:, "xyz".index(axis)]
    parts = (c > float(x)).astype(np.int64)
run = RankRun.build(scene, comm, parts=parts, fused=False if staged else None)
n_out = int(round(scene.time.end / scene.time.output_interval))
us, vs, energies = [], [], []
for k in range(1, n_out + 1):
    run.advance_to(k * scene.time.output_interval)
    led = run.ledger()
    state = run.gather_state()
    if comm.Get_rank() == 0:
        us.append(state[0])
        vs.append(state[1])
        energies.append([led.kinetic, led.tet_strain, led.bond, led.dissipated, led.external_work, led.residual,
                         led.inserted, led.damping])
rows = run.deletions()
if comm.Get_rank() == 0:
    # one array per output step (an adaptive run's node count grows at its splits)
    steps = {f"u_{k}": u for k, u in enumerate(us)} | {f"v_{k}": v for k, v in enumerate(vs)}
    np.savez(out, n_out=len(us), energies=np.array(energies), **steps,
             deletions=np.array(rows, dtype=float).reshape(-1, 12), steps=run.integ.state.step,
             halo=np.array(run.halo_bytes_per_step), fused=run.fused, parts=run.parts,
             insertions=np.array(getattr(run.global_system, "insertions", []), dtype=float).reshape(-1, 12))
