"""The fused sweeps' control, instantiated per law: not imported on its own.

``codegen.fused_kernel_module(law)`` writes one module per law: the law's header (``law``, its
traction, inlined), the block kernels ``slot_codegen.FusedGen`` generates for it
(``block_onepass``, ``block_element``, ``block_bonds``, ``block_update``) and then the text of this
file, so that these functions call that law's kernels (numba compiles each module's functions
against its own globals, and caches them beside the module). Everything that does not depend on
the law stays in ``kernels.fused``. ``params``: the law's scalar parameters (float64 array).
"""
import numba as nb
import numpy as np

from gdem_fracture.kernels.fused import BLOCK, DEPTH, ONEPASS_MAX_TETS, _after_sweep, block_views, loads_off


@nb.njit(cache=True)
def block_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, blk):
    """``block_onepass`` in three loops: tet forces into a scratch f that stays in cache, bond
    forces added, the update (the same float operations: bitwise the same result)."""
    U, W, V, r1, r2, r3, lo, hi = block_views(src, dst, v, inv_m4, volume.shape[0], blk)
    F = np.empty((12, BLOCK + 16))  # rows staggered by 128 bytes (no 4K aliasing)
    block_element(U, F, 0, grad, volume, lam, mu, corotational, lo, hi)  # noqa: F821 (generated)
    block_bonds(src, U, F, 0, grad, volume, pfix, params, lo, hi)  # noqa: F821
    block_update(U, V, W, F, 0, inv_m4, r1, r2, r3, h, dt, lo, hi)  # noqa: F821


@nb.njit(parallel=True, cache=True, error_model="numpy")
def sweep_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt):
    """``sweep`` as one loop per block (tets, bonds and update together): the fastest form while
    the mesh's arrays are (mostly) in cache."""
    n_blocks = (volume.shape[0] + BLOCK - 1) // BLOCK
    for blk in nb.prange(n_blocks):
        block_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt,  # noqa: F821
                      blk)


@nb.njit(parallel=True, cache=True, error_model="numpy")
def sweep_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt):
    """``sweep`` for large meshes: each block runs in three stages -- tet forces into a per-block
    scratch f, bond forces added to it, the update -- rather than as one loop: one loop with all
    ~60 arrays streaming at once overwhelmed the hardware prefetchers (at 1M tets it ran at well
    under half the bandwidth). The later stages re-read the block's u and geometry from cache."""
    n_blocks = (volume.shape[0] + BLOCK - 1) // BLOCK
    for blk in nb.prange(n_blocks):
        block_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, blk)


@nb.njit(cache=True)
def _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, i, blk, staged):
    """Step k + i of block blk in a pass that starts from ua: even i reads ua, odd i reads ub."""
    src, dst = (ua, ub) if i % 2 == 0 else (ub, ua)
    if staged:
        block_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, blk)
    else:
        block_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt,  # noqa: F821
                      blk)


@nb.njit(parallel=True, cache=True)
def sweep_deep(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, m, d, nchunks,
               staged):
    """d (even) steps in one pass over memory, from ua (u_k) back into ua (u_k+d): see ``fused.DEPTH``.

    Level i (step k + i) of block j may run once level i - 1 has run on blocks up to j + m
    (every partner lies within m blocks, see ``FusedStepper``): then both what it reads (u_k+i
    of blocks j - m .. j + m) and what it overwrites (u_k+i-1 of block j, which level i - 1 of
    blocks j - m .. j + m read) are settled. So level i lags i*m blocks behind level 0 and the
    blocks in between are still in cache when the later levels reach them. Each of ``nchunks``
    threads runs the pipeline over its own contiguous range of blocks, leaving out the blocks
    within i*m of a boundary with another range at level i; after the barrier those are done
    level by level. Each block's steps are the float operations of single sweeps: the result is
    bitwise theirs, on any number of threads."""
    T = volume.shape[0]
    N = (T + BLOCK - 1) // BLOCK
    for c in nb.prange(nchunks):
        b0 = c * N // nchunks
        b1 = (c + 1) * N // nchunks
        for j in range(b0, b1 + (d - 1) * m):
            for i in range(d):
                jj = j - i * m
                lo = b0 + (i * m if c > 0 else 0)
                hi = b1 - (i * m if c < nchunks - 1 else 0)
                if jj >= lo and jj < hi:
                    _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, i, jj,
                           staged)
    for i in range(1, d):  # the seams between ranges, level by level
        n_seam = 2 * i * m
        for q in nb.prange((nchunks - 1) * n_seam):
            s = q // n_seam
            jj = (s + 1) * N // nchunks - i * m + q % n_seam
            _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, i, jj, staged)


@nb.njit(parallel=True, cache=True, error_model="numpy")
def sweep_blocks(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, blocks, staged):
    """``sweep`` on the listed blocks only, in the run's form (``staged``): a rank of a
    distributed run sweeps the blocks its neighbours read first, sends them, and sweeps the
    others while the messages travel (``FusedStepper`` with a ``halo``). Each block's float
    operations are those of ``sweep``: bitwise the same result."""
    for q in nb.prange(blocks.shape[0]):
        _level(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, 0, blocks[q], staged)


@nb.njit(cache=True)
def sweep(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt):
    """One fused step (see ``kernels.fused``) for all tets; u, u_next, v: (3, 4T), node a*T + t;
    pfix (12, T) partner nodes in each face's FACE_NODES order (a face without a bond: its own
    nodes); inv_m4 (4, T) inverse nodal mass per slot, or (1, T) when the four slots share it.

    Two forms with the same float operations (bitwise the same result): one loop per block while
    the mesh is small, three stages per block above ``ONEPASS_MAX_TETS`` tets."""
    if volume.shape[0] <= ONEPASS_MAX_TETS:
        sweep_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt)
    else:
        sweep_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt)


@nb.njit(inline="always", cache=True)
def _run(form, n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h, dt,
         load_nodes, load_unit, load_ptr, amps, work, asum):
    """n sweeps of the given form (``sweep_onepass`` or ``sweep_staged``), the loads after each."""
    for k in range(n):
        src, dst = (ua, ub) if k % 2 == 0 else (ub, ua)
        form(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt)
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
    return n % 2


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_onepass(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h, dt,
                load_nodes, load_unit, load_ptr, amps, work, asum):
    """n fused steps from ua (u_1) and v (v_{1/2}); returns 0 when u_{n+1} ends in ua, 1 when in ub.

    Loads j = 0..nl-1 are load_nodes[load_ptr[j]:load_ptr[j+1]] with unit forces load_unit (3, m);
    amps (nl, n + 1): their values at each sweep's force times and the next. Adds each load's work
    (trapezoidal rule, unit load power x amplitude) to work[j] and dt x amplitude to asum[j].
    (``run_onepass``, ``run_staged`` and ``run_deep`` differ in the sweep's form: separate functions,
    so that a process compiles only the form its mesh needs.)"""
    return _run(sweep_onepass, n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h,
                dt, load_nodes, load_unit, load_ptr, amps, work, asum)


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_staged(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h, dt,
               load_nodes, load_unit, load_ptr, amps, work, asum):
    """``run_onepass`` with the large-mesh form of the sweep."""
    return _run(sweep_staged, n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h,
                dt, load_nodes, load_unit, load_ptr, amps, work, asum)


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_deep(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, params, h, dt,
             load_nodes, load_unit, load_ptr, amps, work, asum, m, threads, staged):
    """``run_onepass`` (``staged``: ``run_staged``) for meshes where ``fused.deep_fits``: while no
    load acts, ``DEPTH`` steps at a time go in one pass (``sweep_deep``, its blocks in the run's
    form; m: the partner reach in blocks; threads: numba's thread count, as set for this run),
    bitwise the same as single sweeps."""
    k = 0
    while k < n:
        src, dst = (ua, ub) if k % 2 == 0 else (ub, ua)
        if k + DEPTH <= n and loads_off(amps, k, DEPTH):
            sweep_deep(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt, m, DEPTH,
                       threads, staged)
            k += DEPTH  # no load: its correction and its work over these steps are zero
            continue
        if staged:
            sweep_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt)
        else:
            sweep_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, params, h, dt)
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
        k += 1
    return n % 2
