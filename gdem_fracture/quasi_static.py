"""Is a run meant to be quasi-static slow enough? The kinetic / internal energy ratio of its records."""
from __future__ import annotations

import numpy as np


def internal_energy(series) -> np.ndarray:
    """Stored (recoverable) energy per record: tet strain + bond + contact."""
    return series["tet_strain"] + series["bond"] + series["contact"]


def kinetic_ratio_max(series) -> float | None:
    """Largest kinetic / internal energy once the internal energy is established (> 1 % of its max)."""
    internal = internal_energy(series)
    if len(internal) == 0 or internal.max() <= 0:
        return None
    on = internal > 0.01 * internal.max()
    return float(np.max(series["kinetic"][on] / internal[on]))


def quasi_static_check(series, model) -> dict:
    """Is a run meant to be quasi-static ([model] quasi_static = true) slow enough? The largest
    kinetic / internal energy over the records from the internal energy's first reaching 1 % of
    its maximum up to that maximum (the pre-peak branch of a softening test), against
    [model] kinetic_ratio_limit."""
    internal = internal_energy(series)
    limit = float(model.kinetic_ratio_limit)
    if len(internal) == 0 or internal.max() <= 0:
        return {"kinetic_ratio_prepeak": None, "limit": limit, "ok": True, "message": "no internal energy recorded"}
    peak = int(np.argmax(internal))
    on = np.flatnonzero(internal[: peak + 1] > 0.01 * internal.max())
    ratio = series["kinetic"][on] / internal[on]
    k = int(np.argmax(ratio))
    worst, t_worst = float(ratio[k]), float(series["time"][on[k]])
    ok = worst <= limit
    msg = (f"kinetic energy reached {worst:.1%} of the internal energy at t = {t_worst:.4g} s, before the internal "
           f"energy peaks (limit {limit:.0%}): the loading is too fast to be quasi-static. Fix: lengthen the loading "
           "(the ramp's duration, a lower velocity), or add mass-proportional damping ([model] damping)")
    return {"kinetic_ratio_prepeak": worst, "at_time_s": t_worst, "limit": limit, "ok": ok,
            "message": "kinetic ratio within the limit" if ok else msg}
