"""Partitions of the tets' face graph, their halos, the structured study mesh and the cost model
(gdem_fracture/parallel/partition.py, cost_model.py; benchmarks/partition_study.py)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gdem_fracture.mesh.box import structured_box
from gdem_fracture.mesh.checks import face_adjacency
from gdem_fracture.parallel import cost_model as cm
from gdem_fracture.parallel.partition import (GHOST_TET_BYTES, SHARED_NODE_BYTES, box_face_pairs, box_tets,
                                              halo_bytes, halo_counts, partition_graph, partition_tets, tet_graph)

ROOT = Path(__file__).resolve().parents[1]


def _box(n=(8, 4, 4)):
    mesh = structured_box(n)
    pairs, _ = face_adjacency(mesh.tets)
    return mesh.tets, pairs


def _random_parts(T, P, seed=0):
    rng = np.random.default_rng(seed)
    parts = rng.integers(0, P, T)
    parts[:P] = np.arange(P)  # every part used
    return parts


# ----------------------------------------------------------------------------- METIS parts
@pytest.mark.parametrize("P", [2, 4, 8, 16])
def test_partition_tets_balanced_and_complete(P):
    pytest.importorskip("pymetis")
    tets, pairs = _box()
    parts = partition_tets(tets, P, pairs)
    assert parts.shape == (len(tets),) and parts.dtype == np.int64
    assert parts.min() == 0 and parts.max() == P - 1  # every tet in exactly one part of 0..P-1
    owned = np.bincount(parts, minlength=P)
    assert owned.sum() == len(tets) and (owned > 0).all()
    assert owned.max() / owned.mean() <= 1.05
    # deterministic, and the same as partitioning the CSR graph directly
    assert np.array_equal(parts, partition_tets(tets, P, pairs))
    assert np.array_equal(parts, partition_graph(*tet_graph(tets, pairs), P))
    # a partition of a box cuts far fewer faces than a random one
    assert halo_counts(parts, pairs, P).cut_faces.sum() < 0.5 * halo_counts(_random_parts(len(tets), P), pairs,
                                                                           P).cut_faces.sum()


def test_partition_one_part_and_too_many():
    tets, pairs = _box((2, 1, 1))
    assert (partition_tets(tets, 1, pairs) == 0).all()
    with pytest.raises(ValueError):
        partition_tets(tets, len(tets) + 1, pairs)


def test_tet_graph_is_symmetric_csr():
    tets, pairs = _box((3, 2, 2))
    xadj, adjncy = tet_graph(tets, pairs)
    assert xadj[0] == 0 and xadj[-1] == adjncy.size == 2 * len(pairs)
    edges = {(int(i), int(j)) for i in range(len(tets)) for j in adjncy[xadj[i]:xadj[i + 1]]}
    assert edges == {(int(a), int(b)) for a, b in pairs} | {(int(b), int(a)) for a, b in pairs}


# ----------------------------------------------------------------------------- halo counts, brute force
def _brute_halos(tets, parts, pairs, P):
    nbr = {t: set() for t in range(len(tets))}
    for a, b in pairs.tolist():
        nbr[a].add(b)
        nbr[b].add(a)
    owned = [0] * P
    ghosts = [set() for _ in range(P)]
    cut = [0] * P
    links = [set() for _ in range(P)]
    sent = [set() for _ in range(P)]  # (own tet, destination part)
    for t in range(len(tets)):
        r = int(parts[t])
        owned[r] += 1
        for u in nbr[t]:
            s = int(parts[u])
            if s != r:
                ghosts[r].add(u)
                cut[r] += 1
                links[r].add(s)
                sent[r].add((t, s))
    holders = {}
    for t in range(len(tets)):
        for v in tets[t].tolist():
            holders.setdefault(v, set()).add(int(parts[t]))
    shared = [0] * P
    cont = [0] * P
    node_links = [set() for _ in range(P)]
    for v, hs in holders.items():
        for r in hs:
            if len(hs) > 1:
                shared[r] += 1
                cont[r] += (len(hs) - 1) * SHARED_NODE_BYTES
                node_links[r] |= hs - {r}
    return {"owned": owned, "ghosts": [len(g) for g in ghosts], "cut": cut, "neighbours": [len(s) for s in links],
            "recv": [len(g) * GHOST_TET_BYTES for g in ghosts], "send": [len(s) * GHOST_TET_BYTES for s in sent],
            "shared": shared, "continuum": cont, "node_neighbours": [len(s) for s in node_links]}


@pytest.mark.parametrize("how", ["random", "slabs", "metis"])
def test_halo_counts_and_bytes_match_brute_force(how):
    tets, pairs = _box((6, 3, 3))
    T, P = len(tets), 5
    if how == "random":
        parts = _random_parts(T, P)
    elif how == "slabs":
        parts = np.minimum(np.arange(T) * P // T, P - 1)
    else:
        pytest.importorskip("pymetis")
        parts = partition_tets(tets, P, pairs)
    ref = _brute_halos(tets, parts, pairs, P)
    hc = halo_counts(parts, pairs, P)
    assert hc.owned.tolist() == ref["owned"]
    assert hc.ghosts.tolist() == ref["ghosts"]
    assert hc.cut_faces.tolist() == ref["cut"]
    assert hc.neighbours.tolist() == ref["neighbours"]
    hb = halo_bytes(parts, pairs, tets=tets, n_parts=P)
    assert hb.particle_recv.tolist() == ref["recv"]
    assert hb.particle_send.tolist() == ref["send"]
    assert hb.particle_recv.sum() == hb.particle_send.sum()  # every ghost is sent by its owner
    assert hb.shared_nodes.tolist() == ref["shared"]
    assert hb.continuum.tolist() == ref["continuum"]
    assert hb.continuum_neighbours.tolist() == ref["node_neighbours"]
    d = {**hc.describe(), **hb.describe()}
    assert d["cut_faces_total"] == sum(ref["cut"]) // 2 and d["particle_recv_bytes_max"] == max(ref["recv"])
    # without the tets only the particle bytes
    assert halo_bytes(parts, pairs, n_parts=P).continuum is None


def test_halo_of_one_part_is_empty():
    tets, pairs = _box((2, 2, 2))
    parts = np.zeros(len(tets), np.int64)
    hc, hb = halo_counts(parts, pairs), halo_bytes(parts, pairs, tets=tets)
    assert hc.ghosts.tolist() == [0] and hc.neighbours.tolist() == [0]
    assert hb.particle_recv.tolist() == [0] and hb.continuum.tolist() == [0] and hb.continuum_neighbours.tolist() == [0]


# ----------------------------------------------------------------------------- the study mesh
@pytest.mark.parametrize("n", [(1, 1, 1), (2, 1, 1), (1, 3, 1), (1, 1, 4), (3, 4, 5), (7, 2, 3)])
def test_box_tets_and_structured_pairs_equal_the_engine(n):
    points, tets = box_tets(n)
    mesh = structured_box(n, size=n)
    assert np.array_equal(tets, mesh.tets)
    assert np.allclose(points, mesh.points)
    assert np.array_equal(box_face_pairs(n), face_adjacency(tets)[0])


# ----------------------------------------------------------------------------- cost model
def _model(**kw):
    return cm.CostModel(**{"c_tet": 80e-9, "c_byte": 1 / 5e9, "c_lat": 1e-6, "c_red": 1e-6, **kw})


def test_efficiency_is_one_on_one_rank_and_falls_with_the_halo():
    T = 1_000_000
    for overlap in (False, True):
        m = _model(overlap=overlap)
        assert m.efficiency(T, T, 0, 0, 1) == pytest.approx(1.0)
        e = m.efficiency(T, T / 64, np.array([0, 1e3, 1e5, 1e6, 1e7, 1e8]), 12, 64)
        assert np.all(e <= 1.0) and np.all(np.diff(e) <= 0) and e[-1] < e[0]  # falls as the halo grows
        assert m.efficiency(T, 1.05 * T / 64, 0, 0, 64) < m.efficiency(T, T / 64, 0, 0, 64)  # imbalance
    m = _model()  # without overlap every byte and message costs
    assert m.efficiency(T, T, 1e6, 10, 1) < 1.0
    assert np.all(np.diff(m.efficiency(T, T / 64, np.array([0, 1e3, 1e5, 1e6]), 12, 64)) < 0)
    assert m.efficiency(T, T / 64, 1e5, 30, 64) < m.efficiency(T, T / 64, 1e5, 10, 64)  # more neighbours
    assert m.efficiency(T, T / 4096, 1e3, 12, 4096) < m.efficiency(T, T / 64, 1e3, 12, 64)  # deeper reduction
    # no communication and no imbalance: perfect
    assert _model(c_red=0.0).efficiency(6400, 100, 0, 0, 64) == pytest.approx(1.0)


def test_step_time_terms():
    m = _model()
    t = m.terms(1000, 5e4, 10, 8)
    assert t["compute"] == pytest.approx(80e-6) and t["bytes"] == pytest.approx(10e-6)
    assert t["latency"] == pytest.approx(10e-6) and t["reduction"] == pytest.approx(3e-6)
    assert m.step_time(1000, 5e4, 10, 8) == pytest.approx(103e-6)
    assert _model(overlap=True).step_time(1000, 5e4, 10, 8) == pytest.approx(83e-6)
    assert m.terms(1000, 0, 0, 1)["reduction"] == 0.0


def test_fits_recover_the_constants():
    assert cm.fit_c_tet(0.08, 1e6) == pytest.approx(80e-9)
    assert cm.fit_c_tet([0.08, 0.16], [1e6, 2e6]) == pytest.approx(80e-9)
    true = cm.CostModel(c_tet=80e-9, c_byte=1 / 3e9, c_lat=1.5e-6, c_red=1e-6)
    T = np.array([5e4, 5e5, 2e6])
    B = np.array([2e4, 1e5, 3e5])
    N = np.array([1, 1, 1])
    t = true.step_time(T, B, N, 2)
    cb, cl = cm.fit_comm(t, T, B, N, 2, c_tet=80e-9, machine="shm", c_red=1e-6)
    assert cb == pytest.approx(1 / 3e9, rel=1e-6) and cl == pytest.approx(1.5e-6, rel=1e-6)
    # one halo size: the latency alone, the bandwidth stays the machine's
    cb1, cl1 = cm.fit_comm(t[1], T[1], B[1], 1, 2, c_tet=80e-9, machine="shm", c_red=1e-6)
    assert cb1 == cm.MACHINES["shm"].c_byte
    assert cl1 == pytest.approx(1.5e-6 + (1 / 3e9 - cb1) * B[1], rel=1e-6)
    measured = {"one_rank": [{"step_seconds": 0.08, "tets": 1e6}],
                "multi_rank": [{"step_seconds": float(t[k]), "ranks": 2, "tets_max": float(T[k]),
                                "halo_bytes_max": float(B[k]), "neighbours_max": 1} for k in range(3)]}
    m = cm.model_from_measured(measured, "particle", "shm")
    assert m.c_tet == pytest.approx(80e-9) and m.c_byte == pytest.approx(1 / 3e9, rel=1e-6)


def test_a_timed_exchange_keeps_the_ranks_imbalance_out_of_the_latency():
    """A 2-rank step 5 ms slower than its compute (imbalance, a shared memory bus) with a halo
    exchange timed on its own at 20 us: c_lat comes from the exchange, not from the step."""
    c_tet, T, B = 100e-9, 5e5, 4e4
    exchange = 20e-6
    step = c_tet * T + 5e-3
    sample = {"step_seconds": step, "ranks": 2, "tets_max": T, "halo_bytes_max": B, "neighbours_max": 1}
    measured = {"one_rank": [{"step_seconds": c_tet * 2 * T, "tets": 2 * T}], "multi_rank": [sample]}
    residual = cm.model_from_measured(measured, "particle", "shm")
    assert residual.c_lat > 4e-3  # the step's residual read as latency
    measured["multi_rank"] = [dict(sample, exchange_seconds=exchange)]
    timed = cm.model_from_measured(measured, "particle", "shm")
    assert timed.c_lat == pytest.approx(exchange - cm.MACHINES["shm"].c_byte * B, rel=1e-9)
    assert "timed on their own" in timed.source
    text = "\n".join(cm._measured_check(measured, {"particle": {"shm": timed}}))
    assert "speed-up over 1 rank" in text and "imbalance" in text


def _study(P=(4, 16)):
    rows = []
    for p in P:
        rows.append({"parts": p, "tets_max": 1000 // p + 5, "tets_mean": 1000 / p, "imbalance": 1.02,
                     "ghosts_max": 40 * p, "ghosts_mean": 30.0 * p, "ghost_ratio_max": 0.1, "cut_faces_total": 50 * p,
                     "cut_faces_max": 40 * p, "neighbours_max": p - 1, "neighbours_mean": p / 2,
                     "particle_bytes_max": 96 * 40 * p, "particle_recv_bytes_max": 96 * 40 * p,
                     "particle_send_bytes_max": 96 * 40 * p, "shared_nodes_max": 10 * p,
                     "continuum_bytes_max": 24 * 10 * p, "continuum_neighbours_max": p - 1,
                     "continuum_neighbours_mean": p / 2, "metis_seconds": 0.1})
    return {"command": "python benchmarks/partition_study.py --tets 1000", "seed": 0, "metis": "pymetis",
            "mesh": {"kind": "kuhn", "description": "box", "tets": 1000, "nodes": 300, "face_pairs": 1800,
                     "boundary_faces": 400, "aspect": [4, 1, 1], "adjacency": "x"},
            "timings": {"mesh_seconds": 0.0, "adjacency_seconds": 0.0, "graph_seconds": 0.0},
            "partitions": rows, "ghost_tet_bytes": 96, "shared_node_bytes": 24, "wall_seconds": 1.0, "peak_rss_gb": 0.1}


def test_predict_and_render_from_a_study():
    study = _study()
    m = cm.CostModel.from_machine("ib", 80e-9)
    pr = cm.predict(study, m, "particle")
    assert [p["parts"] for p in pr] == [1, 4, 16]
    assert pr[0]["efficiency"] == pytest.approx(1.0) and pr[0]["speedup"] == pytest.approx(1.0)
    assert pr[1]["efficiency"] > pr[2]["efficiency"]
    text = cm.render(study, "s.json")
    assert text.splitlines()[0] == ("Generated by `python benchmarks/partition_study.py --tets 1000 && python -m "
                                    "gdem_fracture.parallel.cost_model --study s.json --write docs/scaling.md`; "
                                    "do not edit by hand.")
    assert "## Partitions of a 10^3-tet mesh" in text and "pending" in text
    other = {**study, "command": "python benchmarks/partition_study.py --mesh jitter"}
    text = cm.render(study, "s.json", compare=[(other, "j.json")])
    assert "--compare j.json" in text.splitlines()[0] and "--mesh jitter &&" in text.splitlines()[0]
    assert text.count("| parts | tets max") == 2
    measured = {"one_rank": [{"step_seconds": 1000 * 60e-9, "tets": 1000}],
                "multi_rank": [{"step_seconds": 510 * 60e-9 + 5e-6, "ranks": 2, "tets_max": 510,
                                "halo_bytes_max": 4000, "neighbours_max": 1}]}
    text = cm.render(study, "s.json", measured=measured, measured_path="m.json")
    assert "--measured m.json --write" in text.splitlines()[0]
    assert "Constants fitted to `m.json`" in text and "## 1-2 rank fit\n" in text
    assert "| particle | shm | 60.0 |" in text
    assert "| particle | ib | 60.0 |" in text and "| continuum | shm | 18.7 |" in text  # continuum: no runs
    models = cm.fitted_models(measured)
    assert models["particle"]["ib"].c_lat == cm.MACHINES["ib"].latency
    assert models["particle"]["shm"].c_lat == pytest.approx(5e-6 - 4000 / 5e9 - 1e-6)


def test_benchmark_and_cost_model_cli(tmp_path):
    pytest.importorskip("pymetis")
    out = tmp_path / "study.json"
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "partition_study.py"), "--tets", "3000",
                          "--parts", "2,8", "--json", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    study = json.loads(out.read_text())
    assert study["mesh"]["tets"] == 6 * np.prod(study["mesh"]["cubes"]) and 2000 < study["mesh"]["tets"] < 4000
    assert [r["parts"] for r in study["partitions"]] == [2, 8]
    for r in study["partitions"]:
        assert r["imbalance"] <= 1.05 and r["particle_bytes_max"] >= r["ghosts_max"] * 96
    doc = tmp_path / "scaling.md"
    run = subprocess.run([sys.executable, "-m", "gdem_fracture.parallel.cost_model", "--study", str(out), "--write",
                          str(doc)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert "Predicted parallel efficiency" in doc.read_text()
