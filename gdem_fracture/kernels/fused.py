"""Fused full step of the common particle scene: frame-free bonds without history or failure.

One sweep over the tets per time step does everything a step needs (forces at u_k, the two
half kicks of velocity Verlet and the drift), so each tet's data streams through the core once:

    f_k       = element(u_k) + bonds(u_k)          (each tet its own side of its bonds)
    v_{k+1/2} = (v_{k-1/2} + s f_k) + s f_k        (s = dt / 2m: the same two half kicks as
                                                    the staged step, in the same order)
    u_{k+1}   = u_k + dt v_{k+1/2}                 (into the *other* u buffer)

The bonds read the partner tets' nodes of u_k while other threads write u_{k+1}, so u is
double-buffered: each tet writes only its own four nodes of the other buffer, nothing is
scattered, there are no races, and the result does not depend on the thread count (each tet
does the same float operations whichever thread runs it). The forces never go to memory: a
block of tets computes and uses them in one loop (small meshes), or, on large meshes, computes
them into a per-block scratch that stays in cache and then updates (see ``sweep``). The
velocity holds v_{k+1/2} between sweeps (the integrator gets v at whole steps back at the end of
a stretch of steps, see ``ExplicitIntegrator``).

The bonds are the law's: the sweep runs any law whose declaration lets each tet evaluate its own
side of its bonds -- frame-free (the traction in global axes, t(-opening) = -t(opening)), no
history, scalar parameters (``codegen.per_tet_obstacles``) -- in a scene without failure, contact,
damping or prescribed velocities (``gdem_fracture.stages``: the choice follows the stages'
and the law's declared properties, never a law's name, nor linearity). The law's kernels are
instantiated per law: ``codegen.fused_kernel_module`` writes a module with the law's traction
inlined into the block loops (``slot_codegen.FusedGen``, generated from the same pieces as the
staged step's bond kernel) followed by the text of ``fused_sweep.py`` (the sweeps' control: one
pass, three stages per block, several steps per pass), so numba compiles them for that law and
caches them; ``FusedStepper.kernels`` is that module, and what does not depend on the law (the
layout, the loads, the continuum's sweep) is here.

Bytes streamed per tet and sweep (float64 unless noted):
    u_k own nodes 96 (read) + u_{k+1} 96 (write) + v 192 (read + write)
    + shape gradients and volume 80 + partner indices 48 (int32)
    + inverse mass 8 (one per tet: its four nodes have the same lumped mass)  = 520 bytes.
The bond coefficients A/12 are not stored: each tet computes them from its own geometry
(A_f = 3 V |grad N_f| for the face opposite node f), equal to the stored face areas to
round-off (so action and reaction of a bond agree to round-off rather than bitwise, and the
fused step agrees with the staged one to round-off); a face without a bond pairs its nodes with
themselves (zero opening, zero force).
The partner nodes are gathered from u_k; with tets sorted along the long axis they are
neighbours in memory and are (nearly always) in cache already.

External nodal loads (tractions) are applied after the sweep as a sparse correction of the
loaded nodes (their velocity and new position), which also books the loads' work.

While no load acts, ``DEPTH`` steps go in one pass over memory (``sweep_deep``, temporal
blocking): the later steps follow the first a few blocks behind, on data still in cache, with
each tet's float operations those of single sweeps (bitwise the same result). Partner nodes are
gathered through unsigned indices (``kernels.kernel_index``). Where the mesh's own row length
would crowd the cache sets, the sweeps run on padded rows (``slot_stride``, ``FusedStepper``).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from gdem_fracture.kernels.continuum import bsr_sweep
from gdem_fracture.kernels.verlet import load_power

# the bytes listed in the module docstring: u own 12, u next 12, v 2 x 12, geometry 10,
# inverse mass 1 (float64); partners 12 (int32)
BYTES_PER_TET_STEP = 8 * (12 + 12 + 24 + 10 + 1) + 4 * 12

BLOCK = 1024  # tets per parallel block (the block's streams stay well inside L2)
# Up to this many tets one loop per block does everything (fastest while the arrays are mostly in
# cache); above, three stages per block (fewer arrays streaming at once: see ``sweep_staged``).
ONEPASS_MAX_TETS = 250_000
# Steps per pass over memory while no load acts (``sweep_deep``). On the 99,900-tet bar 4 steps
# per pass took 82.6 -> 64.5 ns per tet-step on 1 thread and 45.8 -> 35.4 on 2 (AMD EPYC, AVX2;
# `python benchmarks/bench_temporal_blocking.py [--threads 2]`); at 1M tets the gain was within
# the machine's noise. Even: a pass ends in the buffer it started from.
DEPTH = 4
# Below this many blocks the whole mesh (8k tets: 4 MB) stays in the last-level cache anyway and
# deep passes gained nothing (FusedStepper.advance with ``deep`` off / on, 1 thread: 8,232 tets
# 57 / 62 ns per tet-step, 30,000 tets 137 / 105).
DEEP_MIN_BLOCKS = 16
# A rank's fused sweep (FusedStepper._run_split) sweeps its blocks away from the halo in this many
# pieces and lets MPI progress the messages between them.
HALO_PIECES = 4


@nb.njit(inline="always", cache=True)
def block_views(src, dst, v, inv_m4, T, blk):
    """(3, 4, T) views of u_k, u_k+1 and v, the inverse-mass row of each slot (one shared row or
    four), and the tet range of block blk."""
    four = inv_m4.shape[0] == 4
    lo = blk * BLOCK
    S = src.shape[1] // 4
    return (src.reshape((3, 4, S)), dst.reshape((3, 4, S)), v.reshape((3, 4, S)), 1 if four else 0,
            2 if four else 0, 3 if four else 0, lo, min(T, lo + BLOCK))


@nb.njit(cache=True)
def deep_fits(n_tets, m, d, threads):
    """Whether passes of depth d pay and fit: the mesh is at least ``DEEP_MIN_BLOCKS`` blocks
    and each thread's range is larger than its seams."""
    n_blocks = (n_tets + BLOCK - 1) // BLOCK
    return m > 0 and n_blocks >= DEEP_MIN_BLOCKS and n_blocks >= 2 * threads * d * m


@nb.njit(cache=True)
def loads_off(amps, k, d):
    """No load acts from sweep k to sweep k + d (the amplitudes at their force times and the next)."""
    for j in range(amps.shape[0]):
        for q in range(k, k + d + 1):
            if amps[j, q] != 0.0:
                return False
    return True


@nb.njit(cache=True)
def load_correction(u_next, v, inv_m, nodes, unit, amp, h, dt):
    """Sparse correction of the loaded nodes after a sweep that left the loads out: the load
    amp * unit enters both half kicks (2 h / m each) and so the drift."""
    for j in range(nodes.shape[0]):
        n = nodes[j]
        s = 2.0 * h * inv_m[n] * amp
        for c in range(3):
            dv = s * unit[c, j]
            v[c, n] += dv
            u_next[c, n] += dt * dv


@nb.njit(cache=True)
def _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum):
    """After sweep k: the loads' correction of their nodes, and their work (see ``run_onepass`` in
    ``fused_sweep.py``)."""
    for j in range(load_ptr.shape[0] - 1):
        nodes = load_nodes[load_ptr[j]:load_ptr[j + 1]]
        unit = load_unit[:, load_ptr[j]:load_ptr[j + 1]]
        a = amps[j, k]
        if a != 0.0:
            load_correction(dst, v, inv_m, nodes, unit, a, h, dt)
        a_mid = 0.5 * (a + amps[j, k + 1])
        work[j] += a_mid * dt * load_power(v, nodes, unit)
        asum[j] += dt * a_mid


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_continuum(n, ua, ub, v, indptr, indices, vals, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work,
                  asum):
    """``run_onepass`` for the small-strain continuum (assembled 3x3-block stiffness, shared nodes)."""
    for k in range(n):
        if k % 2 == 0:
            bsr_sweep(indptr, indices, vals, ua, ub, v, inv_m, h, dt)
            dst = ub
        else:
            bsr_sweep(indptr, indices, vals, ub, ua, v, inv_m, h, dt)
            dst = ua
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
    return n % 2


def slot_stride(T: int) -> int:
    """Row length S >= T of the fused step's node arrays, laid out (3, 4, S): node a*S + t.

    In a (3, 4T) array the 12 slot rows (component c, local node a) start k*T doubles apart
    (k = 4c + a), and a block walks them in step, with those of u_k+1 and v: 36 streams. When
    the rows' starts fall on the same cache sets (8T bytes a multiple of 4 KB: T a multiple of
    512; less so of 256 or 128) the streams evict each other from L1 and L2: on its own rows the
    98,304-tet bar took 114.8 / 59.8 ns per tet-step on 1 / 2 threads, on padded rows 75.3 / 48.0,
    and the 99,900-tet bar 77.2 / 43.3 (one run of `python benchmarks/bench_step.py`, AMD EPYC).
    S spreads the row starts over distinct sets (at most two per 64-byte line of a 4 KB page);
    the nodes t = T..S-1 of each row are never read."""
    S = T
    while _rows_crowd(S):
        S += 8
    return S


def _rows_crowd(S: int) -> bool:
    lines: dict[int, int] = {}
    for k in range(12):
        line = (k * S % 512) // 8  # 4 KB = 512 doubles = 64 lines
        lines[line] = lines.get(line, 0) + 1
    return max(lines.values()) > 2


@nb.njit(cache=True)
def widen(buf, T, S):
    """(3, 4T) rows -> (3, 4S) rows in place (buf: at least 12 S doubles); backwards, last row first."""
    for k in range(11, 0, -1):
        for i in range(T - 1, -1, -1):
            buf[k * S + i] = buf[k * T + i]


@nb.njit(cache=True)
def narrow(buf, T, S):
    """The inverse of ``widen``: (3, 4S) rows -> (3, 4T) rows in place, first row first."""
    for k in range(1, 12):
        for i in range(T):
            buf[k * T + i] = buf[k * S + i]


def partner_reach_blocks(pfix: np.ndarray) -> int:
    """m: every tet's partners lie within m blocks of ``BLOCK`` tets of it (tet t's partner nodes
    are a*T + t'; the reach is max |t' - t|, rounded up to blocks)."""
    T = pfix.shape[1]
    if T == 0:
        return 0
    reach = 0
    for row in pfix:  # 12 rows: no (12, T) int64 temporary at 1M tets
        reach = max(reach, int(np.abs(row.astype(np.int64) % T - np.arange(T)).max()))
    return -(-reach // BLOCK) if reach else 1


class FusedStepper:
    """The fused step of a qualifying system (see ``qualifies``): a particle system, or the
    small-strain continuum (``kernels.continuum.bsr_sweep``: the same leapfrog on shared nodes).

    ``deep``: whether stretches without loads may go ``DEPTH`` steps per pass (``sweep_deep``).
    ``pad``: whether the sweeps may lay u, v out with a padded row length (``slot_stride``) where
    the mesh's own rows would crowd the cache sets; the arrays need room for it (``zeros``)."""

    deep = True
    pad = True
    #: a rank of a distributed run sets this (``gdem_fracture.parallel.driver.FusedHalo``): its
    #: sweeps go one at a time, the blocks the neighbours read first, then the rest while the
    #: halo travels (``_run_split``)
    halo = None

    def __init__(self, system, inv_m: np.ndarray):
        self.system = system
        self.inv_m = inv_m
        self._spare = None
        if system.kind == "continuum":  # small strain on the assembled stiffness
            return
        T = system.n_tets
        m4 = inv_m.reshape(4, T)
        # one value per tet (its four nodes have the same lumped mass) unless mass scaling
        # made the slots differ
        self.inv_m4 = np.ascontiguousarray(m4[:1] if np.all(m4 == m4[0]) else m4)
        self.kernels = law_kernels(system.law)  # the sweeps, with the law's traction inlined
        self.params = system._params  # the law's scalar parameters (a per-bond field never fuses)
        self.reach = partner_reach_blocks(system._pfix)
        self.stride = S = slot_stride(T)
        if S != T:  # the partner nodes and the nodal masses in the padded numbering
            p = system._pfix
            self._pfix_wide = (p + (p // T) * (S - T)).astype(p.dtype)
            self._inv_m_wide = np.zeros(4 * S)
            self._inv_m_wide.reshape(4, S)[:, :T] = m4

    def zeros(self) -> np.ndarray:
        """A (3, n_nodes) array of zeros with room behind it for the padded layout (``pad``)."""
        n = self.system.n_nodes
        if self.system.kind == "continuum" or self.stride == self.system.n_tets:
            return np.zeros((3, n))
        return np.zeros(12 * self.stride)[:3 * n].reshape(3, n)

    def _wide(self, a: np.ndarray):
        """The padded-layout buffer behind a (3, 4T) array made by ``zeros``, or None."""
        base = a.base
        need = 12 * self.stride
        if (isinstance(base, np.ndarray) and base.ndim == 1 and base.size >= need and base.dtype == a.dtype
                and a.flags.c_contiguous and base.ctypes.data == a.ctypes.data):
            return base[:need]
        return None

    def advance(self, n: int, u: np.ndarray, v: np.ndarray, h: float, dt: float, tractions, amps, spare=None):
        """n sweeps from u = u_1 and v = v_{1/2} (both in place: u ends as u_{n+1}, v as v_{n+1/2}).

        ``amps`` (n_loads, n + 1): each traction's value at the sweeps' force times and one more.
        ``spare``: a (3, 4T) array the sweeps may overwrite (the second u buffer; the integrator
        lends its force array, which the step recomputes afterwards); one is made if not given.
        When u, v and spare come from ``zeros`` and the mesh's rows crowd the cache sets, the
        sweeps run on padded rows made in place (``slot_stride``), undone before returning.
        Returns (work (n_loads,), sum of dt x mid-step amplitude (n_loads,))."""
        sy = self.system
        nl = len(tractions)
        if nl:
            nodes = np.concatenate([np.asarray(tr.nodes, dtype=np.int64) for tr in tractions])
            unit = np.ascontiguousarray(np.concatenate([tr.unit_force for tr in tractions], axis=1))
        else:
            nodes, unit = np.zeros(0, dtype=np.int64), np.zeros((3, 0))
        ptr = np.concatenate([[0], np.cumsum([len(tr.nodes) for tr in tractions])]).astype(np.int64)
        work, asum = np.zeros(nl), np.zeros(nl)
        amps = np.ascontiguousarray(np.asarray(amps, dtype=np.float64).reshape(nl, n + 1))
        if spare is None:
            if self._spare is None:
                self._spare = self.zeros()
            spare = self._spare
        if sy.kind == "continuum":
            where = run_continuum(n, u, spare, v, *sy._bsr, self.inv_m, h, dt, nodes, unit, ptr, amps, work, asum)
        else:
            T, S = sy.n_tets, self.stride
            wide = [self._wide(a) for a in (u, v, spare)] if self.pad and S != T else [None]
            if any(w is None for w in wide):  # the mesh's own layout
                where = self._run(n, u, spare, v, sy._pfix, self.inv_m, h, dt, nodes, unit, ptr, amps, work, asum)
            else:
                where = self._run_padded(n, *wide, h, dt, nodes, unit, ptr, amps, work, asum)
        if where == 1:
            u[...] = spare
        return work, asum

    def _run_padded(self, n, wu, wv, ws, h, dt, nodes, unit, ptr, amps, work, asum) -> int:
        """``_run`` on padded rows, made in place in the buffers behind u, v and spare (``_wide``)
        and undone afterwards; returns 0: u holds the result."""
        T, S = self.system.n_tets, self.stride
        widen(wu, T, S)
        widen(wv, T, S)
        shape = (3, 4 * S)
        try:
            where = self._run(n, wu.reshape(shape), ws.reshape(shape), wv.reshape(shape), self._pfix_wide,
                              self._inv_m_wide, h, dt, nodes + (nodes // T) * (S - T), unit, ptr, amps, work, asum)
            if where == 1:
                wu[...] = ws
        finally:  # the arrays leave in the mesh's own layout whatever happens
            narrow(wu, T, S)
            narrow(wv, T, S)
        return 0

    def _run(self, n, u, spare, v, pfix, inv_m, h, dt, nodes, unit, ptr, amps, work, asum) -> int:
        sy = self.system
        g = sy.geometry
        staged = sy.n_tets > ONEPASS_MAX_TETS
        if self.halo is not None:
            return self._run_split(n, u, spare, v, pfix, inv_m, h, dt, nodes, unit, ptr, amps, work, asum, staged)
        args = (n, u, spare, v, g.grad, g.volume, pfix, self.inv_m4, inv_m, sy.lam, sy.mu,
                sy.corotational, self.params, h, dt, nodes, unit, ptr, amps, work, asum)
        threads = nb.get_num_threads()
        k = self.kernels
        if self.deep and deep_fits(sy.n_tets, self.reach, DEPTH, threads):
            return k.run_deep(*args, self.reach, threads, staged)
        return (k.run_staged if staged else k.run_onepass)(*args)


    def _run_split(self, n, u, spare, v, pfix, inv_m, h, dt, nodes, unit, ptr, amps, work, asum, staged) -> int:
        """``_run`` on a rank: before the first sweep the ghosts of u_1 arrive; then each sweep
        runs the blocks with nodes a neighbour holds (and the loaded nodes) first, corrects the
        loads, posts the sends of those nodes and the receives of the ghosts, sweeps the other
        blocks and waits. The steps are the single sweeps' (no deep passes: every step needs
        the halo), so each own node's u and v are bitwise those of one process."""
        sy, halo = self.system, self.halo
        g = sy.geometry
        S = u.shape[1] // 4  # the row length of this layout (padded or the mesh's own)
        first, rest = halo.blocks(nodes % S)
        # the other blocks in a few pieces, the messages' progress polled between them (MPI moves a
        # message too large to be sent eagerly only inside MPI calls)
        pieces = [c for c in np.array_split(rest, min(HALO_PIECES, max(1, rest.size))) if c.size]
        sweep_blocks = self.kernels.sweep_blocks
        tail = (g.grad, g.volume, pfix, self.inv_m4, sy.lam, sy.mu, sy.corotational, self.params, h, dt)
        halo.start(u, S)
        halo.finish(u, S)
        for k in range(n):
            src, dst = (u, spare) if k % 2 == 0 else (spare, u)
            sweep_blocks(src, dst, v, *tail, first, staged)
            _after_sweep(k, dst, v, inv_m, h, dt, nodes, unit, ptr, amps, work, asum)
            halo.start(dst, S)
            for c in pieces:
                sweep_blocks(src, dst, v, *tail, c, staged)
                halo.progress()
            halo.finish(dst, S)
        return n % 2


def law_kernels(law):
    """The fused sweeps of ``law`` (``sweep``, ``sweep_onepass``, ``sweep_staged``, ``sweep_deep``,
    ``run_onepass``, ``run_staged``, ``run_deep`` and the block functions): the module
    ``codegen.fused_kernel_module`` instantiates for it, see the module docstring."""
    from gdem_fracture.kernels.codegen import fused_kernel_module

    return fused_kernel_module(law)


def qualifies(system, velocities, damping: float) -> bool:
    """Whether the fused step applies: every stage of the scene's step (``gdem_fracture.stages``)
    is one the sweep implements -- no prescribed velocities, no damping, and either particles
    whose bonds each tet can evaluate on its own side (a frame-free law without history, scalar
    parameters: ``codegen.per_tet_obstacles``; no failure, no contact) or the small-strain
    continuum (assembled stiffness)."""
    from gdem_fracture.stages import fusable, step_stages

    if getattr(system, "kind", None) not in ("continuum", "particles"):
        return False
    return fusable(step_stages(system, (), velocities, damping))
