"""The elastic load-line compliance of the adaptive DCB's arms against corrected beam theory, per
element size: how stiff the linear tets are in bending (issue 14).

    python benchmarks/dcb_compliance.py                       # 1, 0.75, 0.667, 0.5 mm (~1 min)
    python benchmarks/dcb_compliance.py --sizes 0.001,0.00075

A static solve (scipy's sparse direct solver) of scenarios/dcb_mode1_adaptive.toml's shared-node
mesh, its pre-crack split as the run splits it (the tets alone: the faces carry no load in an opening), the
scenario's own constraints (the load lines' y displacement +-delta/2, the far end's x and z
held), with the assembled small-strain stiffness the run takes. Printed per element size: tets,
elements through an arm, the compliance delta / P against corrected beam theory
8 (a0 + chi h)^3 / (E B h^3) (chi = 6^-1/4, Kanninen) and the initiation load that compliance gives
with G_c, P_c = sqrt(2 G_c B / (dC/da)), against CBT's: dC/da by a second solve on the same mesh
with the interface's faces two elements further cracked, against beam theory's over the same
advance of the tip (the farthest vertex of a cracked face; the compliance is taken at that tip). The arms' bending
stiffness is why the 1 mm mesh's peak overshoots beam theory (docs/adaptive-fracture.md).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gdem_fracture as gf  # noqa: E402
from gdem_fracture.loads.nodal import resolve_loads  # noqa: E402
from gdem_fracture.model_builder import build_model  # noqa: E402
from gdem_fracture.reference.fracture import dcb_compliance  # noqa: E402


def stiffness(system) -> sp.csr_matrix:
    """The assembled small-strain stiffness of an adaptive system's tets on its current nodes,
    as a scipy matrix (dof 3 n + c), from the 3x3 blocks the run multiplies."""
    indptr, indices, vals = system._bsr
    n = indptr.size - 1
    rows = np.repeat(np.arange(n), np.diff(indptr))
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    r = (3 * rows[None, :] + i.reshape(-1, 1)).ravel()
    c = (3 * indices.astype(np.int64)[None, :] + j.reshape(-1, 1)).ravel()
    return sp.csr_matrix((vals.ravel(), (r, c)), shape=(3 * n, 3 * n))


def opening_compliance(system, velocities, delta: float = 1.0e-5) -> float:
    """delta / P of a static opening by delta under the scenario's velocity constraints (their
    directions: +delta/2 on the first set, -delta/2 on the second, the rest held)."""
    K = stiffness(system)
    n = system.n_nodes
    fixed = np.zeros(3 * n, dtype=bool)
    value = np.zeros(3 * n)
    sign = {0: 0.5, 1: -0.5}
    for k, bc in enumerate(velocities):
        for comp in bc.components:
            dof = 3 * np.asarray(bc.nodes) + comp
            fixed[dof] = True
            value[dof] = sign.get(k, 0.0) * delta * (1.0 if comp == 1 else 0.0)
    free = ~fixed
    rhs = -K[free][:, fixed] @ value[fixed]
    u = value.copy()
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    f = K @ u
    P = float(f[3 * np.asarray(velocities[0].nodes) + 1].sum())
    return delta / P


def crack_tip(system) -> float:
    """The farthest x of a vertex of a cracked face (the pre-crack runs from x = 0)."""
    v = system.topology.vertices[system.cracked != 0]
    return float(system.mesh.points[v.ravel(), 0].max())


def case(size: float, advance: float):
    """(scene, C at the pre-crack, C with the crack ``advance`` m longer on the same mesh, the two tips)."""
    from gdem_fracture.adaptive.system import AdaptiveSystem

    sim = gf.Simulation.from_toml(ROOT / "scenarios" / "dcb_mode1_adaptive.toml",
                                  ["output.plots=false", f"mesh.element_size={size}"])
    model = build_model(sim.scene)
    s0 = model.system
    _, velocities = resolve_loads(s0, sim.scene.loads)
    C0, tip0 = opening_compliance(s0, velocities), crack_tip(s0)
    # the same mesh, the interface's faces up to tip0 + advance cracked too
    ahead = (s0.candidate != 0) & (s0.face_centroid[:, 0] < tip0 + advance)
    s1 = AdaptiveSystem(s0.mesh, sim.scene.material, s0.law, s0.law_parameters, corotational=False,
                        precracked=(s0.cracked != 0) | ahead)
    _, vel1 = resolve_loads(s1, sim.scene.loads)
    return sim, s0, C0, opening_compliance(s1, vel1), tip0, crack_tip(s1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="0.001,0.00075,0.00066667,0.0005", help="element sizes (m), comma-separated")
    args = ap.parse_args(argv)
    print(f"{'element':>8} {'tets':>7} {'per arm':>7} {'C / C_CBT':>9} {'P_c / CBT':>9}")
    for size in (float(x) for x in args.sizes.split(",")):
        sim, system, C0, C1, tip0, tip1 = case(size, 2.0 * size)
        m = sim.scene.document["mesh"]
        h, B = float(m["arm_thickness"]), float(m["width"])
        E = sim.scene.material.young_modulus
        # the mesh's dC/da against beam theory's over the same crack advance (tip to tip)
        slope = (C1 - C0) / (tip1 - tip0)
        slope_cbt = (dcb_compliance(tip1, E, B, h, None) - dcb_compliance(tip0, E, B, h, None)) / (tip1 - tip0)
        print(f"{size * 1e3:>6.3f}mm {system.n_tets:>7} {h / size:>7.1f} {C0 / dcb_compliance(tip0, E, B, h, None):>9.4f} "
              f"{np.sqrt(slope_cbt / slope):>9.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
