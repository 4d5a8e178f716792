"""A user-defined copy of the bilinear law against the built-in one, per step, in one process.

    python benchmarks/bench_user_law.py [--tets 50000]

The user law is the built-in module's source written to a user file and loaded through the
public path (`[bond] law = "file:..."`, constitutive.load_user_law), so it compiles into its
own generated bond kernel; both kernels are then timed on the same mesh and state. Prints
the cost per tet-step of each and their ratio (the issue's floor: at most 1.1).
"""
from __future__ import annotations

import argparse
import inspect
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import constitutive  # noqa: E402
from constitutive import bilinear  # noqa: E402
from constitutive.failure import get_criterion  # noqa: E402
from gdem_fracture.mesh.box import structured_box  # noqa: E402
from gdem_fracture.scene import MaterialSpec  # noqa: E402
from gdem_fracture.systems import Failure, ParticleSystem  # noqa: E402

PARAMS = dict(stiffness=1.456e16, strength_normal=20e6, strength_shear=20e6, G_Ic=50.0, G_IIc=50.0, bk_eta=2.0)


def per_step(system, u, reps=30):
    f = np.zeros_like(u)
    system.forces(u, f)
    system.fail_bonds(u, 0.0)
    t0 = time.perf_counter()
    for _ in range(reps):
        system.forces(u, f)
        system.fail_bonds(u, 0.0)
    return (time.perf_counter() - t0) / reps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tets", type=int, default=50_000)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    import numba

    numba.set_num_threads(args.threads)
    k = max(1, round((args.tets / 24) ** (1 / 3)))
    mesh = structured_box((k, k, 4 * k), (0.005 * k, 0.005 * k, 0.02 * k))
    mat = MaterialSpec(2789.0, 72.8e9, 0.33)
    with tempfile.TemporaryDirectory() as tmp:
        user_file = Path(tmp) / "my_bilinear.py"
        user_file.write_text(inspect.getsource(bilinear).replace('name="bilinear"', 'name="my_bilinear"'))
        user = constitutive.load_user_law(str(user_file))
        systems = {}
        for name, law in (("built-in", constitutive.get_law("bilinear")), ("user", user)):
            systems[name] = ParticleSystem(mesh, mat, law, law.parameter_values(PARAMS),
                                           failure=Failure(get_criterion("damage_reaches_one"), {}))
        rng = np.random.default_rng(0)
        u = rng.standard_normal((3, systems["user"].n_nodes)) * 2e-9  # openings around the onset
        times = {name: float("inf") for name in systems}
        for _ in range(3):  # interleaved, best of three: the two see the same machine state
            for name, s in systems.items():
                times[name] = min(times[name], per_step(s, u))
    T = systems["user"].n_tets
    for name, t in times.items():
        print(f"{name:9s} bilinear: {t / T * 1e9:.1f} ns per tet-step ({T} tets, forces + failure check)")
    print(f"user / built-in = {times['user'] / times['built-in']:.3f}")


if __name__ == "__main__":
    main()
