"""METIS partitions of a ~10^7-tet mesh and the halos they cost (issue 16, docs/scaling.md).

    python benchmarks/partition_study.py [--tets 1e7] [--parts 64,512,4096] [--mesh kuhn|jitter]
                                         [--json benchmarks/results/partition_study_1e7.json]

No MPI and no gmsh: the mesh is built in numpy, its face-adjacency graph goes to METIS (pymetis,
k-way, the call ``gdem_fracture.parallel.partition`` makes for a real run) once per part count,
and the halos of each partition are counted (``partition.halo_counts``, ``partition.halo_bytes``).

Meshes
------
* ``kuhn`` (default): a beam-like box (``--aspect 4,1,1`` cubes: length, height, width) of unit
  cubes, each split into the 6 Kuhn tets of ``mesh.box.structured_box`` (all tets of a cube share
  its main diagonal; conforming). Its face pairs come from the grid (``partition.box_face_pairs``,
  equal to ``mesh.checks.face_adjacency`` -- tests/test_partition.py checks it; ``--adjacency
  generic`` uses face_adjacency itself; measured once here at 10^7 tets, whole-process peak with the
  mesh: 9 s and 2.9 GB against 0.9 s and 1.2 GB).
* ``jitter``: the same grid's points moved by up to ``--jitter`` (0.3) cube sides in each
  direction (along the box's faces only, for the points on them) and tetrahedralised anew
  (scipy Delaunay, ~6 tets per point, unstructured connectivity: a node is in 24 tets on the
  median, 6 to 36 between the 1st and 99th percentiles (boundary nodes included; every interior
  node of the Kuhn mesh is in 24); the adjacency by face_adjacency). Jittering the points of the Kuhn mesh alone
  would not change its graph, and METIS sees nothing but the graph.

The graph METIS sees is the dual graph of the tets (a vertex per tet, an edge per shared face),
unweighted: every tet costs the same per step.

Counted per part (the table shows the largest part, where the step waits, and the mean):
owned tets, ghost tets (distinct tets across its cut faces), cut faces, neighbour parts, and the
bytes exchanged per step -- particle mode: 4 nodes x 3 doubles of displacement per ghost tet
received, the same per (own tet, part it is a ghost of) sent; continuum (shared nodes): 3
doubles of partial force per shared node and per other part holding it, and the parts sharing
a node (more than the face neighbours: edges and corners count).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from gdem_fracture.parallel.cost_model import study_table  # noqa: E402
from gdem_fracture.parallel.partition import (box_face_pairs, box_tets, halo_bytes, halo_counts,  # noqa: E402
                                              partition_graph, tet_graph)


def peak_rss_gb() -> float:
    """Peak resident memory of this process so far, GB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


def grid_for(n_tets: float, aspect, tets_per_cube: float) -> tuple[int, int, int]:
    """Cubes (nx, ny, nz) in the ratio ``aspect`` for about ``n_tets`` tets."""
    a = np.asarray(aspect, dtype=float)
    s = (n_tets / tets_per_cube / a.prod()) ** (1.0 / 3.0)
    return tuple(max(1, int(round(v))) for v in a * s)


def jittered_tets(n, amplitude: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(points, tets) of the Delaunay tetrahedralisation of the (nx+1)(ny+1)(nz+1) grid points,
    each moved by a uniform random offset in [-amplitude, amplitude]^3 (cube sides) -- except
    across the box's faces: a point on a face keeps that coordinate, so the box stays a box
    (jittered off its faces, the convex hull would bridge them with long flat tets of many
    neighbours). Positively oriented."""
    from scipy.spatial import Delaunay

    X, Y, Z = np.meshgrid(*[np.arange(k + 1.0) for k in n], indexing="ij")
    points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    del X, Y, Z
    jitter = np.random.default_rng(seed).uniform(-amplitude, amplitude, points.shape)
    jitter[(points == 0.0) | (points == np.asarray(n, dtype=float))] = 0.0
    points += jitter
    del jitter
    tets = np.ascontiguousarray(Delaunay(points).simplices, dtype=np.int64)
    d = points[tets[:, 1:]] - points[tets[:, :1]]
    flip = np.einsum("ij,ij->i", d[:, 0], np.cross(d[:, 1], d[:, 2])) < 0
    del d
    tets[flip] = tets[flip][:, [1, 0, 2, 3]]
    return points, tets


def build(args) -> tuple[dict, np.ndarray, np.ndarray, dict]:
    """The mesh, its face pairs, and what it took."""
    times = {}
    t0 = time.perf_counter()
    if args.mesh == "kuhn":
        n = grid_for(args.tets, args.aspect, 6.0)
        points, tets = box_tets(n)
        desc = f"Kuhn box {n[0]}x{n[1]}x{n[2]} cubes x 6 tets"
    else:
        n = grid_for(args.tets, args.aspect, 6.3)
        points, tets = jittered_tets(n, args.jitter, args.seed)
        desc = (f"Delaunay of the {n[0] + 1}x{n[1] + 1}x{n[2] + 1} grid points jittered by "
                f"+-{args.jitter} cube sides (seed {args.seed})")
    times["mesh_seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if args.mesh == "kuhn" and args.adjacency == "structured":
        pairs = box_face_pairs(n)
        how = "partition.box_face_pairs (structured)"
    else:
        from gdem_fracture.mesh.checks import face_adjacency

        pairs, _ = face_adjacency(tets)
        how = "mesh.checks.face_adjacency"
    times["adjacency_seconds"] = time.perf_counter() - t0
    mesh = {"kind": args.mesh, "description": desc, "cubes": list(n), "aspect": list(args.aspect),
            "tets": int(tets.shape[0]), "nodes": int(points.shape[0]), "face_pairs": int(pairs.shape[0]),
            "boundary_faces": int(4 * tets.shape[0] - 2 * pairs.shape[0]), "adjacency": how}
    return mesh, tets, pairs, times


def study(args) -> dict:
    t_start, load_start = time.perf_counter(), os.getloadavg()
    mesh, tets, pairs, times = build(args)
    print(f"mesh: {mesh['description']}: {mesh['tets']} tets, {mesh['nodes']} nodes, {mesh['face_pairs']} face pairs "
          f"(mesh {times['mesh_seconds']:.1f} s, adjacency {times['adjacency_seconds']:.1f} s, "
          f"peak {peak_rss_gb():.2f} GB)", flush=True)
    t0 = time.perf_counter()
    xadj, adjncy = tet_graph(tets, pairs)
    times["graph_seconds"] = time.perf_counter() - t0
    rows = []
    for P in args.parts:
        t0, c0 = time.perf_counter(), time.process_time()
        parts = partition_graph(xadj, adjncy, P, seed=args.seed)
        t_metis, c_metis = time.perf_counter() - t0, time.process_time() - c0
        t0 = time.perf_counter()
        hc = halo_counts(parts, pairs, P)
        hb = halo_bytes(parts, pairs, tets=None if args.no_continuum else tets, n_parts=P)
        t_count = time.perf_counter() - t0
        row = {"parts": P, "metis_seconds": t_metis, "metis_cpu_seconds": c_metis, "count_seconds": t_count,
               **hc.describe(), **hb.describe(),
               "cut_faces_max": int(hc.cut_faces.max()), "cut_faces_mean": float(hc.cut_faces.mean()),
               "tets_min": int(hc.owned.min())}
        rows.append(row)
        print(f"  {P:5d} parts: METIS {t_metis:6.1f} s ({c_metis:.1f} s CPU), counts {t_count:5.1f} s, "
              f"imbalance {row['imbalance']:.3f}, "
              f"ghosts max {row['ghosts_max']}, neighbours max {row['neighbours_max']}, "
              f"peak {peak_rss_gb():.2f} GB", flush=True)
        del parts
    return {"command": "python benchmarks/partition_study.py " + " ".join(sys.argv[1:]),
            "mesh": mesh, "seed": args.seed, "metis": metis_version(), "timings": times, "partitions": rows,
            "ghost_tet_bytes": 96, "shared_node_bytes": 24,
            "wall_seconds": time.perf_counter() - t_start, "cpu_seconds": time.process_time(),
            "peak_rss_gb": peak_rss_gb(), "load_average": {"start": list(load_start), "end": list(os.getloadavg()),
                                                           "cores": os.cpu_count()},
            "machine": {"python": platform.python_version(), "numpy": np.__version__,
                        "processor": platform.processor() or platform.machine()}}


def metis_version() -> str:
    try:
        from importlib.metadata import version

        return f"pymetis {version('pymetis')}"
    except Exception:  # pragma: no cover
        return "pymetis"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tets", type=float, default=1e7, help="about this many tets (default 1e7)")
    ap.add_argument("--parts", type=lambda s: [int(v) for v in s.split(",")], default=[64, 512, 4096])
    ap.add_argument("--mesh", choices=["kuhn", "jitter"], default="kuhn")
    ap.add_argument("--aspect", type=lambda s: [float(v) for v in s.split(",")], default=[4.0, 1.0, 1.0],
                    help="box length, height, width in cubes' ratio (default 4,1,1)")
    ap.add_argument("--jitter", type=float, default=0.3, help="point jitter of --mesh jitter, cube sides")
    ap.add_argument("--adjacency", choices=["structured", "generic"], default="structured",
                    help="face pairs of the Kuhn box from the grid or from mesh.checks.face_adjacency")
    ap.add_argument("--no-continuum", action="store_true", help="skip the shared-node (continuum) counts")
    ap.add_argument("--seed", type=int, default=0, help="METIS seed (and the jitter's)")
    ap.add_argument("--json", type=Path, help="write the study here")
    args = ap.parse_args(argv)
    result = study(args)
    print()
    print(study_table(result))
    print(f"\nwall {result['wall_seconds']:.1f} s, peak resident memory {result['peak_rss_gb']:.2f} GB "
          f"(mesh {result['timings']['mesh_seconds']:.1f} s, adjacency {result['timings']['adjacency_seconds']:.1f} s, "
          f"graph {result['timings']['graph_seconds']:.1f} s)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
