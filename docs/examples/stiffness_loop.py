"""A loop over the bond stiffness: the thesis rod's error against the analytic solution, and what
each stiffness costs in wall time (a stiffer bond softens the body less but shortens the step).

Run:  python docs/examples/stiffness_loop.py
K = n E / (1 mm) for n in 10, 100, 1000 (the thesis's "n x E"; docs/units.md), and the
continuum limit (K -> infinity, shared nodes). Everything is SI.
"""
import dataclasses

import gdem_fracture as gf

import thesis_rod


def main(multiples=(10.0, 100.0, 1000.0), t_end=4.0e-4, n_tets=1931):
    rows = []
    base = thesis_rod.scene(t_end=t_end, n_tets=n_tets)
    for n in multiples:
        bond = gf.Bond("linear_elastic", {"stiffness": {"multiple_of_E": n, "per_length": 1.0e-3}})
        rows.append((f"K = {n:g} E/mm", base.replace(bond=bond).run(progress=False)))
    continuum = base.replace(model=dataclasses.replace(base.scene.model, kind="continuum"))
    rows.append(("continuum", continuum.run(progress=False)))
    print(f"{'bond':>16} {'arrival err':>12} {'peak err':>10} {'L2 err':>8} {'steps':>7} {'wall s':>7}")
    for label, r in rows:
        e, s = r.errors, r.summary
        print(f"{label:>16} {e['arrival_time_rel']:>+12.2%} {e['peak_velocity_rel']:>+10.2%} "
              f"{e['l2_velocity_rel']:>8.2%} {s['n_steps']:>7d} {s['wall_time_s']:>7.1f}")
    return rows


if __name__ == "__main__":
    main()
