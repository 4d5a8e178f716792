"""What a run records at each output step: one class per recorded quantity.

The record stage of a run asks each recorder for its row at every output step; the energy
ledger, momentum and impulse are always recorded (``ResultsFile.append``). A recorder is one
class with three methods::

    class MyRecorder(SeriesRecorder):
        name, units = "tip_speed", "m/s"
        def prepare(self, system) -> tuple:      # the shape of one row (after the run is built)
            ...
        def sample(self, integ) -> np.ndarray:   # the row now (integ.state.u, .v, .time, ...)
            ...

and its series lands in results.h5 as ``/series/<name>`` (attr ``names`` from ``labels``).
A recorder may also say which system nodes ``sample`` reads (``nodes_read``: per array of the
state, "u", "v", "f"); a distributed run then gathers only those on rank 0 at each output step
(:mod:`gdem_fracture.parallel.run`). Without it (None, the default) every node is gathered.
Built in: :class:`SectionRecorder` (section-averaged velocity and displacement, written as
``/sections``), :class:`ReactionRecorder` (the force of each prescribed-velocity load),
:class:`GaugeRecorder` (displacement differences such as a CMOD) and :class:`DampingRecorder`
(the damping work by kind). Field snapshots
(``fields/NNNNN.h5`` + ``fields.xdmf``) are written by :class:`FieldRecorder`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gdem_fracture.errors import InputError


class SeriesRecorder:
    """One series of the results file, a row per output step."""

    name = ""
    units = ""

    def prepare(self, system) -> tuple:
        """The shape of one row; called once the system is built."""
        raise NotImplementedError

    def labels(self) -> list[str] | None:
        """Names of the row's entries (stored as the series' ``names`` attr), or None."""
        return None

    def sample(self, integ) -> np.ndarray:
        raise NotImplementedError

    def nodes_read(self, system) -> dict[str, np.ndarray] | None:
        """The system nodes whose state ``sample`` reads, after ``prepare``: {"u": nodes, "v": ...,
        "f": ...}, an array left out meaning none of its nodes; None (the default): not known, every
        node of u, v and f. A distributed run gathers only these on rank 0 (the state's other
        entries are NaN there), so what ``sample`` reads must be in it."""
        return None


class ReactionRecorder(SeriesRecorder):
    """(n_velocity_loads, 3) N: the force each prescribed-velocity load exerts on the body."""

    name, units = "reactions", "N"

    def __init__(self, velocities):
        self.velocities = velocities

    def prepare(self, system) -> tuple:
        return (len(self.velocities), 3)

    def labels(self):
        return [v.name for v in self.velocities]

    def sample(self, integ) -> np.ndarray:
        return integ.reactions()

    def nodes_read(self, system) -> dict[str, np.ndarray]:
        """The forces on the prescribed-velocity nodes (ExplicitIntegrator.reactions)."""
        return {"f": _nodes([v.nodes for v in self.velocities])}


class DampingRecorder(SeriesRecorder):
    """(4,) J: the ledger's damping work by kind (mass, local, stiffness, kinetic; gdem_fracture.damping),
    whose sum is the ``damping`` series. Every run records it (zeros without damping)."""

    name, units = "damping_parts", "J"
    parts = ("mass", "local", "stiffness", "kinetic")

    def prepare(self, system) -> tuple:
        return (len(self.parts),)

    def labels(self):
        return list(self.parts)

    def sample(self, integ) -> np.ndarray:
        led = integ.ledger
        return np.array([getattr(led, f"damping_{p}") for p in self.parts])

    def nodes_read(self, system) -> dict[str, np.ndarray]:
        return {}  # the ledger only


class GaugeRecorder(SeriesRecorder):
    """(n_gauges,) m: mean displacement of a node set (minus another's) along a direction."""

    name, units = "gauges", "m"

    def __init__(self, specs):
        self.specs = tuple(specs)
        self.gauges: list[tuple] = []

    def prepare(self, system) -> tuple:
        self.gauges = resolve_gauges(system, self.specs)
        return (len(self.gauges),)

    def labels(self):
        return [g[0] for g in self.gauges]

    def sample(self, integ) -> np.ndarray:
        return gauge_values(self.gauges, integ.state.u)

    def nodes_read(self, system) -> dict[str, np.ndarray]:
        """The displacements of the gauges' node sets (and their minus sets)."""
        return {"u": _nodes([s for _, a, b, _ in self.gauges for s in (a, b) if s is not None])}


class SectionRecorder:
    """Section-averaged velocity and displacement (n_sec, 3) at the given positions along an axis."""

    def __init__(self, positions, axis: int):
        self.positions = list(positions)
        self.axis = axis
        self.sampler = None

    def prepare(self, system) -> None:
        if self.positions:
            from gdem_fracture.sampling import section_average_matrix

            self.sampler = section_average_matrix(system.mesh, system.cells, system.n_nodes, self.axis,
                                                  self.positions)

    def sample(self, integ) -> tuple[np.ndarray, np.ndarray]:
        s = integ.state
        if self.sampler is None:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return self.sampler @ s.v.T, self.sampler @ s.u.T

    def nodes_read(self, system) -> dict[str, np.ndarray]:
        """u and v at the sampler's columns (every stored entry, explicit zeros included: the
        product reads them)."""
        if self.sampler is None:
            return {}
        cols = _nodes([self.sampler.indices])
        return {"u": cols, "v": cols}


#: the state arrays a recorder may read (SeriesRecorder.nodes_read)
STATE_ARRAYS = ("u", "v", "f")


def _nodes(sets) -> np.ndarray:
    """The sorted union of node index arrays (int64)."""
    sets = [np.asarray(s, dtype=np.int64).ravel() for s in sets]
    return np.unique(np.concatenate(sets)) if sets else np.zeros(0, dtype=np.int64)


def nodes_read_by(recorders, system) -> dict[str, np.ndarray] | None:
    """The union of what ``recorders`` read (``nodes_read``, after ``prepare``): {"u", "v", "f":
    sorted node indices}, or None when one of them does not say (every node of everything).
    A recorder without the method (not a SeriesRecorder) counts as not saying."""
    wanted: dict[str, list] = {name: [] for name in STATE_ARRAYS}
    for r in recorders:
        read = getattr(r, "nodes_read", None)
        read = read(system) if read is not None else None
        if read is None:
            return None
        unknown = set(read) - set(STATE_ARRAYS)
        if unknown:
            raise InputError(f"recorder {type(r).__name__}.nodes_read names {sorted(unknown)}, not a state array",
                             f"return a dict with keys among {list(STATE_ARRAYS)} (or None: every node)")
        for name, nodes in read.items():
            if nodes is None:
                nodes = np.arange(system.n_nodes)
            wanted[name].append(nodes)
    out = {name: _nodes(sets) for name, sets in wanted.items()}
    for name, nodes in out.items():
        if nodes.size and (nodes[0] < 0 or nodes[-1] >= system.n_nodes):
            raise InputError(f"a recorder's nodes_read gives {name} nodes outside 0..{system.n_nodes - 1}",
                             "return indices of the system's nodes")
    return out


class FieldRecorder:
    """ParaView snapshots of u and v every ``every``-th output step (0: none), indexed by fields.xdmf."""

    def __init__(self, out: Path, every: int, snapshots=()):
        self.out = Path(out)
        self.every = int(every)
        self.snapshots: list[tuple[float, str]] = list(snapshots)

    def due(self, k: int) -> bool:
        return bool(self.every) and k % self.every == 0

    def write(self, integ) -> None:
        from gdem_fracture.output.results_file import write_field_snapshot
        from gdem_fracture.output.xdmf import write_xdmf

        s, sy = integ.state, integ.system
        # an adaptive system's nodes split during the run: its fields go out at the tet corners
        u, v = sy.output_fields(s.u, s.v) if hasattr(sy, "output_fields") else (s.u, s.v)
        name = write_field_snapshot(self.out, len(self.snapshots), s.time, u, v)
        self.snapshots.append((s.time, name))
        write_xdmf(self.out / "fields.xdmf", "results.h5", u.shape[1], sy.n_tets, self.snapshots)


def resolve_gauges(system, specs) -> list[tuple]:
    """[(name, nodes, minus_nodes or None, unit direction)] on the system's nodes: the nodes a
    gauge's selector picks plus those at its points (the mesh node nearest to each point, within
    the gauge's tolerance; every particle copy of that mesh node)."""
    from gdem_fracture.selectors import describe, point_mask

    pts = system.mesh.points
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    in_body = np.unique(system.mesh_node)

    def at_points(g, points, key):
        tol = g.tolerance if g.tolerance is not None else 1e-6 * diag
        picked = []
        for p in points:
            dist = np.linalg.norm(pts[in_body] - np.asarray(p, float), axis=1)
            k = int(np.argmin(dist))
            if dist[k] > tol:
                raise InputError(f"[output] gauge '{g.name}' {key} {list(p)}: the nearest node is at "
                                 f"{[float(f'{c:.6g}') for c in pts[in_body[k]]]}, {dist[k]:.3g} m away "
                                 f"(tolerance {tol:.3g} m)",
                                 "give the coordinates of a mesh node, or set the gauge's tolerance = <m> "
                                 "to take the nearest node within it")
            picked.append(in_body[dist <= dist[k] + 1e-9 * diag])
        return np.isin(system.mesh_node, np.concatenate(picked))

    out = []
    for g in specs:
        sets = []
        for sel, points, key in ((g.nodes, getattr(g, "points", ()), "point"),
                                 (g.minus, getattr(g, "minus_points", ()), "minus_point")):
            if sel is None and not points:
                sets.append(None)
                continue
            mask = np.zeros(len(system.mesh_node), bool)
            if sel is not None:
                mask = point_mask(system.mesh, sel)[system.mesh_node]
                if not mask.any():
                    raise InputError(f"[output] gauge '{g.name}' ({describe(sel)}) selects no node",
                                     "widen the gauge's node selection")
            if points:
                mask = mask | at_points(g, points, key)
            sets.append(np.nonzero(mask)[0])
        d = np.asarray(g.direction, float)
        out.append((g.name, sets[0], sets[1], d / np.linalg.norm(d)))
    return out


def gauge_values(gauges, u) -> np.ndarray:
    vals = np.zeros(len(gauges))
    for i, (_, a, b, d) in enumerate(gauges):
        vals[i] = float(d @ u[:, a].mean(axis=1)) - (float(d @ u[:, b].mean(axis=1)) if b is not None else 0.0)
    return vals
