"""Figures of the crack analytics (:mod:`gdem_fracture.analysis.cracks`).

* ``crack_map.png``: the failed faces' centroids in the measuring plane, coloured by failure
  time; each crack's initiation point (star), fitted direction (arrow), branching events (x) and
  coalescences (a part that nucleated ahead: its nucleation point, a circle, joined by a dotted
  line to where it linked, a diamond);
* ``crack_speed.png``: each crack's length (all its faces joined by then: a coalescence is a
  jump, marked with a diamond) and tip speed against time, one line per continuous stretch (solid:
  the front, dashed: a part's near end growing back before it linked), with the Rayleigh speed.

matplotlib (Agg) is imported when a figure is drawn.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gdem_fracture.report.fracture_plots import _plt, save


def plot_cracks(out_dir, block: dict, series: dict) -> list[Path]:
    """Both figures into ``out_dir``; their paths."""
    return [plot_crack_map(Path(out_dir) / "crack_map.png", block, series),
            plot_crack_speed(Path(out_dir) / "crack_speed.png", block, series)]


def plot_crack_map(path, block: dict, series: dict) -> Path:
    plt = _plt()
    axes, q, t = series["axes"], series["q"], series["time"]
    a, b = (block["plane"][:2] if not block["plane"].startswith("normal") else ("e1", "e2"))
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    order = np.argsort(t, kind="stable")
    sc = ax.scatter(q[order, 0] * 1e3, q[order, 1] * 1e3, c=t[order] * 1e6, s=10, cmap="viridis", lw=0)
    fig.colorbar(sc, ax=ax, label="failure time (us)")
    span = float(np.ptp(q, axis=0).max()) if len(q) > 1 else 1e-3
    for c in block["cracks"]:
        p0 = np.asarray(c["initiation_point_m"]) @ axes[:2].T
        d = np.asarray(c["direction"]) @ axes[:2].T
        ax.plot(*(p0 * 1e3), "*", ms=13, color="crimson", mec="k")
        ln = max(c["length_final_m"], 0.15 * span) * 0.5
        ax.annotate("", xy=tuple((p0 + ln * d) * 1e3), xytext=tuple(p0 * 1e3),
                    arrowprops={"arrowstyle": "->", "color": "crimson", "lw": 1.5})
        ang = c.get("angle_to_notch_deg", c["angle_deg"])
        ax.text(*(p0 * 1e3), f"  {c['id']}: {ang:.1f} deg", fontsize="small", va="bottom")
        for e in c["branching_events"]:
            pb = np.asarray(e["point_m"]) @ axes[:2].T
            ax.plot(*(pb * 1e3), "x", ms=10, mew=2, color="k")
        for e in c.get("coalescence_events", []):
            pn = np.asarray(e["nucleation_point_m"]) @ axes[:2].T * 1e3
            pl = np.asarray(e["point_m"]) @ axes[:2].T * 1e3
            ax.plot([pn[0], pl[0]], [pn[1], pl[1]], ":", color="k", lw=1.0)
            ax.plot(*pn, "o", ms=8, mfc="none", mew=1.5, color="k")
            ax.plot(*pl, "D", ms=6, mfc="none", mew=1.5, color="k")
    ax.set_xlabel(f"{a} (mm)")
    ax.set_ylabel(f"{b} (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    n_coal = block.get("n_coalescence_events", 0)
    ax.set_title(f"{block['n_cracks']} crack(s) from {block['n_failed_faces']} failed faces ({block['source']}); "
                 f"angle {block['crack_angle_measured']}"
                 + (f"\n{n_coal} coalescence(s): o nucleated ahead, <> where it linked" if n_coal else ""),
                 fontsize="small")
    return save(fig, path)


def plot_crack_speed(path, block: dict, series: dict) -> Path:
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 6.4), sharex=True)
    numbers = {c["id"]: c for c in block["cracks"]}
    for i, c in enumerate(series["cracks"]):
        L, v = c["length"], c["speed"]
        label = f"crack {c['id']}" if i < 8 else None  # a legend of the first few
        line, = ax1.step(L["time_s"] * 1e6, L["length_m"] * 1e3, where="post", lw=1.2, label=label)
        colour = line.get_color()
        for e in numbers.get(c["id"], {}).get("coalescence_events", []):
            ax1.plot([e["time_s"] * 1e6] * 2, [e["length_before_m"] * 1e3, e["length_after_m"] * 1e3], "D-",
                     ms=4, mfc="none", color=colour, lw=0.8)
        stretch = np.asarray(v.get("stretch", np.zeros(len(v["time_s"]), int)))
        kinds = [s["kind"] for s in c.get("stretches", [])] or ["front"]
        for m in np.unique(stretch[stretch >= 0]):  # one line per continuous stretch
            on = stretch == m
            ax2.plot(v["time_s"][on] * 1e6, v["speed_m_s"][on], "-o" if kinds[m] == "front" else "--o", ms=2.5,
                     lw=1.2, color=colour, label=label)
            label = None
    cR = block.get("rayleigh_speed_m_s")
    if cR:
        ax2.axhline(cR, ls="--", color="crimson", lw=1.2, label=f"Rayleigh speed {cR:.4g} m/s")
    ax1.set_ylabel("length (mm)")
    ax2.set_ylabel("tip speed (m/s)")
    ax2.set_xlabel("time (us)")
    smoothing = block["method"]["speed_smoothing_faces"]
    ax1.set_title("length: all of the crack's faces joined to it by then (<>: a coalescence)", fontsize="small")
    ax2.set_title(f"secant over {smoothing:g} face sizes of growth within each continuous stretch "
                  "(not across a coalescence)", fontsize="small")
    ax2.set_ylim(bottom=0.0)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return save(fig, path)
