"""The path of a crack that should run straight: its separated faces, their deviation from the
straight line and their roughness (issue 14, mesh bias of the adaptive mode).

A face is on the crack when every one of its three node pairs separated (the law's damage
reached one, read from the run's last checkpoint: ``report.fracture.face_state``). The straight
line is given (a point and a direction in the plane of the body: for the single-edge-notched plate
pulled along y, the notch's centre line y = 0 along +x). Measured on the separated faces ahead of
the notch tip, from their centroids projected on the plane:

* ``deviation_max_m``: the largest distance of a face centroid from the line;
* ``offset_rms_m``: the rms distance from the line (the path's offset and its waviness together);
* ``roughness_rms_m``: the rms distance, across the given line, from the path's own least-squares line (the waviness only,
  what a mesh's zig-zag adds);
* ``angle_deg``: that least-squares line's angle to the given direction;
* ``extent_m``: how far along the line the separated faces reach (from the tip), and ``span``
  that over the ligament's length (1: the crack went through).

Each length is also given over the element size ``h`` (``*_over_h``).
"""
from __future__ import annotations

import math

import numpy as np


def separated_faces(run_dir, system) -> np.ndarray:
    """Ids of the faces (``system``'s topology) whose three node pairs separated by the end of
    the run in ``run_dir`` (its last checkpoint)."""
    from gdem_fracture.report.fracture import face_state

    fs = face_state({"dir": run_dir, "time": np.zeros(1)}, system)
    if fs is None or fs["damage"] is None:
        raise ValueError(f"{run_dir}: no law state with a damage variable at the end of the run (checkpoint.h5)")
    sep = np.zeros(system.n_faces, dtype=bool)
    sep[fs["inserted"]] = True
    return np.nonzero(sep & (fs["damage"] >= 1.0).all(axis=0))[0]


def path_measures(xy: np.ndarray, origin, direction, ligament: float, h: float) -> dict:
    """Deviation and roughness of points ``xy`` (n, 2) from the line through ``origin`` along
    ``direction`` (2-D), the points behind ``origin`` left out; ``ligament``: the length the crack
    may run, ``h``: the element size."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    rel = np.asarray(xy, dtype=float) - np.asarray(origin, dtype=float)
    s, e = rel @ d, rel @ n  # along, across
    ahead = s >= 0.0
    s, e = s[ahead], e[ahead]
    out = {"n_faces": int(s.size)}
    if s.size < 3:
        return out | {"deviation_max_m": math.nan, "offset_rms_m": math.nan, "roughness_rms_m": math.nan,
                      "angle_deg": math.nan, "extent_m": float(s.max()) if s.size else 0.0,
                      "span": float(s.max() / ligament) if s.size else 0.0}
    slope, icpt = np.polyfit(s, e, 1)
    resid = e - (slope * s + icpt)
    out.update({"deviation_max_m": float(np.abs(e).max()), "offset_rms_m": float(np.sqrt(np.mean(e * e))),
                "roughness_rms_m": float(np.sqrt(np.mean(resid * resid))),
                "angle_deg": float(math.degrees(math.atan(slope))), "extent_m": float(s.max()),
                "span": float(s.max() / ligament)})
    for k in ("deviation_max_m", "offset_rms_m", "roughness_rms_m"):
        out[k[:-2] + "_over_h"] = out[k] / h
    return out


__all__ = ["separated_faces", "path_measures"]
