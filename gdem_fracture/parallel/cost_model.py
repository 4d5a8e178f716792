"""Cost of one explicit step of a domain-decomposed run, and the parallel efficiency it predicts.

Model (issue 16, docs/scaling.md)
---------------------------------
Every step each rank computes the forces of its own tets, exchanges its halo with its
neighbour parts (particle mode: the displacements of its ghost tets; continuum: the partial
forces of the nodes it shares) and joins the reductions of the run's ledger. The step is as
slow as the slowest rank:

    t(P) = c_tet * T_max + c_byte * B_max + c_lat * N_max + c_red * ceil(log2 P) * r

* ``T_max`` -- owned tets of the largest part (the work is the same per tet: one sweep over
  the own tets; ghosts are read, not computed, in either mode);
* ``B_max`` -- the most bytes a part sends or receives per step (the larger of the two: links
  are full duplex);
* ``N_max`` -- the most neighbour parts of a part: one message each way per neighbour and step,
  all posted at once, their latencies counted one after the other (no overlap of messages);
* ``ceil(log2 P)`` -- the depth of the tree of an allreduce of a few doubles (the ledger's
  energies and section forces), ``r`` of them per step (``reductions_per_step``, 1).

Each maximum is taken on its own (they need not be the same part), so t(P) is an upper
bound of the slowest part's sum. ``overlap=True`` computes the interior tets while the halo is
in flight, ``t = max(c_tet T_max, c_byte B_max + c_lat N_max) + reduction``: the optimistic
bound. One rank has no halo and no reduction: ``t(1) = c_tet T``, and the parallel efficiency
is ``E(P) = t(1) / (P t(P))`` (1 at P = 1; below 1 from imbalance ``T_max P / T`` and from
communication).

Constants
---------
``c_tet`` comes from a 1-rank step time (:func:`fit_c_tet`); until the MPI driver has been
timed, the serial engine's own step time (docs/performance.md, 1 thread, ~10^5 tets) stands
in for it (:data:`PROVISIONAL_C_TET`). ``c_byte = 1 / bandwidth`` and ``c_lat`` are typical
values of a machine class (:data:`MACHINES`) until measured 2-rank figures exist
(:func:`fit_comm`). Pure numpy; the CLI renders the study of
``benchmarks/partition_study.py`` with its predictions as markdown:

    python -m gdem_fracture.parallel.cost_model --study benchmarks/results/partition_study_1e7.json \
        [--measured runs.json] [--write docs/scaling.md]
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Machine:
    """Typical message costs of a class of machine (not measured here)."""

    name: str
    latency: float  # s per message (one each way per neighbour, both posted together)
    bandwidth: float  # B/s per rank
    reduction: float  # s per level of an allreduce tree of a few doubles

    @property
    def c_byte(self) -> float:
        return 1.0 / self.bandwidth


#: typical figures: shared-memory MPI inside one node (mpich/nemesis) and an InfiniBand cluster
MACHINES = {
    "shm": Machine("shared-memory MPI (one node)", latency=1e-6, bandwidth=5e9, reduction=1e-6),
    "ib": Machine("cluster, InfiniBand", latency=2e-6, bandwidth=10e9, reduction=2e-6),
}

#: provisional s per tet-step until a 1-rank MPI step is timed: the serial engine, 1 thread,
#: ~10^5 tets (docs/performance.md: fused particle step 77.2 ns at 99900 tets; small-strain
#: continuum 18.7 ns per element-step at 99900 tets)
PROVISIONAL_C_TET = {"particle": 77.2e-9, "continuum": 18.7e-9}

#: the study's per-part maxima each mode's halo is made of
MODE_KEYS = {"particle": ("particle_bytes_max", "neighbours_max"),
             "continuum": ("continuum_bytes_max", "continuum_neighbours_max")}


@dataclass(frozen=True)
class CostModel:
    """t(P) = c_tet T_max + c_byte B_max + c_lat N_max + c_red ceil(log2 P) r (module docstring)."""

    c_tet: float  # s per owned tet and step
    c_byte: float  # s per halo byte (1 / bandwidth)
    c_lat: float  # s per neighbour message
    c_red: float  # s per allreduce tree level
    reductions_per_step: float = 1.0
    overlap: bool = False
    source: str = ""  # where the constants come from, for the record

    @classmethod
    def from_machine(cls, machine: Machine | str, c_tet: float, **kw) -> "CostModel":
        m = MACHINES[machine] if isinstance(machine, str) else machine
        return cls(c_tet=c_tet, c_byte=m.c_byte, c_lat=m.latency, c_red=m.reduction,
                   source=kw.pop("source", m.name), **kw)

    def terms(self, tets_max, bytes_max, neighbours_max, n_parts) -> dict:
        """The four terms of t(P), s (arrays broadcast; zero halo and reduction at P = 1)."""
        P = np.asarray(n_parts, dtype=float)
        levels = np.ceil(np.log2(np.maximum(P, 1.0)))
        return {"compute": self.c_tet * np.asarray(tets_max, dtype=float),
                "bytes": self.c_byte * np.asarray(bytes_max, dtype=float),
                "latency": self.c_lat * np.asarray(neighbours_max, dtype=float),
                "reduction": self.c_red * levels * self.reductions_per_step}

    def step_time(self, tets_max, bytes_max, neighbours_max, n_parts):
        """t(P), s per step."""
        t = self.terms(tets_max, bytes_max, neighbours_max, n_parts)
        if self.overlap:
            return np.maximum(t["compute"], t["bytes"] + t["latency"]) + t["reduction"]
        return t["compute"] + t["bytes"] + t["latency"] + t["reduction"]

    def efficiency(self, total_tets, tets_max, bytes_max, neighbours_max, n_parts):
        """E(P) = t(1) / (P t(P)), t(1) = c_tet T."""
        t1 = self.c_tet * float(total_tets)
        return t1 / (np.asarray(n_parts, dtype=float) * self.step_time(tets_max, bytes_max, neighbours_max, n_parts))


# ----------------------------------------------------------------------------- fits
def fit_c_tet(step_seconds, n_tets) -> float:
    """c_tet from 1-rank step times: least squares through the origin of t = c_tet T over the
    samples (one sample: t / T)."""
    t, T = np.atleast_1d(np.asarray(step_seconds, float)), np.atleast_1d(np.asarray(n_tets, float))
    return float((t * T).sum() / (T * T).sum())


def fit_comm(step_seconds, tets_max, bytes_max, neighbours_max, n_parts, c_tet: float,
             machine: Machine | str = "shm", c_red: float | None = None,
             exchange_seconds=None) -> tuple[float, float]:
    """(c_byte, c_lat) from multi-rank step times, given ``c_tet`` (from :func:`fit_c_tet`) and the
    reduction cost (``c_red``, the machine's if None). The residual r = t - c_tet T_max -
    c_red ceil(log2 P) is the communication -- or, where the runs timed the halo exchange on its
    own (``exchange_seconds``: one exchange, ranks synchronised, the slowest rank's mean), that
    time, so that the ranks' imbalance and their sharing of one memory bus (in the step's
    residual, not a message cost) stay out of c_lat; with samples of at least two different halo sizes
    (e.g. 2 ranks on two meshes) ``r = c_byte B + c_lat N`` is fitted by least squares (each
    constant kept >= 0); with one halo size only the latency is fitted, c_byte staying the
    machine's (a single 2-rank run gives one equation). A negative residual (2 ranks faster per
    tet than 1, e.g. cache) gives c_lat = 0."""
    m = MACHINES[machine] if isinstance(machine, str) else machine
    c_red = m.reduction if c_red is None else c_red
    t = np.atleast_1d(np.asarray(step_seconds, float))
    T, B, N, P = (np.broadcast_to(np.atleast_1d(np.asarray(v, float)), t.shape)
                  for v in (tets_max, bytes_max, neighbours_max, n_parts))
    if exchange_seconds is not None:
        r = np.broadcast_to(np.atleast_1d(np.asarray(exchange_seconds, float)), t.shape)
    else:
        r = t - c_tet * T - c_red * np.ceil(np.log2(np.maximum(P, 1.0)))
    if np.unique(B).size >= 2:
        A = np.stack([B, N], axis=1)
        (cb, cl), *_ = np.linalg.lstsq(A, r, rcond=None)
        if cb < 0:
            cb, cl = 0.0, float((r * N).sum() / (N * N).sum())
        elif cl < 0:
            cb, cl = float((r * B).sum() / (B * B).sum()), 0.0
        return float(max(cb, 0.0)), float(max(cl, 0.0))
    cl = float(((r - m.c_byte * B) * N).sum() / (N * N).sum())
    return m.c_byte, max(cl, 0.0)


def model_from_measured(measured: dict, mode: str = "particle", machine: str = "shm") -> CostModel:
    """A model fitted to measured runs: ``{"one_rank": [{"step_seconds", "tets"}, ...],
    "multi_rank": [{"step_seconds", "ranks", "tets_max", "halo_bytes_max", "neighbours_max"}, ...]}``
    (multi_rank optional: without it the machine's c_byte, c_lat stay)."""
    one = measured["one_rank"]
    c_tet = fit_c_tet([s["step_seconds"] for s in one], [s["tets"] for s in one])
    model = CostModel.from_machine(machine, c_tet, source=f"c_tet fitted to {len(one)} 1-rank run(s)")
    multi = measured.get("multi_rank") or []
    if multi:
        timed = all("exchange_seconds" in s for s in multi)
        cb, cl = fit_comm([s["step_seconds"] for s in multi], [s["tets_max"] for s in multi],
                          [s["halo_bytes_max"] for s in multi], [s["neighbours_max"] for s in multi],
                          [s["ranks"] for s in multi], c_tet, machine,
                          exchange_seconds=[s["exchange_seconds"] for s in multi] if timed else None)
        model = replace(model, c_byte=cb, c_lat=cl,
                        source=model.source + f", c_byte and c_lat to {len(multi)} multi-rank run(s)"
                        + (" (their halo exchanges timed on their own)" if timed else ""))
    return model


def fitted_models(measured: dict) -> dict:
    """{mode: {machine: CostModel}} from measured runs: ``measured`` is either one set of runs
    (``{"one_rank": ..., "multi_rank": ...}``, the particle mode) or such sets keyed by mode
    (``{"particle": {...}, "continuum": {...}}``); a mode without runs keeps the provisional
    constants. The shm model takes the fitted message costs (2 ranks on one machine measure
    those), the ib model keeps the cluster's typical ones with the fitted c_tet."""
    per_mode = {"particle": measured} if "one_rank" in measured else measured
    out = {}
    for mode in MODE_KEYS:
        if mode in per_mode:
            shm = model_from_measured(per_mode[mode], mode, "shm")
            ib = CostModel.from_machine("ib", shm.c_tet,
                                        source=f"c_tet fitted, message costs typical of {MACHINES['ib'].name}")
        else:
            shm, ib = (CostModel.from_machine(mk, PROVISIONAL_C_TET[mode],
                                              source=f"provisional c_tet, message costs typical of {MACHINES[mk].name}")
                       for mk in ("shm", "ib"))
        out[mode] = {"shm": shm, "ib": ib}
    return out


# ----------------------------------------------------------------------------- predictions
def predict(study: dict, model: CostModel, mode: str = "particle") -> list[dict]:
    """Per part count of a partition study (``benchmarks/partition_study.py`` JSON): the step
    time, its terms and the parallel efficiency the model predicts (P = 1 first)."""
    bkey, nkey = MODE_KEYS[mode]
    T = int(study["mesh"]["tets"])
    rows = [{"parts": 1, "tets_max": T, "bytes_max": 0, "neighbours_max": 0}]
    for r in study["partitions"]:
        rows.append({"parts": int(r["parts"]), "tets_max": int(r["tets_max"]), "bytes_max": int(r[bkey]),
                     "neighbours_max": int(r[nkey])})
    out = []
    for r in rows:
        args = (r["tets_max"], r["bytes_max"], r["neighbours_max"], r["parts"])
        terms = {k: float(v) for k, v in model.terms(*args).items()}
        t = float(model.step_time(*args))
        e = float(model.efficiency(T, *args))
        out.append({**r, **{f"{k}_seconds": v for k, v in terms.items()}, "step_seconds": t,
                    "efficiency": e, "speedup": e * r["parts"]})
    return out


# ----------------------------------------------------------------------------- report
def study_table(result: dict) -> str:
    """A partition study (benchmarks/partition_study.py) as a markdown table: largest part (mean)."""
    cont = "continuum_bytes_max" in result["partitions"][0]
    head = ["parts", "tets max (mean)", "imbalance", "ghost tets max (mean)", "ghosts/owned max", "cut faces total",
            "cut faces max", "neighbours max (mean)", "particle halo kB/step max (recv, send)"]
    if cont:
        head += ["continuum: shared nodes max", "kB/step max", "node neighbours max (mean)"]
    head += ["METIS s wall (CPU)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in result["partitions"]:
        cells = [f"{r['parts']}", f"{r['tets_max']} ({r['tets_mean']:.0f})", f"{r['imbalance']:.3f}",
                 f"{r['ghosts_max']} ({r['ghosts_mean']:.0f})", f"{r['ghost_ratio_max']:.3f}",
                 f"{r['cut_faces_total']}", f"{r['cut_faces_max']}",
                 f"{r['neighbours_max']} ({r['neighbours_mean']:.1f})",
                 f"{r['particle_bytes_max'] / 1e3:.1f} ({r['particle_recv_bytes_max'] / 1e3:.1f}, "
                 f"{r['particle_send_bytes_max'] / 1e3:.1f})"]
        if cont:
            cells += [f"{r['shared_nodes_max']}", f"{r['continuum_bytes_max'] / 1e3:.1f}",
                      f"{r['continuum_neighbours_max']} ({r['continuum_neighbours_mean']:.1f})"]
        cpu = r.get("metis_cpu_seconds")
        cells += [f"{r['metis_seconds']:.1f}" + (f" ({cpu:.1f})" if cpu is not None else "")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _us(s: float) -> str:
    return f"{s * 1e6:.1f}"


def _measured_check(measured: dict, models: dict) -> list[str]:
    """The measured runs against the fitted model: per multi-rank run its step, the model's, and
    what the model leaves out (the step's residual beyond compute and the timed exchange)."""
    per_mode = {"particle": measured} if "one_rank" in measured else measured
    L = []
    for mode, runs in per_mode.items():
        model = models[mode]["shm"]
        for s in runs.get("multi_rank") or []:
            args = (s["tets_max"], s["halo_bytes_max"], s["neighbours_max"], s["ranks"])
            t_model = float(model.step_time(*args))
            t1 = model.c_tet * sum(r["tets"] for r in runs["one_rank"]) / len(runs["one_rank"])
            line = (f"- {mode}, {s['ranks']} ranks, {s['tets_max']} tets on the largest: measured "
                    f"{_us(s['step_seconds'])} us per step, model {_us(t_model)} us (compute "
                    f"{_us(model.c_tet * s['tets_max'])}, halo {_us(float(model.c_byte * s['halo_bytes_max']))} + "
                    f"{_us(float(model.c_lat * s['neighbours_max']))} latency); speed-up over 1 rank "
                    f"{t1 / s['step_seconds']:.2f}x measured, {t1 / t_model:.2f}x model")
            if "exchange_seconds" in s:
                rest = s["step_seconds"] - model.c_tet * s["tets_max"] - s["exchange_seconds"]
                line += (f". One halo exchange timed on its own: {_us(s['exchange_seconds'])} us; the rest of the "
                         f"step beyond compute and exchange, {_us(rest)} us ({100 * rest / s['step_seconds']:.1f} %), "
                         "is the ranks' imbalance and their sharing of this machine's memory bus and cores "
                         "(mpiexec, the OS), which the model leaves out")
            if "wait_seconds" in s:
                line += f"; time in the MPI wait per step, by rank: {', '.join(_us(w) for w in s['wait_seconds'])} us"
            L.append(line + ".")
    return L + [""] if L else []


def render(study: dict, study_path: str, measured: dict | None = None, measured_path: str | None = None,
           compare: list[tuple[dict, str]] = (), write: str = "docs/scaling.md") -> str:
    """docs/scaling.md: the partition study's table, its timings and the model's predictions;
    ``compare``: (study, path) of other meshes, tabled after the main one."""
    mesh, parts = study["mesh"], study["partitions"]
    T = mesh["tets"]
    cmd = " && ".join([study["command"]] + [s["command"] for s, _ in compare]
                      + [f"python -m gdem_fracture.parallel.cost_model --study {study_path}"
                         + "".join(f" --compare {p}" for _, p in compare)
                         + (f" --measured {measured_path}" if measured_path else "") + f" --write {write}"])
    L = [f"Generated by `{cmd}`; do not edit by hand.", "",
         "# Scaling out: partitions, halos and a cost model (issue 16)", "",
         "How far the MPI domain decomposition (`gdem_fracture.parallel`) can scale, predicted from a model of a "
         "step's cost whose communication terms are counted on real METIS partitions of a large mesh. The model's "
         "constants are typical values until the MPI driver's 1- and 2-rank runs are timed (see the last section).",
         "", f"## Partitions of a 10^{round(math.log10(T))}-tet mesh", ""]
    L += [f"Mesh: {mesh['description']} (`--mesh {mesh['kind']}`): {T} tets, {mesh['nodes']} nodes, "
          f"{mesh['face_pairs']} interior faces, {mesh['boundary_faces']} boundary faces; face pairs by "
          f"`{mesh['adjacency']}`. The box is a beam {mesh['aspect'][0]:g}:{mesh['aspect'][1]:g}:{mesh['aspect'][2]:g} "
          "(length : height : width) of unit cubes, each cut into the 6 Kuhn tets of `mesh.box.structured_box`. "
          "METIS partitions the tets' face-adjacency (dual) graph, unweighted (a vertex per tet, an edge per shared "
          f"face), k-way with its default 3 % imbalance tolerance, seed {study['seed']} ({study['metis']}, "
          "`partition.partition_graph`, the call `partition_tets` makes for a real run); the halos are counted by "
          "`partition.halo_counts` and `partition.halo_bytes`.", "",
          "Per part (largest part, where the step waits; mean over parts in brackets): owned tets; ghost tets "
          "(distinct tets of other parts across its cut faces); cut faces (its faces whose partner is elsewhere); "
          "neighbour parts (sharing a face); particle-mode halo: "
          f"{study['ghost_tet_bytes']} bytes per ghost tet received per step (4 unshared nodes x 3 doubles of "
          "displacement) and as much per own tet and part it is a ghost of, sent; continuum (shared nodes): nodes "
          f"held with another part, {study['shared_node_bytes']} bytes (3 doubles of partial force) per shared node "
          "and other part holding it, sent as much as received, and the parts sharing a node (edge and corner "
          "contacts count too).", ""]
    L += [study_table(study), ""]
    tm = study["timings"]
    L += ["METIS (each `part_graph` call, one thread; wall and CPU seconds): "
          + ", ".join(f"{r['parts']} parts {r['metis_seconds']:.1f} s" + (
              f" ({r['metis_cpu_seconds']:.1f} s CPU)" if "metis_cpu_seconds" in r else "") for r in parts)
          + f". The whole study: {study['wall_seconds']:.0f} s wall"
          + (f", {study['cpu_seconds']:.0f} s CPU" if "cpu_seconds" in study else "")
          + f", peak resident memory {study['peak_rss_gb']:.2f} GB "
          f"(mesh {tm['mesh_seconds']:.1f} s, face pairs {tm['adjacency_seconds']:.1f} s, CSR graph "
          f"{tm['graph_seconds']:.1f} s; the rest METIS and the counts)."]
    la = study.get("load_average")
    if la and max(la["start"][0], la["end"][0]) > 0.5 * la["cores"]:
        L[-1] += (f" Load average {la['start'][0]:.1f} at the start, {la['end'][0]:.1f} at the end on {la['cores']} "
                  "cores: other work shared the machine, so the CPU seconds are the figures to go by.")
    L += [""]
    cut = [r["cut_faces_total"] / mesh["face_pairs"] for r in parts]
    L += ["Cut faces as a share of all interior faces: "
          + ", ".join(f"{r['parts']} parts {100 * c:.2f} %" for r, c in zip(parts, cut)) + ". "
          "For a cube-like part of n tets the ghost layer grows as n^(2/3): the ratio of ghost to owned tets of the "
          "largest part is " + ", ".join(f"{r['ghost_ratio_max']:.3f}" for r in parts)
          + f" at {', '.join(str(r['parts']) for r in parts)} parts.", ""]

    for other, path in compare:
        om = other["mesh"]
        L += [f"### For comparison: {om['tets']} tets, `--mesh {om['kind']}`", "",
              f"`{path}`: {om['description']} (`--mesh {om['kind']}`): {om['tets']} tets, {om['nodes']} nodes, "
              f"{om['face_pairs']} interior faces (face pairs by `{om['adjacency']}`); study "
              f"{other['wall_seconds']:.0f} s wall, peak {other['peak_rss_gb']:.2f} GB.", "", study_table(other), ""]
        L += ["Cut faces as a share of all interior faces: "
              + ", ".join(f"{r['parts']} parts {100 * r['cut_faces_total'] / om['face_pairs']:.2f} %"
                          for r in other["partitions"]) + ".", ""]
    # ---- model
    L += ["## Cost model", "",
          "`gdem_fracture/parallel/cost_model.py`. A step of P ranks is as slow as its slowest rank:", "",
          "    t(P) = c_tet * T_max + c_byte * B_max + c_lat * N_max + c_red * ceil(log2 P)", "",
          "- `T_max`: owned tets of the largest part. Each rank sweeps its own tets once per step; ghosts are only "
          "read (particle mode: a tet computes its side of each of its bonds, so a cut bond's two sides are computed "
          "by their two owners, no work is repeated; continuum: elements by their owner, shared nodes summed).",
          "- `B_max`: the most bytes a part sends or receives per step (the larger of the two; links are full duplex).",
          "- `N_max`: the most neighbour parts of a part; one message each way per neighbour and step, posted "
          "together, their latencies added (no overlap between messages).",
          "- `ceil(log2 P)`: depth of an allreduce tree for the ledger's per-step sums (energies, section forces), "
          "one allreduce of a few doubles per step.",
          "- The maxima are taken independently (they need not be the same part): an upper bound of the slowest "
          "part's own sum. No overlap of communication with computation (the `overlap=True` variant, "
          "`max(compute, halo) + reduction`, is the optimistic bound and is shown below too).",
          "- `t(1) = c_tet * T` (one rank: no halo, no reduction), `E(P) = t(1) / (P t(P))`: 1 at one rank, lowered by "
          "the imbalance `T_max P / T` and by the communication terms.",
          "- `c_tet` is the same at every part size: the cache gains of small parts (2.5k tets per part at 4096 ranks "
          "fit in L2) and the memory-bandwidth loss of ranks sharing a node are both left out.", ""]
    if measured:
        models = fitted_models(measured)
        L += [f"Constants fitted to `{measured_path}` where it has runs of the mode, provisional otherwise: "
              + "; ".join(f"{mode}: {per['shm'].source}" for mode, per in models.items())
              + ". The `shm` row takes the fitted message costs (2 ranks on one machine); the `ib` row keeps the "
              "cluster's typical ones with the fitted c_tet.", ""]
    else:
        models = {mode: {mk: CostModel.from_machine(mk, PROVISIONAL_C_TET[mode]) for mk in MACHINES}
                  for mode in MODE_KEYS}
        L += ["Constants (**provisional: the 1-2 rank fit is pending**):", "",
              f"- `c_tet` particle mode {PROVISIONAL_C_TET['particle'] * 1e9:.1f} ns, continuum "
              f"{PROVISIONAL_C_TET['continuum'] * 1e9:.1f} ns per tet-step: the serial engine's own step, 1 thread, "
              "99900 tets (docs/performance.md: the fused particle step; the small-strain continuum's assembled "
              "stiffness sweep), not a 1-rank MPI run. The fused particle step does 4 steps per memory pass while "
              "no load acts; a driver that exchanges halos every step cannot, so its c_tet may be larger (the staged "
              "step: 124 ns), which would raise the predicted efficiencies.",
              "- " + "; ".join(f"`{k}` ({m.name}): latency {m.latency * 1e6:g} us per message, "
                               f"{m.bandwidth / 1e9:g} GB/s, {m.reduction * 1e6:g} us per allreduce level"
                               for k, m in MACHINES.items())
              + ". Typical figures of the class, not measured. The shm row at 512 and 4096 ranks is hypothetical "
              "(no one node has that many cores); a real run mixes both (shared memory inside a node, the network "
              "between nodes).", ""]

    L += ["### Predicted parallel efficiency", ""]
    head = ["mode", "machine", "c_tet ns"] + [f"E({r['parts']})" for r in parts] + \
           [f"E({r['parts']}) overlap" for r in parts]
    L += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for mode, per in models.items():
        for mk, model in per.items():
            e = predict(study, model, mode)[1:]
            eo = predict(study, replace(model, overlap=True), mode)[1:]
            L.append("| " + " | ".join([mode, mk, f"{model.c_tet * 1e9:.1f}"] + [f"{p['efficiency']:.3f}" for p in e]
                                       + [f"{p['efficiency']:.3f}" for p in eo]) + " |")
    L += ["", "The terms of a step (us per step, no overlap):", ""]
    head = ["mode", "machine", "parts", "compute", "halo bytes", "latency", "reduction", "step", "efficiency",
            "speedup"]
    L += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for mode, per in models.items():
        for mk, model in per.items():
            for p in predict(study, model, mode):
                L.append("| " + " | ".join([mode, mk, str(p["parts"]), _us(p["compute_seconds"]),
                                            _us(p["bytes_seconds"]), _us(p["latency_seconds"]),
                                            _us(p["reduction_seconds"]), _us(p["step_seconds"]),
                                            f"{p['efficiency']:.3f}", f"{p['speedup']:.0f}"]) + " |")
    L += [""]
    for mode, per in models.items():
        for mk, model in per.items():
            pr = predict(study, model, mode)[1:]
            parts_txt = []
            for p in pr:
                comm = {k: p[f"{k}_seconds"] for k in ("bytes", "latency", "reduction")}
                big = max(comm, key=comm.get)
                share = sum(comm.values()) / p["step_seconds"]
                parts_txt.append(f"{p['parts']} parts {100 * share:.0f} % (most: {big}; imbalance "
                                 f"{p['tets_max'] * p['parts'] / T:.3f})")
            L.append(f"- {mode}, {mk}: communication's share of a step " + ", ".join(parts_txt) + ".")
    L += [""]
    L += ["## 1-2 rank fit" + ("" if measured else " (pending)"), ""]
    if measured:
        L += [f"Fitted to `{measured_path}`: "
              + "; ".join(f"{mode}: c_tet {per['shm'].c_tet * 1e9:.1f} ns, c_byte {per['shm'].c_byte * 1e9:.3f} ns/B "
                          f"({1e-9 / per['shm'].c_byte:.2f} GB/s), c_lat {per['shm'].c_lat * 1e6:.2f} us"
                          for mode, per in models.items()) + ".", ""]
        L += _measured_check(measured, models)
    else:
        L += ["Pending the MPI driver (`gdem_fracture/parallel/driver.py`). To fit, time the driver's step on one rank "
              "and on two (same mesh; a second mesh size gives the bandwidth apart from the latency), write",
              "", "    {\"one_rank\": [{\"step_seconds\": ..., \"tets\": ...}],",
              "     \"multi_rank\": [{\"step_seconds\": ..., \"ranks\": 2, \"tets_max\": ..., \"halo_bytes_max\": ..., "
              "\"neighbours_max\": 1}]}", "",
              "(`halo_bytes_max` and `neighbours_max` of the run's own partition: `particle_bytes_max` of "
              "`partition.halo_bytes(...).describe()` and `neighbours_max` of `partition.halo_counts(...).describe()`) "
              "and re-run the command at the top with `--measured that.json`: `fit_c_tet` takes c_tet from the 1-rank "
              "runs, `fit_comm` the residual of the 2-rank runs (c_lat alone from one halo size, c_byte and c_lat "
              "from two or more). Two ranks on this 2-core machine share one memory bus and have one neighbour, so "
              "they measure shared-memory latency and bandwidth, not a cluster's, and any slowdown of the compute "
              "from the shared bus lands in the communication residual; the `ib` figures stay assumptions until a "
              "cluster run.", ""]
    return "\n".join(L)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Predict parallel efficiency from a partition study")
    ap.add_argument("--study", type=Path, required=True, help="JSON of benchmarks/partition_study.py")
    ap.add_argument("--measured", type=Path, help="1-/multi-rank step times to fit (see model_from_measured)")
    ap.add_argument("--compare", type=Path, action="append", default=[],
                    help="another study (e.g. the jittered mesh) to table after the main one; repeatable")
    ap.add_argument("--write", type=Path, help="write the markdown here (default: print it)")
    args = ap.parse_args(argv)
    study = json.loads(args.study.read_text())
    measured = json.loads(args.measured.read_text()) if args.measured else None
    compare = [(json.loads(p.read_text()), p.as_posix()) for p in args.compare]
    text = render(study, args.study.as_posix(), measured, args.measured.as_posix() if args.measured else None,
                  compare, args.write.as_posix() if args.write else "docs/scaling.md")
    if args.write:
        args.write.write_text(text)
        print(f"wrote {args.write}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
