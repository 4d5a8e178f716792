"""A user bond law passed as a Python object (no law file): a bond with its own shear stiffness.

Run:  python docs/examples/user_law.py
The law is declared with the same public interface a law file uses (constitutive.law, see
docs/howto-user-law.md); the engine compiles its traction function with numba and inlines it
into the bond loop. With k_shear = k_normal it is the thesis's linear bond, and the run matches
the built-in ``linear_elastic`` law to round-off (the built-in law takes a frame-free fused
path, the user law the generic bond loop in the bond frame); with a ten times softer shear
stiffness the bonded body is more compliant and the pulse arrives later. Everything is SI.
"""
import numpy as np

import gdem_fracture as gf
from constitutive.law import Parameter, TractionSeparationLaw

import thesis_rod  # the rod scene of docs/examples/thesis_rod.py


def traction(dn, ds1, ds2, k_normal, k_shear):
    return k_normal * dn, k_shear * ds1, k_shear * ds2


SHEAR_SOFT = TractionSeparationLaw(
    name="normal_shear_linear",
    description="t_n = k_n dn, t_s = k_s ds: a linear bond with its own shear stiffness. No history.",
    parameters=(Parameter("k_normal", "N/m^3", "normal stiffness", minimum=0.0),
                Parameter("k_shear", "N/m^3", "tangential stiffness", minimum=0.0)),
    state=(),
    traction=traction,
    elastic_stiffness=lambda p: (p["k_normal"], p["k_shear"]),
    reference="docs/examples/user_law.py",
)


def run_with(bond, t_end):
    return thesis_rod.scene(t_end=t_end).replace(bond=bond).run(progress=False)


def main(t_end=2.0e-4):
    K = {"multiple_of_E": 100.0, "per_length": 1.0e-3}
    soft = {"multiple_of_E": 10.0, "per_length": 1.0e-3}
    builtin = run_with(gf.Bond("linear_elastic", {"stiffness": K}), t_end)
    same = run_with(gf.Bond(SHEAR_SOFT, {"k_normal": K, "k_shear": K}), t_end)
    shear_soft = run_with(gf.Bond(SHEAR_SOFT, {"k_normal": K, "k_shear": soft}), t_end)
    v0, v1 = builtin.sections["velocity"], same.sections["velocity"]
    diff = float(np.max(np.abs(v1 - v0)) / np.max(np.abs(v0)))
    print(f"user law (k_s = k_n) vs built-in linear_elastic: max velocity difference {diff:.1e} of the peak")
    for name, r in (("built-in", builtin), ("k_s = k_n", same), ("k_s = k_n/10", shear_soft)):
        print(f"{name:>12}: arrival at mid-rod {r.errors['arrival_time_s'] * 1e6:.2f} us "
              f"(analytic {r.errors['arrival_time_ref_s'] * 1e6:.2f} us), energy balance "
              f"{r.summary['energy_balance_error']:.1e}, wall {r.summary['wall_time_s']:.1f} s")
    return builtin, same, shear_soft, diff


if __name__ == "__main__":
    main()
