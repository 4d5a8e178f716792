"""Linear softening law of Camacho and Ortiz (as in Akantu), made intrinsic by an elastic branch.

Akantu's (extrinsic) law, with kappa = G_IIc / G_Ic and <x> = max(x, 0)::

    d   = sqrt(beta^2 / kappa^2 |Delta_t|^2 + <Delta_n>^2)       effective opening
    T   = (<Delta_n> n + beta^2 / kappa Delta_t) t(d_max) / d_max  (secant below d_max)
    G_c = sigma_c delta_c / 2,   damage D = min(d_max / delta_c, 1)
    T_n = penalty Delta_n   for Delta_n < 0 (contact, never damaged)

The extrinsic law starts at t = sigma_c when the bond is inserted. Bonds exist from the
start here, so the envelope gets an initial elastic branch of stiffness K (choice stated):

    t(d) = K d                                         d <= d0 = sigma_c / K
    t(d) = sigma_c (delta_c - d) / (delta_c - d0)      d0 < d < delta_c,   0 beyond

The envelope area stays sigma_c delta_c / 2 = G_Ic (the triangle with the peak moved to d0;
needs d0 < delta_c). D = d_max / delta_c as in Akantu: it grows on the elastic branch too (no
stiffness is lost there); the secant stiffness is s(d_max) = t(d_max) / d_max.

Energy: psi = 1/2 s(d_max) (<dn>^2 + beta^2/kappa |Delta_t|^2) + 1/2 penalty <-dn>^2 and
t = d psi / d Delta at fixed d_max, so the dissipation is -1/2 q ds with
q = <dn>^2 + beta^2/kappa |Delta_t|^2. On the envelope, -1/2 q ds = 1/2 r sigma_c delta_c /
(delta_c - d0) dd with r = q / d^2 (constant for a proportional opening), which each loading
step adds to the state ``dissipated``: exact for proportional loading, evaluated with the new
direction otherwise. A proportional opening to separation dissipates

    G(direction) = G_Ic (<a>^2 + beta^2 b^2 / kappa) / (<a>^2 + beta^2 b^2 / kappa^2)

(a, b the normal and tangential parts of the direction): G_Ic in mode I, kappa G_Ic = G_IIc in
mode II. Akantu's form is not derived from a potential unless kappa = 1, which is why the
mixed-mode energy is this interpolation and not BK.

References: G.T. Camacho, M. Ortiz, Int. J. Solids Struct. 33 (1996) 2899-2938; Akantu user
manual, "Cohesive elements: linear irreversible law" (MaterialCohesiveLinear).
"""
import math

from constitutive.effective_opening import (elastic_stiffness, mixed_mode_fracture_energy, mixed_mode_parameters,
                                            secant_state)
from constitutive.errors import LawError
from constitutive.law import Parameter, TractionSeparationLaw


def traction(dn, ds1, ds2, sigma_c, delta_c, beta, kappa, stiffness, penalty, damage, dissipated):
    dnp = dn if dn > 0.0 else 0.0
    shear2 = ds1 * ds1 + ds2 * ds2
    bk = beta * beta / kappa
    d2 = dnp * dnp + bk / kappa * shear2
    d = math.sqrt(d2)
    d0 = sigma_c / stiffness
    dmax_old = damage * delta_c
    d_new = damage
    w_new = dissipated
    if d > dmax_old and damage < 1.0:
        dmax = d
        trial = d / delta_c
        d_new = trial if trial < 1.0 else 1.0
        if d_new < damage:  # rounding of damage * delta_c: damage never decreases
            d_new = damage
        if d > d0:
            lo = dmax_old if dmax_old > d0 else d0
            hi = d if d < delta_c else delta_c
            if hi > lo:
                r = (dnp * dnp + bk * shear2) / d2
                w_new = dissipated + 0.5 * r * sigma_c * delta_c / (delta_c - d0) * (hi - lo)
    else:
        dmax = dmax_old
    if d_new >= 1.0 or dmax >= delta_c:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    else:
        s = sigma_c * (delta_c - dmax) / ((delta_c - d0) * dmax)
    tn = s * dn if dn > 0.0 else penalty * dn
    st = s * bk
    return tn, st * ds1, st * ds2, d_new, w_new


def energy(dn, ds1, ds2, sigma_c, delta_c, beta, kappa, stiffness, penalty, damage, dissipated):
    """recoverable = 1/2 s(d_max) (<dn>^2 + beta^2/kappa |ds|^2) + 1/2 penalty <-dn>^2; dissipated = state."""
    dnp = dn if dn > 0.0 else 0.0
    dnm = dn - dnp
    d0 = sigma_c / stiffness
    dmax = damage * delta_c
    if damage >= 1.0:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    else:
        s = sigma_c * (delta_c - dmax) / ((delta_c - d0) * dmax)
    q = dnp * dnp + beta * beta / kappa * (ds1 * ds1 + ds2 * ds2)
    return 0.5 * s * q + 0.5 * penalty * dnm * dnm, dissipated


def _fracture_energy(p, n, s1, s2):
    return mixed_mode_fracture_energy(0.5 * p["sigma_c"] * p["delta_c"], p["beta"], p["kappa"], n, s1, s2)


def _check(p):
    """sigma_c / stiffness < delta_c (the elastic branch ends before the critical opening)."""
    d0 = p["sigma_c"] / p["stiffness"]
    if d0 >= p["delta_c"]:
        raise LawError(
            f"bond law 'linear_softening': the elastic branch ends at sigma_c / stiffness = {d0:g} m, "
            f"beyond delta_c = {p['delta_c']:g} m",
            f"use stiffness > sigma_c / delta_c = {p['sigma_c'] / p['delta_c']:g} N/m^3 (in practice 10-100 times more)",
        )


LAW = TractionSeparationLaw(
    name="linear_softening",
    description=(
        "Camacho-Ortiz linear softening (Akantu's irreversible linear law), effective opening "
        "d = sqrt(beta^2/kappa^2 |Delta_t|^2 + <Delta_n>^2), G_c = sigma_c delta_c / 2, secant "
        "unloading, penalty contact in compression; made intrinsic by an elastic branch of "
        "stiffness K up to sigma_c. Damage D = min(d_max / delta_c, 1)."
    ),
    parameters=(
        Parameter("sigma_c", "Pa", "cohesive strength sigma_c (peak effective traction)", minimum=0.0),
        Parameter("delta_c", "m", "critical effective opening delta_c (traction zero beyond); G_Ic = sigma_c delta_c / 2",
                  minimum=0.0),
        *mixed_mode_parameters(with_defaults=False),
    ),
    state=secant_state("delta_c"),
    traction=traction,
    elastic_stiffness=elastic_stiffness,
    reference=(
        "Camacho & Ortiz, Int. J. Solids Struct. 33 (1996) 2899; Akantu manual, MaterialCohesiveLinear"
    ),
    energy=energy,
    damage_state="damage",
    quadrature="lumped",
    check_parameters=_check,
    fracture_energy=_fracture_energy,
)
