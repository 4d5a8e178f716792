"""Bilinear softening of concrete (Petersson 1981, Hillerborg's fictitious crack), intrinsic.

The softening curve of the concrete literature: the traction falls linearly from the strength
f_t to a kink at s1 = r_s f_t, then linearly to zero at the final opening w_c. Petersson's
values r_s = 1/3, kink at 0.8 G_F / f_t and w_c = 3.6 G_F / f_t (rigid start) are the defaults.
Bonds exist from the start, so an elastic branch of stiffness K (the penalty) comes first and
the softening curve is shifted by its onset opening d0 = f_t / K, with its area reduced to
G' = G_c - f_t d0 / 2 so that the whole envelope holds exactly G_c:

    t(d) = K d                                     d <= d0
    t(d) = f_t + (s1 - f_t) (d - d0) / (w1 - d0)   d0 < d <= w1 = d0 + r_w G' / f_t
    t(d) = s1 (w_c - d) / (w_c - w1)               w1 < d < w_c = w1 + (1 - (1 + r_s) r_w / 2) 2 G' / s1
    t(d) = 0                                       d >= w_c

Mixed mode, unloading and contact as in ``linear_softening`` (Camacho-Ortiz): effective opening
d = sqrt(<dn>^2 + beta^2 / kappa^2 |ds|^2), secant unloading to the origin, penalty contact in
compression that is never damaged, damage D = d_max / w_c.

Energy: with secant unloading the energy dissipated on the envelope up to d_max is
D(d_max) = W(d_max) - d_max t(d_max) / 2 (W the work along the envelope), which each loading
step adds (weighted by r = q / d^2 as in ``linear_softening``, exact for proportional openings).
A mode-I opening to separation dissipates G_c; other directions the interpolation of
``linear_softening`` (G_c in mode I, kappa G_c in mode II).

Reference: P.E. Petersson, Crack growth and development of fracture zones in plain concrete and
similar materials, Report TVBM-1006, Lund Institute of Technology, 1981; A. Hillerborg, M. Modeer,
P.E. Petersson, Cem. Concr. Res. 6 (1976) 773-782.
"""
import math

from constitutive.effective_opening import (elastic_stiffness, mixed_mode_fracture_energy, mixed_mode_parameters,
                                            secant_state)
from constitutive.errors import LawError
from constitutive.law import Parameter, TractionSeparationLaw


def traction(dn, ds1, ds2, sigma_c, G_c, kink_stress_ratio, kink_opening_ratio, beta, kappa, stiffness,
             penalty, damage, dissipated):
    d0 = sigma_c / stiffness
    gp = G_c - 0.5 * sigma_c * d0
    s1 = kink_stress_ratio * sigma_c
    w1 = d0 + kink_opening_ratio * gp / sigma_c
    wc = w1 + (1.0 - 0.5 * (1.0 + kink_stress_ratio) * kink_opening_ratio) * 2.0 * gp / s1
    dnp = dn if dn > 0.0 else 0.0
    shear2 = ds1 * ds1 + ds2 * ds2
    bk = beta * beta / kappa
    d2 = dnp * dnp + bk / kappa * shear2
    d = math.sqrt(d2)
    dmax_old = damage * wc
    d_new = damage
    w_new = dissipated
    if d > dmax_old and damage < 1.0:
        dmax = d
        trial = d / wc
        d_new = trial if trial < 1.0 else 1.0
        if d_new < damage:  # rounding of damage * wc: damage never decreases
            d_new = damage
        if d > d0:
            lo = dmax_old if dmax_old > d0 else d0
            hi = d if d < wc else wc
            if hi > lo:
                # dissipated on the envelope up to x: D(x) = W(x) - x t(x) / 2 (zero at d0)
                if lo <= w1:
                    t_lo = sigma_c + (s1 - sigma_c) * (lo - d0) / (w1 - d0)
                    D_lo = 0.5 * (sigma_c + t_lo) * (lo - d0) + 0.5 * sigma_c * d0 - 0.5 * lo * t_lo
                else:
                    t_lo = s1 * (wc - lo) / (wc - w1)
                    D_lo = (0.5 * sigma_c * d0 + 0.5 * (sigma_c + s1) * (w1 - d0) + 0.5 * (s1 + t_lo) * (lo - w1)
                            - 0.5 * lo * t_lo)
                if hi <= w1:
                    t_hi = sigma_c + (s1 - sigma_c) * (hi - d0) / (w1 - d0)
                    D_hi = 0.5 * (sigma_c + t_hi) * (hi - d0) + 0.5 * sigma_c * d0 - 0.5 * hi * t_hi
                else:
                    t_hi = s1 * (wc - hi) / (wc - w1)
                    D_hi = (0.5 * sigma_c * d0 + 0.5 * (sigma_c + s1) * (w1 - d0) + 0.5 * (s1 + t_hi) * (hi - w1)
                            - 0.5 * hi * t_hi)
                r = (dnp * dnp + bk * shear2) / d2
                w_new = dissipated + r * (D_hi - D_lo)
    else:
        dmax = dmax_old
    if d_new >= 1.0 or dmax >= wc:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    elif dmax <= w1:
        s = (sigma_c + (s1 - sigma_c) * (dmax - d0) / (w1 - d0)) / dmax
    else:
        s = s1 * (wc - dmax) / ((wc - w1) * dmax)
    tn = s * dn if dn > 0.0 else penalty * dn
    st = s * bk
    return tn, st * ds1, st * ds2, d_new, w_new


def energy(dn, ds1, ds2, sigma_c, G_c, kink_stress_ratio, kink_opening_ratio, beta, kappa, stiffness,
           penalty, damage, dissipated):
    """recoverable = 1/2 s(d_max) (<dn>^2 + beta^2/kappa |ds|^2) + 1/2 penalty <-dn>^2; dissipated = state."""
    d0 = sigma_c / stiffness
    gp = G_c - 0.5 * sigma_c * d0
    s1 = kink_stress_ratio * sigma_c
    w1 = d0 + kink_opening_ratio * gp / sigma_c
    wc = w1 + (1.0 - 0.5 * (1.0 + kink_stress_ratio) * kink_opening_ratio) * 2.0 * gp / s1
    dnp = dn if dn > 0.0 else 0.0
    dnm = dn - dnp
    dmax = damage * wc
    if damage >= 1.0:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    elif dmax <= w1:
        s = (sigma_c + (s1 - sigma_c) * (dmax - d0) / (w1 - d0)) / dmax
    else:
        s = s1 * (wc - dmax) / ((wc - w1) * dmax)
    q = dnp * dnp + beta * beta / kappa * (ds1 * ds1 + ds2 * ds2)
    return 0.5 * s * q + 0.5 * penalty * dnm * dnm, dissipated


def openings(p) -> dict:
    """Onset d0, kink w1 and final opening w_c (m) of the envelope for parameters ``p``."""
    d0 = p["sigma_c"] / p["stiffness"]
    gp = p["G_c"] - 0.5 * p["sigma_c"] * d0
    rs, rw = p["kink_stress_ratio"], p["kink_opening_ratio"]
    w1 = d0 + rw * gp / p["sigma_c"]
    return {"d0": d0, "w1": w1, "wc": w1 + (1.0 - 0.5 * (1.0 + rs) * rw) * 2.0 * gp / (rs * p["sigma_c"])}


def _fracture_energy(p, n, s1, s2):
    return mixed_mode_fracture_energy(p["G_c"], p["beta"], p["kappa"], n, s1, s2)


def _check(p):
    """The elastic branch ends before the softening does; the kink leaves area for the tail."""
    d0 = p["sigma_c"] / p["stiffness"]
    if d0 >= p["G_c"] / p["sigma_c"]:
        raise LawError(
            f"bond law 'petersson_bilinear': the elastic branch ends at sigma_c / stiffness = {d0:g} m, "
            f"too close to the softening length G_c / sigma_c = {p['G_c'] / p['sigma_c']:g} m",
            f"use stiffness > 10 sigma_c^2 / G_c = {10 * p['sigma_c'] ** 2 / p['G_c']:g} N/m^3 "
            "(in practice 50-100 E / element size)",
        )
    if 0.5 * (1.0 + p["kink_stress_ratio"]) * p["kink_opening_ratio"] >= 1.0:
        raise LawError(
            "bond law 'petersson_bilinear': the first branch alone holds the whole fracture energy "
            f"((1 + kink_stress_ratio) kink_opening_ratio / 2 = "
            f"{0.5 * (1.0 + p['kink_stress_ratio']) * p['kink_opening_ratio']:g} >= 1)",
            "lower kink_opening_ratio or kink_stress_ratio (Petersson: 0.8 and 1/3)",
        )


LAW = TractionSeparationLaw(
    name="petersson_bilinear",
    description=(
        "Bilinear softening of concrete (Petersson 1981): f_t falls linearly to r_s f_t at the kink "
        "(default 1/3 at 0.8 G_c/f_t), then to zero (default 3.6 G_c/f_t), after an elastic branch of "
        "stiffness K; envelope area exactly G_c. Effective opening, secant unloading and penalty "
        "contact as in linear_softening. Damage D = d_max / w_c."
    ),
    parameters=(
        Parameter("sigma_c", "Pa", "tensile strength f_t (peak effective traction)", minimum=0.0),
        Parameter("G_c", "J/m^2", "mode-I fracture energy G_F (area under the whole envelope)", minimum=0.0),
        Parameter("kink_stress_ratio", "-", "traction at the kink / f_t (Petersson: 1/3)", minimum=0.0,
                  maximum=1.0, default=1.0 / 3.0),
        Parameter("kink_opening_ratio", "-", "kink opening after the onset, in G' / f_t (Petersson: 0.8)",
                  minimum=0.0, maximum=2.0, default=0.8),
        *mixed_mode_parameters(with_defaults=True),
    ),
    state=secant_state("w_c"),
    traction=traction,
    elastic_stiffness=elastic_stiffness,
    reference="Petersson, Lund TVBM-1006 (1981); Hillerborg, Modeer & Petersson, Cem. Concr. Res. 6 (1976) 773",
    energy=energy,
    damage_state="damage",
    quadrature="lumped",
    check_parameters=_check,
    fracture_energy=_fracture_energy,
)
