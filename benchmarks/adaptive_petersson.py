"""Petersson's notched beam: the particle scenario and the adaptive ones side by side (issue 14);
and the thesis rod in adaptive mode against the continuum (same step: difference and wall time).

    python benchmarks/adaptive_petersson.py            # every case (~7 min on one core)
    python benchmarks/adaptive_petersson.py --quick    # without the particle scenario (~4 min)

Each case is a plain run of a scenario in the same process, one after the other, on one numba
thread, `output.plots = false`, after a short warm-up run of the same scene (the kernels compiled
or loaded from numba's cache, as on a user's second run):

* particles: scenarios/petersson_beam.toml (bonds on every face, the ligament's weaker);
* adaptive: scenarios/petersson_beam_adaptive.toml (extrinsic insertion, the particle scenario's
  mesh: band 10 mm);
* adaptive, band 5 mm: the same on a band of 5 mm elements (mass scaling to 1 us);
* adaptive, interface: scenarios/petersson_beam_adaptive_interface.toml (an intrinsic law on the
  ligament's faces, shared nodes elsewhere).

Printed per case: tets, dofs at the end, steps, loop and wall time (s), the load at 0.365 and
0.607 mm against Petersson's 774 / 598 N (code_aster ssnp166, 5 %), the peak, KE/U before the
peak and the ledger's balance error.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gdem_fracture as gf  # noqa: E402

POINTS = ((0.365e-3, 774.0), (0.607e-3, 598.0))

CASES = {
    "particles": ("petersson_beam.toml", {}),
    "adaptive": ("petersson_beam_adaptive.toml", {}),
    "adaptive, band 5 mm": ("petersson_beam_adaptive.toml", {"mesh.band_size": 0.005, "time.mass_scaling_dt": 1.0e-6}),
    "adaptive, interface": ("petersson_beam_adaptive_interface.toml", {}),
}


def rod_cases() -> str:
    """The thesis rod (to 4e-4 s) in continuum and in adaptive mode (a strength never reached), at
    the continuum's step: largest relative difference of the energy series and the wall times."""
    rod = gf.Simulation.from_toml(ROOT / "scenarios" / "thesis_rod_longitudinal.toml", {"output.plots": False})
    cont = rod.replace(model=dataclasses.replace(rod.scene.model, kind="continuum"))
    time = dataclasses.replace(rod.scene.time, dt=cont.check()["dt"])
    bond = gf.Bond("camacho_ortiz", {"sigma_c": 1.0e9, "G_c": 1.0e6, "beta": 1.0, "penalty": 1.0e13})
    adaptive = rod.replace(model=dataclasses.replace(rod.scene.model, kind="adaptive"), bond=bond, time=time)
    cont = cont.replace(time=time)
    walls, runs = {}, {}
    for name, sim in (("warm-up", adaptive), ("continuum", cont), ("adaptive", adaptive), ("continuum again", cont)):
        with tempfile.TemporaryDirectory() as tmp:
            runs[name] = r = sim.run(out=Path(tmp) / "run", progress=False)
            walls[name] = (r.summary["wall_time_s"], r.summary["loop_time_s"], r.summary["n_steps"])
    a, b = runs["continuum"], runs["adaptive"]
    diff = max(float(np.abs(b.series[n] - a.series[n]).max() / np.abs(a.series[n]).max())
               for n in ("kinetic", "tet_strain", "external_work"))
    lines = [f"thesis rod, {a.summary['n_tets']} tets, {a.summary['n_steps']} steps at dt = {a.summary['dt']:.4g} s: "
             f"adaptive - continuum, largest relative difference of the energy series {diff:.1e}"]
    walls.pop("warm-up")
    for name, (w, lp, n) in walls.items():
        lines.append(f"  {name:<16} wall {w:6.2f} s, loop {lp:6.2f} s")
    base = min(walls["continuum"][0], walls["continuum again"][0])
    lines.append(f"  adaptive / continuum wall time: {walls['adaptive'][0] / base:.2f}")
    return "\n".join(lines)


def run_case(name: str, work: Path) -> dict:
    scenario, sets = CASES[name]
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / scenario, {"output.plots": False, **sets})
    with tempfile.TemporaryDirectory() as tmp:  # compile (or load from the cache) the kernels first
        sim.replace(time=dataclasses.replace(sim.scene.time, end=5 * sim.scene.time.output_interval)).run(
            out=Path(tmp) / "warm", progress=False)
    res = sim.run(out=work / name.replace(" ", "_").replace(",", ""), progress=False)
    s = res.series
    load = -s["reactions"][:, 0, 1]  # the first velocity set is the load line; its reaction along -y
    defl = s["gauges"][:, 0]
    out = {"case": name, "tets": res.summary["n_tets"], "steps": res.summary["n_steps"],
           "dofs": (res.summary["adaptive"] or {}).get("dofs_end", 3 * res.summary["n_nodes"]),
           "loop_s": res.summary["loop_time_s"], "wall_s": res.summary["wall_time_s"],
           "peak_N": float(load.max()), "balance": res.summary["energy_balance_error"],
           "ke_prepeak": res.summary["quasi_static_check"]["kinetic_ratio_prepeak"]}
    for x, ref in POINTS:
        out[f"{x * 1e3:.3f} mm"] = float(np.interp(x, defl, load)) / ref - 1.0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the adaptive cases only")
    ap.add_argument("--work", type=Path, default=None, help="folder for the runs (default: a temporary one)")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    names = [n for n in CASES if not (args.quick and n == "particles")]
    rod = rod_cases()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        rows = [run_case(n, work) for n in names]
    print(rod)
    print(f"{'case':<22} {'tets':>6} {'dofs':>7} {'steps':>8} {'loop s':>7} {'wall s':>7} "
          f"{'0.365 mm':>9} {'0.607 mm':>9} {'peak N':>7} {'KE/U pre':>8} {'balance':>8}")
    for r in rows:
        print(f"{r['case']:<22} {r['tets']:>6} {r['dofs']:>7} {r['steps']:>8} {r['loop_s']:>7.1f} {r['wall_s']:>7.1f} "
              f"{r['0.365 mm']:>+9.1%} {r['0.607 mm']:>+9.1%} {r['peak_N']:>7.0f} {r['ke_prepeak']:>8.1%} "
              f"{r['balance']:>8.1e}")
    base = next((r for r in rows if r["case"] == "particles"), None)
    if base:
        for r in rows:
            if r is not base:
                print(f"{r['case']}: {base['wall_s'] / r['wall_s']:.1f} x less wall time than the particle scenario")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
