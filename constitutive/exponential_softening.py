"""Exponential softening after an elastic branch (code_aster's CZM_EXP family), intrinsic.

The law of code_aster's validation test ssnp166 (Petersson's beam): the normal traction decays
exponentially from the strength, t = sigma_c exp(-sigma_c w / G_c), after a stiff elastic
(penalty) branch. Bonds exist from the start, so the branch t = K d comes first up to
d0 = sigma_c / K; the tail is cut at the residual ratio rho (default 1e-3) so that a bond
reaches zero traction and can be deleted, with the cut made continuous:

    t(d) = K d                                            d <= d0
    t(d) = sigma_c (exp(-x) - rho) / (1 - rho)            x = sigma_c (d - d0) / G'' < ln(1 / rho)
    t(d) = 0                                              beyond (d >= w_c = d0 + ln(1/rho) G'' / sigma_c)

with G'' = (G_c - sigma_c d0 / 2) (1 - rho) / (1 - rho - rho ln(1/rho)), so that the whole
envelope holds exactly G_c. Mixed mode, secant unloading and contact as in ``linear_softening``
(effective opening d = sqrt(<dn>^2 + beta^2/kappa^2 |ds|^2), damage D = d_max / w_c).

Dissipation with secant unloading: D(d_max) = W(d_max) - d_max t(d_max) / 2 (W the work along
the envelope), added at each loading step (weighted by r = q / d^2, exact for proportional
openings); a mode-I separation dissipates G_c.

Reference: code_aster R7.02.11 (cohesive laws CZM_EXP_REG / CZM_EXP_MIX) and V6.03.166 (ssnp166);
the exponential curve of Petersson's fits (Lund TVBM-1006, 1981).
"""
import math

from constitutive.effective_opening import (elastic_stiffness, mixed_mode_fracture_energy, mixed_mode_parameters,
                                            secant_state)
from constitutive.errors import LawError
from constitutive.law import Parameter, TractionSeparationLaw


def traction(dn, ds1, ds2, sigma_c, G_c, residual_ratio, beta, kappa, stiffness, penalty, damage, dissipated):
    d0 = sigma_c / stiffness
    rho = residual_ratio
    lnr = -math.log(rho)
    g2 = (G_c - 0.5 * sigma_c * d0) * (1.0 - rho) / (1.0 - rho - rho * lnr)
    wc = d0 + lnr * g2 / sigma_c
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
                # D(x) = W(x) - x t(x) / 2, W = sigma_c d0 / 2 + g2 / (1 - rho) (1 - e^-y - rho y)
                y = sigma_c * (lo - d0) / g2
                t_lo = sigma_c * (math.exp(-y) - rho) / (1.0 - rho)
                D_lo = 0.5 * sigma_c * d0 + g2 / (1.0 - rho) * (1.0 - math.exp(-y) - rho * y) - 0.5 * lo * t_lo
                y = sigma_c * (hi - d0) / g2
                t_hi = sigma_c * (math.exp(-y) - rho) / (1.0 - rho)
                if hi >= wc:
                    t_hi = 0.0
                D_hi = 0.5 * sigma_c * d0 + g2 / (1.0 - rho) * (1.0 - math.exp(-y) - rho * y) - 0.5 * hi * t_hi
                r = (dnp * dnp + bk * shear2) / d2
                w_new = dissipated + r * (D_hi - D_lo)
    else:
        dmax = dmax_old
    if d_new >= 1.0 or dmax >= wc:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    else:
        s = sigma_c * (math.exp(-sigma_c * (dmax - d0) / g2) - rho) / ((1.0 - rho) * dmax)
        if s < 0.0:
            s = 0.0
    tn = s * dn if dn > 0.0 else penalty * dn
    st = s * bk
    return tn, st * ds1, st * ds2, d_new, w_new


def energy(dn, ds1, ds2, sigma_c, G_c, residual_ratio, beta, kappa, stiffness, penalty, damage, dissipated):
    """recoverable = 1/2 s(d_max) (<dn>^2 + beta^2/kappa |ds|^2) + 1/2 penalty <-dn>^2; dissipated = state."""
    d0 = sigma_c / stiffness
    rho = residual_ratio
    lnr = -math.log(rho)
    g2 = (G_c - 0.5 * sigma_c * d0) * (1.0 - rho) / (1.0 - rho - rho * lnr)
    wc = d0 + lnr * g2 / sigma_c
    dnp = dn if dn > 0.0 else 0.0
    dnm = dn - dnp
    dmax = damage * wc
    if damage >= 1.0:
        s = 0.0
    elif dmax <= d0:
        s = stiffness
    else:
        s = sigma_c * (math.exp(-sigma_c * (dmax - d0) / g2) - rho) / ((1.0 - rho) * dmax)
        if s < 0.0:
            s = 0.0
    q = dnp * dnp + beta * beta / kappa * (ds1 * ds1 + ds2 * ds2)
    return 0.5 * s * q + 0.5 * penalty * dnm * dnm, dissipated


def openings(p) -> dict:
    """Onset d0 and final opening w_c (m) of the envelope for parameters ``p``."""
    d0 = p["sigma_c"] / p["stiffness"]
    rho = p["residual_ratio"]
    lnr = -math.log(rho)
    g2 = (p["G_c"] - 0.5 * p["sigma_c"] * d0) * (1.0 - rho) / (1.0 - rho - rho * lnr)
    return {"d0": d0, "wc": d0 + lnr * g2 / p["sigma_c"]}


def _fracture_energy(p, n, s1, s2):
    return mixed_mode_fracture_energy(p["G_c"], p["beta"], p["kappa"], n, s1, s2)


def _check(p):
    d0 = p["sigma_c"] / p["stiffness"]
    if d0 >= p["G_c"] / p["sigma_c"]:
        raise LawError(
            f"bond law 'exponential_softening': the elastic branch ends at sigma_c / stiffness = {d0:g} m, "
            f"too close to the softening length G_c / sigma_c = {p['G_c'] / p['sigma_c']:g} m",
            f"use stiffness > 10 sigma_c^2 / G_c = {10 * p['sigma_c'] ** 2 / p['G_c']:g} N/m^3 "
            "(in practice 50-100 E / element size)",
        )


LAW = TractionSeparationLaw(
    name="exponential_softening",
    description=(
        "Exponential softening t = f_t exp(-f_t w / G_c) after an elastic branch of stiffness K "
        "(code_aster CZM_EXP, ssnp166), tail cut continuously at residual_ratio f_t; envelope area "
        "exactly G_c. Effective opening, secant unloading and penalty contact as in linear_softening. "
        "Damage D = d_max / w_c."
    ),
    parameters=(
        Parameter("sigma_c", "Pa", "tensile strength f_t (peak effective traction)", minimum=0.0),
        Parameter("G_c", "J/m^2", "mode-I fracture energy G_F (area under the whole envelope)", minimum=0.0),
        Parameter("residual_ratio", "-", "traction / f_t where the exponential tail is cut to zero", minimum=0.0,
                  maximum=0.1, default=1.0e-3),
        *mixed_mode_parameters(with_defaults=True),
    ),
    state=secant_state("w_c"),
    traction=traction,
    elastic_stiffness=elastic_stiffness,
    reference="code_aster R7.02.11 (CZM_EXP_REG) and V6.03.166 (ssnp166); Petersson, Lund TVBM-1006 (1981)",
    energy=energy,
    damage_state="damage",
    quadrature="lumped",
    check_parameters=_check,
    fracture_energy=_fracture_energy,
)
