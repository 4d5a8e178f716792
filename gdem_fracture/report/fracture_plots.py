"""Figures of the fracture report (:mod:`gdem_fracture.report.fracture`).

matplotlib is imported when a figure is drawn, pyvista when the damage is rendered.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gdem_fracture.reference.fracture import CHI_KANNINEN, dcb_load_displacement


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def plot_notched_beam(out_dir, res, series, label="GDEM run") -> list[Path]:
    """load_deflection.png (with the implicit same-law reference, and Petersson's points when the
    beam is his), load_cmod.png (with a cmod gauge), crack_length.png."""
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ax.plot(series["deflection"] * 1e3, series["P"], "-", lw=1.4, label=label)
    if "reference" in series:
        r = series["reference"]
        ax.plot(r["deflection"] * 1e3, r["P"], "--", color="0.3", lw=1.2,
                label=f"same cohesive model, implicit continuum ({r['softening']} softening)")
    for e in res["reference_points"]:
        ax.errorbar(e["deflection"] * 1e3, e["reference"], yerr=0.05 * e["reference"], fmt="o", color="crimson",
                    capsize=4, label="Petersson / ssnp166 points (5 %)" if e is res["reference_points"][0] else None)
    ax.set_xlabel("mid-span deflection (mm)")
    ax.set_ylabel("load (N)")
    ref_top = float(series["reference"]["P"].max()) if "reference" in series else 0.0
    ax.set_xlim(0, float(series["deflection"].max()) * 1e3 * 1.05 or 1.0)
    ax.set_ylim(0, max(float(series["P"].max()), ref_top, *(e["reference"] for e in res["reference_points"])) * 1.15)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    if res["published_reference"]["available"]:
        ax.set_title(f"Petersson beam: load 0.365 mm {res['load_error_0365']:+.1%}, "
                     f"0.607 mm {res['load_error_0607']:+.1%}")
    else:
        g = res["geometry"]
        ax.set_title(f"notched beam {g['span']:g} x {g['depth']:g} m, notch {g['notch_depth']:g} m "
                     "(no published reference)", fontsize="medium")
    paths.append(save(fig, out_dir / "load_deflection.png"))
    if series.get("cmod") is not None:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        ax.plot(series["cmod"] * 1e3, series["P"], "-", lw=1.4, label=label)
        ax.set_xlabel("crack mouth opening CMOD (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="small")
        ax.set_title("notched beam: load vs CMOD")
        paths.append(save(fig, out_dir / "load_cmod.png"))
    ch = res.get("crack_history")
    lig = (res["geometry"]["depth"] - res["geometry"]["notch_depth"]) * 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    if ch and ch["time"]:
        ax.step(np.array(ch["time"]) * 1e3, np.array(ch["length"]) * 1e3, where="post", lw=1.4)
    ax.axhline(lig, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length above the notch tip (mm)")
    ax.set_title(f"crack length from the deletion log (ligament {lig:g} mm)")
    ax.grid(True, alpha=0.3)
    paths.append(save(fig, out_dir / "crack_length.png"))
    return paths


def plot_dcb(out_dir, res, series, label="GDEM run") -> list[Path]:
    """load_deflection.png (load vs opening with corrected and simple beam theory),
    dcb_loglog.png (propagation branch), crack_length.png."""
    plt = _plt()
    out_dir = Path(out_dir)
    paths = []
    op, P = series["opening"], series["P"]
    g = res["geometry"]
    a0, B, h, G, E = g["crack_length"], g["width"], g["arm_thickness"], res["G_c"], res["E_beam_theory"]
    d = np.linspace(1e-9, max(op.max(), 1e-6), 400)
    ref = dcb_load_displacement(d, a0, E, B, h, G)
    simple = dcb_load_displacement(d, a0, E, B, h, G, chi=0.0)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ax.plot(op * 1e3, P, "-", lw=1.4, label=label)
    ax.plot(d * 1e3, ref, "--", color="0.2", lw=1.2, label="corrected beam theory (a + 0.64 h)")
    ax.plot(d * 1e3, simple, ":", color="0.5", lw=1.0, label="simple beam theory")
    if series["branch"].any():
        b = series["branch"]
        ax.plot(op[b] * 1e3, P[b], ".", ms=3, color="crimson", label="propagation branch (fitted)")
    ax.set_xlabel("opening at the load line (mm)")
    ax.set_ylabel("load (N)")
    ax.set_ylim(0, max(P.max(), ref.max()) * 1.15)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(f"DCB: peak {res['peak_error']:+.1%} vs corrected beam theory")
    paths.append(save(fig, out_dir / "load_deflection.png"))
    if series["branch"].sum() >= 5:
        b = series["branch"]
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        ax.loglog(op[b] * 1e3, P[b], ".", ms=3, label=f"run, fitted exponent {res['propagation_exponent']:.3f}")
        dd = np.geomspace(op[b].min(), op[b].max(), 50)
        ax.loglog(dd * 1e3, dcb_load_displacement(dd, a0, E, B, h, G), "--", color="0.2",
                  label="beam theory, exponent -1/2")
        ax.set_xlabel("opening (mm)")
        ax.set_ylabel("load (N)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
        ax.set_title("DCB propagation branch")
        paths.append(save(fig, out_dir / "dcb_loglog.png"))
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(series["time"] * 1e3, series["front"] * 1e3, lw=1.4, label="crack front (deletion log)")
    root = math.sqrt(E * h**3 * G / 12.0)
    a_bt = np.sqrt(np.maximum(op, 0.0) * E * h**3 / (8.0 * root)) - CHI_KANNINEN * h  # CBT a(delta) on the branch
    a_bt = np.where(a_bt >= a0, a_bt, np.nan)
    ax.plot(series["time"] * 1e3, a_bt * 1e3, "--", lw=1.0, label="corrected beam theory a(opening), steady growth")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("crack length (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    paths.append(save(fig, out_dir / "crack_length.png"))
    return paths


def plot_energies(out_dir, data) -> Path:
    plt = _plt()
    t = data["time"] * 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for k, lab in (("external_work", "external work"), ("tet_strain", "tet strain"), ("bond", "bond recoverable"),
                   ("dissipated", "dissipated by bonds"), ("damping", "damping work"), ("kinetic", "kinetic"),
                   ("balance_residual", "balance residual")):
        ax.plot(t, data[k], lw=1.2, label=lab)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("energy (J)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("energy ledger")
    return save(fig, Path(out_dir) / "energies.png")


def _last_snapshot(run_dir):
    """(time, displacement (n, 3)) of the last field snapshot, or None."""
    import h5py

    files = sorted((Path(run_dir) / "fields").glob("*.h5"))
    if not files:
        return None
    with h5py.File(files[-1], "r", locking=False) as f:
        return float(f.attrs["time"]), f["displacement"][...]


def render_damage_png(data, system, law, G_c: float, path_png, camera="xy", window=None, title="",
                      scale: float = 200.0) -> dict:
    """3-D render of the body near the crack, coloured per tet by the largest damage of its bonds
    (energy-based: dissipated / G_c where the law keeps the dissipated energy, else its damage
    variable; deleted bonds count 1), broken faces in gold, displacements magnified."""
    from gdem_fracture.output.render import render_damage
    from gdem_fracture.report.fracture import _checkpoint_state

    ck = _checkpoint_state(data["dir"])
    b = system.assembly.bonds
    dmg = np.zeros(b.n)
    if ck is not None:
        names = [s.name for s in law.state]
        st = ck["law_state"]
        if "dissipated" in names and G_c > 0:
            dmg = np.clip(st[names.index("dissipated")].max(axis=0) / G_c, 0.0, 1.0)
        elif law.damage_state:
            dmg = st[names.index(law.damage_state)].max(axis=0)
        u = ck["u"].T
        t_state = ck["time"]
    else:
        u = None
        t_state = float(data["time"][-1])
    snap = _last_snapshot(data["dir"])
    t_damage = t_state if ck is not None else None
    if snap is not None and (u is None or snap[0] >= t_state):
        t_state, u = snap
    deleted = data["deletions"].get("bond", np.zeros(0, np.int64)).astype(np.int64)
    dmg[deleted] = 1.0
    T = system.n_tets
    tet_d = np.zeros(T)
    np.maximum.at(tet_d, b.tets[:, 0], dmg)
    np.maximum.at(tet_d, b.tets[:, 1], dmg)
    pts = system.reference.T
    cells = system.cells
    keep = np.arange(T)
    if window is not None:
        c = pts[cells].mean(axis=1)
        lo, hi = np.asarray(window[0]), np.asarray(window[1])
        keep = np.flatnonzero(np.all((c >= lo) & (c <= hi), axis=1))
    broken = None
    if deleted.size:
        faces = np.concatenate([b.nodes[deleted, 0, :], b.nodes[deleted, 1, :]])
        inwin = np.isin(b.tets[deleted, 0], keep) | np.isin(b.tets[deleted, 1], keep)
        broken = faces[np.concatenate([inwin, inwin])]
    render_damage(path_png, pts, cells[keep], u, tet_d[keep], scale=scale,
                  title=title or f"bond damage at t = {t_state * 1e3:.1f} ms", camera=camera,
                  broken_faces=broken, scalar_title="damage")
    return {"render_time_s": t_state, "render_damage_time_s": t_damage,
            "render_from": "checkpoint" if ck is not None else "deletion log",
            "bonds_damaged_over_half": int(np.count_nonzero(dmg > 0.5))}
