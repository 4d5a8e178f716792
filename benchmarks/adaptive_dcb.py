"""The mode-I DCB in adaptive mode against corrected beam theory (issue 14).

    python benchmarks/adaptive_dcb.py                      # scenarios/dcb_mode1_adaptive.toml (~1 min)
    python benchmarks/adaptive_dcb.py --set mesh.element_size=0.0005 --set time.mass_scaling_dt=7.5e-8
    python benchmarks/adaptive_dcb.py --with-particles     # and scenarios/dcb_mode1.toml beside it (20-40 min)

Each case is a plain run on one numba thread (`output.plots = false`). Printed: steps, wall and
loop time, the peak load against corrected beam theory (P_c = B / (a0 + chi h) sqrt(E h^3 G_c / 12)),
the exponent of P ~ delta^n fitted on the propagation branch (after the peak, the crack front
between a0 + 2 elements and L - 2.5 h, as the fracture report does; the front is the farthest
inserted face in adaptive mode, the farthest deleted bond in particle mode) and the mean load
error on that branch, the ledger's balance error.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import h5py
import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gdem_fracture as gf  # noqa: E402
from gdem_fracture.reference.fracture import dcb_initiation_load, dcb_load_displacement, fit_power_law  # noqa: E402
from gdem_fracture.report.fracture import crack_front  # noqa: E402


def analyse(path: Path, summary: dict, geo: dict, E: float, G: float) -> dict:
    B, h, a0, L, es = geo["width"], geo["arm_thickness"], geo["crack_length"], geo["length"], geo["element_size"]
    with h5py.File(path / "results.h5") as f:
        t = f["series/time"][...]
        P = f["series/reactions"][:, 0, 1]
        op = f["series/gauges"][:, 0]
        name = "insertions" if "insertions" in f else "deletions" if "deletions" in f else None
        log = {k: f[name][k][...] for k in ("time", "x", "y")} if name else {}
    front = crack_front(log, t, a0, h, L)[0]
    Pc = dcb_initiation_load(a0, E, B, h, G)
    ip = int(np.argmax(P))
    out = {"steps": summary["n_steps"], "wall_s": summary["wall_time_s"], "loop_s": summary["loop_time_s"],
           "peak_N": float(P[ip]), "cbt_N": Pc, "peak_error": float(P[ip] / Pc - 1.0),
           "balance": summary["energy_balance_error"], "exponent": float("nan"), "branch_error": float("nan")}
    br = (np.arange(t.size) > ip) & (front >= a0 + 2 * es) & (front <= L - 2.5 * h) & (P > 0) & (op > 0)
    if br.sum() >= 5:
        out["exponent"] = float(fit_power_law(op[br], P[br]))
        out["branch_error"] = float(np.mean(np.abs(P[br] / dcb_load_displacement(op[br], a0, E, B, h, G) - 1.0)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="override of the adaptive scenario, SECTION.KEY=VALUE")
    ap.add_argument("--with-particles", action="store_true", help="also run scenarios/dcb_mode1.toml")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    cases = [("adaptive", "dcb_mode1_adaptive.toml", list(args.set))]
    if args.with_particles:
        cases.append(("particles", "dcb_mode1.toml", []))
    rows = []
    for name, scenario, sets in cases:
        sim = gf.Simulation.from_toml(ROOT / "scenarios" / scenario, ["output.plots=false", *sets])
        mesh = sim.scene.document["mesh"]
        geo = {k: float(mesh[k]) for k in ("length", "arm_thickness", "width", "crack_length", "element_size")}
        G = float(sim.scene.bond.parameters.get("G_c", sim.scene.bond.parameters.get("G_Ic", 0.0)))
        with tempfile.TemporaryDirectory() as tmp:
            res = sim.run(out=Path(tmp) / name, progress=False)
            rows.append((name, analyse(Path(tmp) / name, res.summary, geo, sim.scene.material.young_modulus, G)))
    print(f"{'case':<10} {'steps':>8} {'wall s':>8} {'peak N':>7} {'vs CBT':>7} {'exponent':>9} {'branch err':>10} {'balance':>8}")
    for name, r in rows:
        print(f"{name:<10} {r['steps']:>8} {r['wall_s']:>8.1f} {r['peak_N']:>7.3f} {r['peak_error']:>+7.1%} "
              f"{r['exponent']:>9.3f} {r['branch_error']:>10.1%} {r['balance']:>8.1e}")
    if len(rows) == 2:
        print(f"adaptive: {rows[1][1]['wall_s'] / rows[0][1]['wall_s']:.1f} x less wall time than the particle scenario")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
