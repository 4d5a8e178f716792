"""Is a run meant to be quasi-static slow enough? The kinetic / internal energy ratio of its records.

The ratio is judged where it matters for a softening test: from the record where the internal
energy first reaches ``ONSET_FRACTION`` of its maximum (not in the first microseconds of a
ramp, where any kinetic energy dwarfs a still tiny internal energy), through the internal
energy's peak and over the whole post-peak branch to the end of the run. The kinetic energy is
measured against the internal energy's scale: its largest value so far (the running maximum),
i.e. the internal energy itself while it rises, and its peak value after the peak (where the
internal energy falls as bonds dissipate and a ratio to it would grow without the loading being
any faster).
"""
from __future__ import annotations

import numpy as np

# the internal energy's share of its maximum from which the kinetic ratio is judged
ONSET_FRACTION = 0.2


def internal_energy(series) -> np.ndarray:
    """Stored (recoverable) energy per record: tet strain + bond + contact."""
    return series["tet_strain"] + series["bond"] + series["contact"]


def kinetic_ratios(series, onset: float = ONSET_FRACTION):
    """(records judged, kinetic / internal energy scale on them, index of the internal energy's peak),
    or None when no internal energy was recorded. The scale is the running maximum of the internal
    energy; the records judged run from its first reaching ``onset`` x its maximum to the end."""
    internal = np.asarray(internal_energy(series), dtype=float)
    if len(internal) == 0 or not np.isfinite(internal).all() or internal.max() <= 0:
        return None
    u_max = float(internal.max())
    scale = np.maximum.accumulate(internal)
    first = int(np.argmax(internal >= onset * u_max))
    on = np.arange(first, len(internal))
    ratio = np.asarray(series["kinetic"], dtype=float)[on] / scale[on]
    return on, ratio, int(np.argmax(internal))


def kinetic_ratio_max(series) -> float | None:
    """Largest kinetic energy over the internal energy's scale (its running maximum), from the
    record where the internal energy first reaches ONSET_FRACTION of its maximum to the end (the
    quasi-static check's measure, see ``quasi_static_check``); None without internal energy."""
    r = kinetic_ratios(series)
    return None if r is None else float(np.max(r[1]))


def quasi_static_check(series, model) -> dict:
    """Is a run meant to be quasi-static ([model] quasi_static = true) slow enough?

    Rule: the kinetic energy divided by the internal energy's scale -- its running maximum:
    the internal energy itself while it rises, its peak value U_max from the peak on -- must stay
    within [model] kinetic_ratio_limit over every record from the internal energy's first reaching
    ONSET_FRACTION (20 %) of U_max to the end of the run: the approach to the peak, the peak and
    the post-peak branch. The start of a ramp, where the internal energy is still a small fraction
    of its maximum, is not judged (any kinetic energy is large against it, and it does not affect
    the peak).

    Returns ok, message, limit; kinetic_ratio (the largest judged ratio) at at_time_s, and its
    parts: kinetic_ratio_prepeak (before the peak), kinetic_ratio_at_peak, kinetic_ratio_postpeak
    (after it, against U_max); peak_time_s, from_time_s (the first record judged), onset_fraction.
    """
    limit = float(model.kinetic_ratio_limit)
    r = kinetic_ratios(series)
    if r is None:
        return {"kinetic_ratio": None, "kinetic_ratio_prepeak": None, "limit": limit, "ok": True,
                "message": "no internal energy recorded"}
    on, ratio, peak = r
    time = np.asarray(series["time"], dtype=float)
    pre, post = on < peak, on > peak
    k = int(np.argmax(ratio))
    worst, t_worst = float(ratio[k]), float(time[on[k]])
    part = ("before" if on[k] < peak else "after" if on[k] > peak else "at") + \
        f" the internal energy's peak (t = {time[peak]:.4g} s)"
    ok = worst <= limit
    msg = (f"kinetic energy reached {worst:.1%} of the internal energy at t = {t_worst:.4g} s, {part} "
           f"(limit {limit:.0%}; judged once the internal energy passed {ONSET_FRACTION:.0%} of its maximum, "
           "against that maximum after the peak): the loading is too fast to be quasi-static. Fix: "
           "lengthen the loading (the ramp's duration, a lower velocity), or add mass-proportional damping "
           "([model] damping)")
    return {
        "kinetic_ratio": worst,
        "at_time_s": t_worst,
        "kinetic_ratio_prepeak": float(np.max(ratio[pre])) if pre.any() else None,
        "kinetic_ratio_at_peak": float(ratio[on == peak][0]),
        "kinetic_ratio_postpeak": float(np.max(ratio[post])) if post.any() else None,
        "peak_time_s": float(time[peak]),
        "from_time_s": float(time[on[0]]),
        "onset_fraction": ONSET_FRACTION,
        "limit": limit,
        "ok": ok,
        "message": "kinetic ratio within the limit" if ok else msg,
    }
