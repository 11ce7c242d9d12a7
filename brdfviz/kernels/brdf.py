"""numba kernels of every analytic BRDF model, each held equal to its numpy reference (``_f_numpy``).

One kernel serves all models, in the shape of the ``BRDF._numba`` interface of
``brdfviz.brdf.base``: :func:`evaluate` ``(wi, wo, cosine, out, model, choice, form, colours,
scalars)`` fills the (N, C) array ``out`` with f_r (``cosine`` false) or f_r cos θi (true) for
C-contiguous (N, 3) directions, computing in their dtype, and returns the number of non-finite
input components (the caller raises on a non-zero count). What a model passes:

=============  ===========================  ============  ===================  ===============
model          colours (rows of C values)   scalars       choice               form
=============  ===========================  ============  ===================  ===============
LAMBERT        ρ_d/π                        (unused)      -                    -
PHONG          k_d or ρ_d/π, k_s or ρ_s     N, exponent   MIRROR | HALF        LECTURE |
                                                                               NORMALIZED
COOK_TORRANCE  f0, η, k, ρ_d/π              αx, αy        GGX | BECKMANN       NONE | SCHLICK |
                                                                               DIELECTRIC |
                                                                               CONDUCTOR
OREN_NAYAR     ρ/π                          A, B          -                    -
WARD           ρ_d/π, ρ_s                   αx, αy        -                    -
PRINCIPLED     (1 - m) C/π, C_spec0,        αx, αy, s,    -                    -
               (1 - m) sheen C_sheen        r, 0.25 cc,
                                            α_c²
=============  ===========================  ============  ===================  ===============

(``scalars`` is a tuple: two numbers, or six for PRINCIPLED: αx, αy, subsurface, roughness,
0.25 clearcoat and the clearcoat's α²; m is metallic.)

Rows are cut into blocks of ``BLOCK``. In a block, one loop over rows repeats the numpy
reference's arithmetic in its order (so both agree to rounding) without branches, which LLVM
vectorizes; a second loop counts non-finite inputs while they are in cache. Constants are made
with the dtype's type ``T`` (a bare 2.0 would turn float32 work into float64).

The kernel is a closure compiled per variant, the first time it is used: a serial function
of a range of blocks, run by :func:`in_bands` in bands of blocks on numba's current thread count
(which :func:`brdfviz.kernels.cores.launched` sets from :func:`launch_choice`: below
``PARALLEL_ROWS`` rows the calling thread alone, in one call). It is compiled without
reference counting (``_nrt=False``; it allocates nothing) and with its array arguments marked
``noalias`` (:class:`NoAliasCompiler`). It was a ``prange`` loop, whose serial form had run
1.4-4.9x slower on one thread: the inlined row functions take arrays and call numba functions,
numba's reference counting put an incref / decref pair of those arrays around each call, in
the row loop, and its pass that prunes such pairs runs after LLVM's vectorizer, which
therefore left the loop scalar (a gufunc of a ``prange`` loop has no such pairs). Without them
the serial variant runs as fast as the ``prange`` one and compiles in 0.6-0.7x its time (10^6
pairs on two threads: float64 Phong 6.5 ms both, GGX 5.4 ms both, float32 GGX-Schlick 2.6 ms
both, float32 principled 4.2 against 8.1 ms; the values bit for bit the same). It stayed a
``prange`` loop for a while, since in bands on threads of ours, calls 50 ms apart
(``benchmarks/bench_busy.py``) ran two threads at 0.95-1.0x the one-thread rate: the scheduler
had woken the second thread on the first's core, and the two shared it. With the threads bound
to a CPU each (:func:`_band_threads`), in turns with ``prange`` in two runs each, quiet:
1.49-1.50x against 1.51-1.61x; every thread forced, with a busy loop on one core: 1.41-1.62x
against 0.99x. Compiling all the demo needs (``benchmarks/bench_startup.py --quick --only
compile``) then took 34 s against 59 s, each BRDF variant 1.3-1.4 s against 3.2-4.1 s
(issue #13).
Every variant computes C = 3 channels, a constant that lets LLVM unroll the channel loop;
other channel counts (spectral bands, one grey channel) run the same variant three channels
at a time (:func:`in_threes`), where a variant of its own per model for any C had cost 4-27 s
of compiling each, mostly in the tests (issue #13). Also compiled per variant: per model, and
for Cook-Torrance per distribution and Fresnel term. They are closure constants, so numba's branch pruning removes the code of every other model
and option. Options at run time were measured and cost throughput (issue #13): Cook-Torrance
with distribution, Fresnel term and C at run time fell from 1.1e8 to 1.1-1.8e7 GGX-Schlick
float32 pairs/s on one thread (a branch in the row loop, around out-of-line calls, keeps LLVM
from vectorizing it); a runtime C alone turned Ward's channel loop into a vector loop over
three lanes (``--asm`` of ``benchmarks/bench_eval.py``) and Lambert's ran at a third of its
rate. The Phong family's lobe and form are run-time arguments (``lobe``, ``form`` of the
kernel): ``phong_row`` computes both lobes and selects one, and writes both forms as one
expression whose per-row factors it selects, so the loop stays one loop; one variant per
dtype serves the four models and compiles in 3-4 s, where four variants took 10-17 s for
each dtype, for 0.65-0.75x their throughput on one thread (float32 Phong 5.1e7 against 7.9e7
pairs/s, float64 2.9-4.2e7 against 4.3-5.4e7, load 2.5; issue #13). A row loop of its own per
option (4 inlined copies) kept the throughput and compiled in 10-12 s. That loop was in fact
scalar (no packed arithmetic in its ``--asm`` report) for two reasons: libm's pow, which LLVM
cannot vectorize (``clamped_pow`` now computes x^p without it, :func:`pow01`), and a choice
between the two forms' values in the channel loop, on which LLVM unswitched it. Vectorized,
it runs 1.8-3.3x as fast as before, the two in turns in one process (10^6 pairs on one
thread: float64 4.2-7.5e7, float32 6.5-9.7e7 pairs/s; load 1.7-2.2; issue #13).
Cook-Torrance without a Fresnel term runs the Schlick variant with f0 = 1
(``CookTorrance._kernel``): 1 + 0 (1 - c)^5 is exactly 1.
Only the row functions (``*_row``, which other kernels inline too, and ``phong_row``'s two
halves, :func:`phong_cosine` and :func:`phong_put`, which the raster's fused kernel calls
apart) and, within ``phong_row``, :func:`clamped_pow` and :func:`pow01` are inlined by numba
(``inline="always"``; LLVM's inliner left pow01, once its two halves were inlined into it,
as a call, which kept the row loop scalar): every other helper they call (the half vector,
D, G1, the Fresnel terms, the masked cosine, the row loads and stores, the halves of pow01)
is an ordinary ``@jit`` function, compiled
once per dtype and shared by every variant, and LLVM inlines it into each variant's row loop,
which it vectorizes as before. numba's inline="always" copies and retypes a body at every call
site, and its parallel passes then walk (and deep-copy) the grown loop body: with the helpers
inlined by numba, the 22 variants of the demo's models and options in both dtypes compiled in
63.7 s, with only the rows inlined in 38.5 s (0.60x; load 1.3-1.7), the values bit for bit the
same and the throughput unchanged (0.97-1.2x on one thread, old and new in turns in one
process; issue #13). The row functions themselves as ordinary functions are not inlined by
LLVM: their variants ran at 0.23-0.3x. The conductor term was out of line in complex arithmetic
(Smith's division and a complex square root) once, and its variant ran unvectorized at 4e6
pairs/s; its real-arithmetic form (``fresnel_conductor``: two square roots, no branch)
vectorizes: float32 GGX conductor 1.0e8 pairs/s on one thread (issue #13).

In float32, GGX with Schlick's term (the issue's throughput row against Mitsuba) runs
:func:`ggx_schlick_row_float32`, the same f_r in 3 divisions and 3 square roots per pair
instead of 11 and 5, as a variant of its own (a closure constant, as the model: an overload
on the dtype within one variant tripled the float64 variant's compile time); float64 and the
row functions that other kernels inline (``cook_torrance_row``) keep the paper's form, bit for
bit. Its float32 error against float64
is lower than the paper form's (8.4e-7 against 1.07e-6 on 10^6 upper-hemisphere pairs), and a
test holds it bit-equal to the same formula in numpy's float32.

All kernels live in this one module on purpose: numba's ``cache=True`` only notices changes
in the file of the cached function, so helpers imported from another module could leave stale
machine code behind; here a change to any helper recompiles every kernel. The one-line vector
helpers are therefore scalar twins of those of :mod:`brdfviz.geometry`.
"""

import itertools
import math
import os
import threading
from functools import partial

import numpy as np
from llvmlite import ir
from numba import get_num_threads, njit, types
from numba.core.compiler import Compiler
from numba.extending import intrinsic

from .cores import CHUNK, PARALLEL_ROWS, launch_choice, launched  # noqa: F401 (callers use these)

jit = partial(njit, cache=True, nogil=True, error_model="numpy")  # IEEE x/0 (inf, nan) instead of raising


class NoAliasCompiler(Compiler):
    """numba's compiler, telling LLVM that no two array arguments of the function overlap
    (numba's ``noalias`` flag, which its ``prange`` gufuncs get), for serial kernels whose
    callers hand them distinct arrays: the BRDF kernels here and the raster's per-fragment
    passes, where without it LLVM kept loads in the loops and ran some loops scalar (the fused
    kernel 1.4x slower, measured; issue #13). Those live in another module too: a change here
    needs their cache cleared."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags.noalias = True        # a fresh Flags per compilation (numba's dispatcher)
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


BLOCK = 1024             # rows per task: their inputs stay in L1 for the finiteness pass
# Unsigned row arithmetic for the flat (3N,) views: components per row, offsets of y and z.
ROW, DY, DZ = np.uint64(3), np.uint64(1), np.uint64(2)
LAMBERT, PHONG, COOK_TORRANCE, OREN_NAYAR, WARD, PRINCIPLED = range(6)   # the models
MIRROR, HALF = 0, 1          # PHONG choice: the lobe's x, R·wo (Phong) or h·n (Blinn)
LECTURE, NORMALIZED = 0, 1   # PHONG form: brdf.phong's cosine form, or brdf.normalized's BRDF
GGX, BECKMANN = 0, 1                               # COOK_TORRANCE choice: microfacet.DISTRIBUTIONS
NONE, SCHLICK, DIELECTRIC, CONDUCTOR = 0, 1, 2, 3  # COOK_TORRANCE form: microfacet.FRESNELS
TWO_SQRT_PI = 2 * math.sqrt(math.pi)
CLEARCOAT_ROUGHNESS = 0.25   # PRINCIPLED: α of the clearcoat's Smith G (principled.CLEARCOAT_ROUGHNESS)
BANDS_PER_THREAD = 4         # bands per thread of in_bands: a thread on a busy core takes fewer


# ---- rows, directions and the horizon --------------------------------------------------

@jit
def load3(a, i):
    """Row i of a flat (3N,) view. Unsigned indices keep numba's negative-index wraparound out
    of the loop, so LLVM sees stride-3 accesses it can vectorize (signed ones become gathers)."""
    j = ROW * np.uint64(i)
    return a[j], a[j + DY], a[j + DZ]


@jit
def put(o, i, C, c, value):
    """Channel c of row i of the flat (C N,) output."""
    o[np.uint64(C) * np.uint64(i) + np.uint64(c)] = value


@jit
def count_non_finite(a, b, lo, hi):
    """Non-finite components in rows lo..hi of the flat a and b (x - x is 0 only for finite x)."""
    zero, bad = a.dtype.type(0), 0
    for j in range(ROW * np.uint64(lo), ROW * np.uint64(hi)):
        bad += (a[j] - a[j]) + (b[j] - b[j]) != zero
    return bad


@jit
def masked_cosine(iz, oz, cosine, T):
    """The factor every value is multiplied by: 0 unless both directions are above the
    horizon (geometry.both_above), else max(cos θi, 0) for f_cos and 1 for f (BRDF._numpy)."""
    w = max(iz, T(0)) if cosine else T(1)
    return w if (iz > T(0)) & (oz > T(0)) else T(0)


@jit
def half_vector(ix, iy, iz, ox, oy, oz, T):
    """geometry.half_vector: wi + wo divided by its largest component, then normalized; the
    normal where the sum is zero."""
    sx, sy, sz = ix + ox, iy + oy, iz + oz
    m = max(max(abs(sx), abs(sy)), abs(sz))
    ok = m > T(0)
    m = m if ok else T(1)
    sx, sy = (sx / m if ok else T(0)), (sy / m if ok else T(0))
    sz = sz / m if ok else T(1)
    r = math.sqrt(sx * sx + sy * sy + sz * sz)
    return sx / r, sy / r, sz / r


@jit
def sq(x):
    return x * x


# ---- the kernel: one driver for every model --------------------------------------------

def _compile(model, distribution, kind, fast):
    @jit(_nrt=False, pipeline_class=NoAliasCompiler)
    def kernel(lo, hi, wi, wo, cosine, out, colours, scalars, lobe, form):
        T = out.dtype.type
        tiny = T(np.finfo(out.dtype).tiny)
        s0, s1 = scalars[0], scalars[1]
        a, b, o, n = wi.reshape(-1), wo.reshape(-1), out.reshape(-1), len(wi)
        C = 3                   # a constant: LLVM unrolls the channel loop (module docstring)
        bad = 0
        for blk in range(lo, hi):
            lo_i, hi_i = blk * BLOCK, min(blk * BLOCK + BLOCK, n)
            for i in range(lo_i, hi_i):
                ix, iy, iz = load3(a, i)
                ox, oy, oz = load3(b, i)
                if model == LAMBERT:
                    lambert_row(o, i, C, iz, oz, cosine, colours, T)
                elif model == PHONG:
                    phong_row(o, i, C, lobe, form, ix, iy, iz, ox, oy, oz, cosine, colours,
                              s0, s1, tiny, T)
                elif model == COOK_TORRANCE and fast:
                    ggx_schlick_row_float32(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours,
                                            s0, s1, T)
                elif model == COOK_TORRANCE:
                    cook_torrance_row(o, i, C, distribution, kind, ix, iy, iz, ox, oy, oz,
                                      cosine, colours, s0, s1, tiny, T)
                elif model == OREN_NAYAR:
                    oren_nayar_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, s0, s1,
                                   tiny, T)
                elif model == WARD:
                    ward_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, s0, s1, tiny, T)
                else:
                    principled_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, scalars,
                                   tiny, T)
            bad += count_non_finite(a, b, lo_i, hi_i)
        return bad
    return kernel


def _launch(blocks, wi, wo, cosine, out, colours, scalars, lobe, form):
    """A variant's ``blocks`` (blocks lo..hi of :data:`BLOCK` rows) over every row, in bands on
    numba's current thread count (:func:`in_bands`): the count of non-finite inputs."""
    if out.shape[1] != 3 or colours.shape[1] != 3:
        raise ValueError("kernels.brdf: out and colours need 3 channels (see evaluate)")
    return in_bands(blocks, (len(wi) + BLOCK - 1) // BLOCK, wi, wo, cosine, out, colours,
                    scalars, lobe, form, threads=get_num_threads())


#: (model, distribution, Fresnel term, float32 GGX-Schlick) -> its compiled variant, made on
#: first use
KERNELS = {}


def _variant(model, choice, form, dtype):
    """The compiled kernel for these options: Cook-Torrance's distribution and Fresnel term
    are compile-time constants, and so is float32 GGX with Schlick's term (which runs
    :func:`ggx_schlick_row_float32`); the Phong family's lobe and form are run-time arguments
    (the kernel's ``lobe`` and ``form``, which the other models ignore)."""
    options = (choice, form) if model == COOK_TORRANCE else (0, 0)
    fast = (model, *options, dtype) == (COOK_TORRANCE, GGX, SCHLICK, np.float32)
    key = (model, *options, fast)
    if key not in KERNELS:
        KERNELS[key] = _compile(*key)
    return partial(_launch, KERNELS[key])


def in_threes(kernel, wi, wo, cosine, out, colours, scalars, lobe, form):
    """Run the three-channel ``kernel`` on any channel count C of ``out`` (N, C) and
    ``colours`` (K, C): channels 3j..3j+2 at a time into a scratch (N, 3) array (the last
    group padded with copies of its last colour), then copied into ``out``. Each channel's
    arithmetic depends only on its own colours, so the values are those of one kernel
    compiled for C channels, bit for bit; the per-row terms are computed ceil(C/3) times
    (issue #13: the generic-C variants were 6-12 compiled variants, 9-27 s each)."""
    C = out.shape[1]
    if C == 3:
        return kernel(wi, wo, cosine, out, colours, scalars, lobe, form)
    part = np.empty((len(wi), 3), out.dtype)
    bad = 0
    for c in range(0, C, 3):
        # a C-contiguous copy (fancy indexing gives Fortran order: another compiled variant)
        group = np.ascontiguousarray(colours[:, [min(c + j, C - 1) for j in range(3)]])
        bad = kernel(wi, wo, cosine, part, group, scalars, lobe, form)  # same count each time
        out[:, c:c + 3] = part[:, :C - c]
    return bad


def kernel_of(model, three=True, choice=0, form=0):
    """``kernel(wi, wo, cosine, out, colours, scalars)``: the compiled variant of ``model``
    with these options for ``out``'s dtype (the module docstring says which are compile-time
    constants), the others bound; for three channels (``three``), or any number through
    :func:`in_threes`. It runs on numba's current thread count (``numba.set_num_threads``):
    one variant serves every launch."""
    def kernel(wi, wo, cosine, out, colours, scalars):
        variant = _variant(model, choice, form, out.dtype)
        if three:
            return variant(wi, wo, cosine, out, colours, scalars, choice, form)
        return in_threes(variant, wi, wo, cosine, out, colours, scalars, choice, form)
    return kernel


def evaluate(wi, wo, cosine, out, model, choice, form, colours, scalars):
    """Fill ``out`` with the model's f_r or f_cos (see the module docstring); ``colours`` is a
    C-contiguous (K, C) array and ``scalars`` a tuple of numbers, all of the directions' dtype."""
    launch = launch_choice(len(wi))
    kernel = _variant(model, choice, form, out.dtype)
    with launched(launch):
        return in_threes(kernel, wi, wo, cosine, out, colours, scalars, choice, form)


def writable(a):
    """``a``, or a copy of it if it is read-only. numba compiles a variant per array type, and
    whether an array is writeable is part of its type: the kernels that take their per-call
    inputs through this get one signature whatever their callers pass (making every input a
    read-only view instead cost about 2 us per array and call here)."""
    return a if a.flags.writeable else a.copy()


#: (process id, executor) of the threads that run the bands of :func:`in_bands`
_BAND_THREADS = [None, None]
_BAND_LOCK = threading.Lock()


def _pin(cpus, taken):
    """Bind the calling thread (a thread of :func:`_band_threads`, as it starts) to the next
    CPU of ``cpus`` in turn (``taken``: a shared counter). Where the system cannot (no
    ``os.sched_setaffinity``, or a CPU no longer allowed), the thread stays free."""
    try:
        os.sched_setaffinity(0, {cpus[next(taken) % len(cpus)]})   # 0: this thread (Linux)
    except (AttributeError, OSError, ValueError):
        pass


def _band_threads(count):
    """An executor of at least ``count`` threads, kept from call to call (made again in a forked
    child, which has none of its parent's threads), each bound to one of the CPUs this process
    may use (:func:`_pin`). The calling thread waits while they run the bands, as under numba's
    workqueue layer, so that one of them can take its core at once.

    Bound, because a call after a pause otherwise often ran on one core: the scheduler woke the
    second thread on the first's CPU and left it there, the two sharing that core while the
    other idled (seen with ``sched_getcpu`` in every band: the bands of both threads on CPU 0,
    one thread's running while the other's waited). Bands of 8 ms of work on 2 threads, 50 ms
    apart, 40 calls, four runs each in turns: free threads 0.96-1.45x the one-thread rate,
    bound ones 1.71-1.79x (back to back both 1.82-1.94x); with a busy loop on one core, free
    0.90-0.98x, bound 1.06-1.30x, though the 90th percentile went from 1.07x to 1.4x the
    one-thread time (a band of the thread on the busy core waits for its time slice; numba's
    ``prange`` under the workqueue layer in the same probe: 0.88-0.98x and 0.58-0.77x; issue
    #13). A bound thread whose core another process holds takes fewer bands (each thread
    takes the next band when it is done with one). Whole 1024² raster frames 50 ms apart
    (``benchmarks/bench_pause.py``, point light, in turns with the free threads, two runs
    each), 2k / 20k triangles: quiet 9.3-11.1 / 11.8-13.9 ms against 12.2-13.9 / 17.7-18.3;
    with the busy loop 12.3-13.3 / 16.6-22.4 ms against 17.4-17.6 / 21.4-21.6.

    Measured before the binding, on 1024² raster frames 50 ms apart (a user who pauses; 2
    threads), 2k / 20k triangles: threads started per call and the caller taking bands too,
    17.7-18.2 / 21.5-21.7 ms (a started thread often ran late, on a core woken from idle, and
    the caller took every band); kept threads and the caller taking bands, 14.9-15.6 /
    14.1-16.7 ms; kept threads and the caller waiting, 12.2-14.7 / 13.9-17.5 ms (frames back to
    back: 9-10 / 11-12 ms in all three)."""
    from concurrent.futures import ThreadPoolExecutor   # (only where a call runs in bands)
    with _BAND_LOCK:                                     # two callers make one executor
        pid, pool = _BAND_THREADS
        if pid != os.getpid() or pool._max_workers < count:
            cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]
            pool = ThreadPoolExecutor(max(count, len(cpus)), thread_name_prefix="brdfviz-bands",
                                      initializer=_pin, initargs=(cpus, itertools.count()))
            _BAND_THREADS[:] = [os.getpid(), pool]
        return pool


def in_bands(kernel, n, *args, parallel_rows=PARALLEL_ROWS, threads=None, tasks=None):
    """``kernel(lo, hi, *args)`` (a serial ``nogil`` numba function returning a count, or
    None) over range(n), cut into ``tasks`` contiguous bands (default
    :data:`BANDS_PER_THREAD` per thread) on ``threads`` threads kept for it
    (:func:`_band_threads`), each taking the next band until none is left (so a thread slowed
    by a busy core takes fewer), while the calling thread waits. By default, the calling
    thread alone below ``parallel_rows`` rows, else as many threads as :func:`launch_choice`
    gives a call of that size. One thread
    runs the kernel once over all of range(n). The bands must write disjoint parts of the
    outputs. Returns the sum of the bands' counts (None for none); a band's exception is
    raised here. The table lookup and the sampling drivers run so: numba's parallel lowering
    of the same loops compiled 2-6x longer (issue #13). It is the floor-1 form of the raster's
    band runner (``raster.kernels.in_bands``), which could call it with ``threads`` given."""
    if threads is None:
        threads = 1 if n < parallel_rows else launch_choice(max(n, PARALLEL_ROWS))["threads"]
    threads = min(threads, n)
    if threads <= 1:
        return kernel(0, n, *args)
    tasks = min(n, tasks or BANDS_PER_THREAD * threads)
    bands = iter(range(tasks))          # next() on it is atomic: each band is taken once
    counts, errors = [], []

    def work():
        try:
            for b in bands:
                counts.append(kernel(b * n // tasks, (b + 1) * n // tasks, *args))
        except BaseException as error:  # re-raised on the calling thread
            errors.append(error)
    for h in [_band_threads(threads).submit(work) for _ in range(threads)]:
        h.result()
    if errors:
        raise errors[0]
    return None if None in counts else sum(counts)


# ---- Lambert: f_r = ρ_d/π (Lambert._f_numpy) -------------------------------------------

@jit(inline="always")
def lambert_row(o, i, C, iz, oz, cosine, colours, T):
    w = masked_cosine(iz, oz, cosine, T)
    for c in range(C):
        put(o, i, C, c, colours[0, c] * w)


# ---- the Phong family ------------------------------------------------------------------
# The lecture's Phong and Blinn(-Phong) models (:mod:`brdfviz.brdf.phong`) and their
# normalized versions (:mod:`brdfviz.brdf.normalized`): the lobe is max(0, min(x, 1))^n of
# x = R·wo (Phong) or h·n (Blinn), the result either the lecture's cosine form or a BRDF.

@jit(inline="always")
def clamped_pow(x, p, T):
    """base.clamped_pow: max(0, min(x, 1))^p, and 0 where that base is 0 (also for p = 0).

    Computed by :func:`pow01` in float64 and rounded once to ``T``: no call to libm's pow,
    which kept LLVM from vectorizing the Phong family's row loops (there is no vector pow in
    PyPI's llvmlite; issue #13). x = 1 gives 1 and p = 0 gives 1 (for x > 0) exactly; p = 1
    gives x exactly (selected: 2^(log2 x) alone is within the bound of :func:`pow01`, not
    exact). Otherwise within :data:`POW_ERROR` of x^p (float64; in float32 that plus the one
    rounding)."""
    x = min(max(x, T(0)), T(1))
    # x = 0 computes 1^p instead: the lanes of a vector loop run every row, and 0^p's
    # underflowing arithmetic would take the CPU's slow path for subnormal numbers
    y = T(pow01(np.float64(x) if x > T(0) else 1.0, np.float64(p)))
    y = x if p == T(1) else y
    return y if x > T(0) else T(0)


# ---- x^p = 2^(p log2 x) without libm, for the loops LLVM vectorizes ----------------------
# Bit casts (LLVM's bitcast between double and i64, a no-op on the register) split x into
# its exponent and mantissa and build 2^n; llvm.fma gives the exact error of a product
# (one vfmadd instruction on a CPU with FMA, as numba targets the host's; elsewhere LLVM
# calls libm's fma: the same numbers, but a scalar loop). All three are inlined into their
# callers' IR, so the loops that call them stay one vector loop.

@intrinsic
def bits_of(typingctx, x):
    """The bits of the float64 x as a uint64."""
    if x != types.float64:
        return None
    return types.uint64(types.float64), lambda ctx, b, sig, a: b.bitcast(a[0], ir.IntType(64))


@intrinsic
def float_of(typingctx, u):
    """The float64 whose bits are the uint64 u."""
    if u != types.uint64:
        return None
    return types.float64(types.uint64), lambda ctx, b, sig, a: b.bitcast(a[0], ir.DoubleType())


def _fma(ctx, b, sig, args):
    d = ir.DoubleType()
    return b.call(b.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d])),
                  args)


@intrinsic
def fma(typingctx, x, y, z):
    """x y + z rounded once (so fma(x, y, -x y) is the rounding error of the product x y)."""
    if not x == y == z == types.float64:
        return None
    return types.float64(types.float64, types.float64, types.float64), _fma


def _series():
    """Coefficients of :func:`log2_split` and :func:`exp2_split`, from ln 2 to 60 digits."""
    from decimal import Decimal, localcontext
    with localcontext() as ctx:
        ctx.prec = 60
        ln2 = Decimal(2).ln()
        inv = 1 / ln2
        inv_lo = float(inv - Decimal(float(inv)))
        exp2 = tuple(float(ln2 ** k / math.factorial(k)) for k in range(14))
    return (float(inv), inv_lo), exp2


#: 1/ln 2 as a double-double; the Taylor coefficients (ln 2)^k / k! of 2^f, k = 0..13 (the
#: first omitted term is below 6e-18 of 2^f on |f| <= 1/2); 2/(2j + 1), j = 1..10, of
#: 2 atanh s = 2s + s^3 sum_j 2 s^(2j-2)/(2j + 1) (the first omitted term is below 1e-18 of
#: ln z on |s| <= 3 - 2 sqrt 2)
(INV_LN2, INV_LN2_LO), EXP2 = _series()
ATANH = tuple(2.0 / (2 * j + 1) for j in range(1, 11))
MANTISSA, ONE_BITS = np.uint64((1 << 52) - 1), np.uint64(0x3FF0000000000000)
SQRT_HALF_BITS = np.uint64(0x3FE6A09E667F3BCD)             # the bits of sqrt(1/2)
EXPONENT_SHIFT = np.uint64(52)
#: 1.5 2^52: t + MAGIC rounds t to an integer n, held in the low bits of the sum
MAGIC, MAGIC_BITS = 6755399441055744.0, np.uint64(0x4338000000000000)
TWO_52, TWO_52_BITS = 4503599627370496.0, np.uint64(0x4330000000000000)
TWO_54 = 18014398509481984.0
SMALLEST_NORMAL = 2.2250738585072014e-308
#: the measured bound of :func:`pow01`: |x^p - pow01(x, p)| <= (a + b |p log2 x|) x^p
#: (+ 2^-1074, the last place, where x^p is subnormal); tests/test_kernels.py holds it
POW_ERROR = (4e-16, 1e-17)


@jit
def log2_split(x):
    """log2 x = hi + lo (a double-double) for float64 x in (0, inf) (Tang 1990's reduction
    without its table; Muller 2016). x = 2^k z with z in [sqrt(1/2), sqrt 2) (a
    subnormal x first scaled by 2^54); then ln z = 2 atanh s = 2s + s^3 Q(s^2) with
    s = (z - 1)/(z + 1), |s| <= 3 - 2 sqrt 2: 2s is carried as a double-double (s's rounding
    error by fma), the small s^3 Q (at most 1% of ln z) in double; times 1/ln 2 and plus k
    in double-double arithmetic (Dekker 1971's exact products and sums). The error of
    hi + lo is that of s^3 Q: a few 1e-18 of log2 x."""
    sub = x < SMALLEST_NORMAL
    x = x * TWO_54 if sub else x
    # adding 1 - sqrt(1/2) to the bits moves z's range [sqrt(1/2), sqrt 2) onto whole binades
    u = bits_of(x) + (ONE_BITS - SQRT_HALF_BITS)
    z = float_of((u & MANTISSA) + SQRT_HALF_BITS)
    # the biased exponent (< 2^11) as a float64, exactly, by its bits: k = e - 1023
    k = float_of((u >> EXPONENT_SHIFT) + TWO_52_BITS) - TWO_52 - 1023.0 - (54.0 if sub else 0.0)
    f = z - 1.0                                       # exact (Sterbenz)
    d = 2.0 + f
    d_lo = f - (d - 2.0)                              # d + d_lo = 2 + f exactly
    inv = 1.0 / d
    s = f * inv
    s_lo = (fma(-s, d, f) - s * d_lo) * inv           # s + s_lo = f / (2 + f)
    w = s * s
    q = ATANH[-1]
    for c in ATANH[-2::-1]:                           # Horner, a multiply-add a step
        q = fma(q, w, c)
    hi, lo = two_sum_fast(2.0 * s, 2.0 * s_lo + s * w * q)                   # ln z
    l_hi = hi * INV_LN2
    l_lo = fma(hi, INV_LN2, -l_hi) + (lo * INV_LN2 + hi * INV_LN2_LO)      # log2 z
    hi, lo = two_sum_fast(k, l_hi)                     # |k| >= 1 > |l_hi|, or k = 0
    return hi, lo + l_lo


@jit
def two_sum_fast(a, b):
    """(s, e) with s = fl(a + b), s + e = a + b exactly, for |a| >= |b| or a = 0 (Dekker
    1971)."""
    s = a + b
    return s, b - (s - a)


@jit
def exp2_split(hi, lo):
    """2^(hi + lo) for |lo| << |hi| (Cody & Waite 1980; Tang 1989): 0 for hi < -1076 (below
    half the smallest subnormal), hi clamped at 2000 (inf beyond 1024), n = round(hi) by
    :data:`MAGIC`, so f = (hi - n) + lo in [-1/2, 1/2] (hi - n exact), 2^f by its Taylor
    series, and 2^n applied as 2^n1 2^n2 with n1 = round(n/2): two factors that are normal
    numbers, so a subnormal result is rounded once and an overflow gives inf."""
    # where the result is 0, the lane computes 2^-1 and discards it: an underflowing product
    # would take the CPU's slow path for subnormal numbers (in every lane of a vector loop)
    zero = hi < -1076.0
    hi = -1.0 if zero else min(hi, 2000.0)
    lo = 0.0 if zero else min(max(lo, -1.0), 1.0)     # |lo| <= 1e-13 unless hi was clamped
    y = hi + MAGIC
    n = y - MAGIC
    f = (hi - n) + lo
    q = EXP2[-1]
    for c in EXP2[-2::-1]:
        q = fma(q, f, c)
    y1 = n * 0.5 + MAGIC
    y2 = (n - (y1 - MAGIC)) + MAGIC
    bias = MAGIC_BITS - np.uint64(1023)
    r = (q * float_of((bits_of(y1) - bias) << EXPONENT_SHIFT)
         * float_of((bits_of(y2) - bias) << EXPONENT_SHIFT))
    return 0.0 if zero else r


@jit(inline="always")
def pow01(x, p):
    """x^p = 2^(p log2 x) for float64 x in (0, 1] and p >= 0 (x in (0, inf) and any finite p
    work: 0 or inf where x^p under- or overflows float64), without a call (so the loops that
    use it vectorize). p log2 x is formed as a double-double (Dekker's exact product, by
    fma), so its error is that of :func:`log2_split` times p. Measured on 5e5 x in (0, 1]
    (every binade down to the subnormals, x near 1 and near sqrt(1/2), where log2's error
    peaks) for p in {0, 1e-3, 0.5, 1, 2, 40, 40.5, 1e3, 1e6}, random p and p spreading
    |p log2 x| over [0, 1100], against x^p in extended precision (numpy's long double) and
    np.power: within :data:`POW_ERROR`, whose worst case uses 0.65; 2.6e-16 relative at most
    for p <= 40.5 and 6.2e-15 at worst (|p log2 x| near 1000, the extreme of a normal result);
    a subnormal result is rounded once more.

    References: Cody, W. J. & Waite, W. (1980). Software Manual for the Elementary
    Functions. Prentice-Hall (the reduction of exp and log). Tang, P. T. P. (1989).
    Table-driven implementation of the exponential function in IEEE floating-point
    arithmetic. ACM TOMS 15(2), 144-157. Tang, P. T. P. (1990). Table-driven implementation
    of the logarithm function in IEEE floating-point arithmetic. ACM TOMS 16(4), 378-400.
    Muller, J.-M. (2016). Elementary Functions: Algorithms and Implementation, 3rd ed.
    Birkhäuser. Dekker, T. J. (1971). A floating-point technique for extending the available
    precision. Numer. Math. 18, 224-242."""
    hi, lo = log2_split(x)
    t = p * hi
    return exp2_split(t, fma(p, hi, -t) + p * lo)


@jit(inline="always")
def phong_row(o, i, C, lobe, form, ix, iy, iz, ox, oy, oz, cosine, colours, norm, exponent,
              tiny, T):
    """Lecture form (phong.Lecture): f_cos = (k_d max(cos θi, 0) + k_s lobe) masked, and
    f = f_cos / max(cos θi, tiny) (BRDF._numpy). Normalized (normalized.Normalized):
    f = (ρ_d/π + ρ_s N lobe) masked, times max(cos θi, 0) for f_cos. The lobe is
    N max(0, min(x, 1))^n of x = :func:`phong_cosine`; :func:`phong_put` the rest."""
    y = norm * clamped_pow(phong_cosine(lobe, ix, iy, iz, ox, oy, oz, T), exponent, T)
    phong_put(o, i, C, y, form, iz, oz, cosine, colours, tiny, T)


@jit(inline="always")
def phong_cosine(lobe, ix, iy, iz, ox, oy, oz, T):
    """x of the lobe: h·n (``HALF``, Blinn) or R·wo (``MIRROR``, Phong)."""
    # Both are computed and one selected: with lobe a constant (the raster's fused kernel)
    # LLVM drops the other; with it at run time (evaluate) the row loop stays one loop it
    # vectorizes
    half = half_vector(ix, iy, iz, ox, oy, oz, T)[2]         # cos_theta(half_vector(wi, wo))
    mirror = iz * oz - ix * ox - iy * oy                      # phong.reflect_dot
    return half if lobe == HALF else mirror


@jit(inline="always")
def phong_put(o, i, C, y, form, iz, oz, cosine, colours, tiny, T):
    """Row i of :func:`phong_row`'s output from its lobe y. It is 0 where either direction
    is at or below the horizon, whatever y (finite) is."""
    # both forms are one expression, (k_d a + k_s y) m / q, whose per-row factors are
    # selected: (cos θi, up, d) gives the lecture's (k_d cos θi + k_s y) up / d and (1, w, 1)
    # normalized's (k_d + k_s y) w, bit for bit (x 1 and / 1 are exact). A choice between the
    # two forms' values in the channel loop kept it scalar (LLVM unswitched the channel loop
    # on the loop-invariant form; issue #13)
    up = T(1) if (iz > T(0)) & (oz > T(0)) else T(0)
    cos_i, d = max(iz, T(0)), (T(1) if cosine else max(iz, tiny))
    w = masked_cosine(iz, oz, cosine, T)
    a, m, q = (cos_i, up, d) if form == LECTURE else (T(1), w, T(1))
    for c in range(C):
        put(o, i, C, c, (colours[0, c] * a + colours[1, c] * y) * m / q)


# ---- Cook-Torrance ---------------------------------------------------------------------
# f_r = F(cos θd) D(h) G1(wi) G1(wo) / (4 cos θi cos θo) + ρ_d/π, each factor written as in the
# numpy reference (``d_ggx``, ``d_beckmann``, ``g1_over_cos_*``, ``fresnel_*`` of
# :mod:`brdfviz.brdf.microfacet`), compiled per distribution and Fresnel term.

@jit
def projected_alpha(x, y, ax, ay):
    """microfacet._projected_alpha: sqrt(αx² wx² + αy² wy²) = α(φ) sin θ."""
    return math.sqrt(sq(ax * x) + sq(ay * y))


@jit
def g1_over_cos(distribution, x, y, c, ax, ay, tiny, T):
    """G1(w)/cos θ: g1_over_cos_ggx, or g1_over_cos_beckmann with the exact Λ."""
    s = projected_alpha(x, y, ax, ay)
    if distribution == BECKMANN:
        return g1_over_cos_beckmann(c, s, tiny, T)
    return T(2) / (c + math.sqrt(c * c + s * s))


@jit
def g1_over_cos_beckmann(c, s, tiny, T):
    """Beckmann's G1/cos θ of s = α(φ) sin θ (facets.g1_over_cos_beckmann)."""
    a = c / max(s, tiny)
    return T(1) / (c * (T(1) + math.erf(a)) / T(2) + s * math.exp(-a * a) / T(TWO_SQRT_PI))


@jit
def normal_distribution(distribution, hx, hy, hz, ax, ay, pa, T):
    """D(h), the density of microfacet normals: d_ggx (Cartesian form) or d_beckmann (slope
    form); pa = π αx αy."""
    if distribution == BECKMANN:
        return d_beckmann(hx, hy, hz, ax, ay, pa, T)
    q = sq(hx / ax) + sq(hy / ay) + hz * hz
    return T(1) / (pa * q * q)


@jit
def d_beckmann(hx, hy, hz, ax, ay, pa, T):
    """facets.d_beckmann in slope form."""
    tx, ty = hx / hz, hy / hz
    e = math.exp(-(sq(tx / ax) + sq(ty / ay)))
    t2 = tx * tx + ty * ty
    return (e * sq(T(1) + t2) if e > T(0) else T(0)) / pa


@jit
def fresnel_schlick(c, f0, T):
    """facets.fresnel_schlick: f0 + (1 - f0)(1 - c)^5."""
    m = T(1) - c
    m2 = m * m
    return f0 + (T(1) - f0) * (m2 * m2 * m)


@jit
def fresnel_dielectric(c, eta, T):
    """facets.fresnel_dielectric (Walter et al. 2007 eq. 22); 1 under total internal
    reflection."""
    g2 = eta * eta - T(1) + c * c
    g = math.sqrt(max(g2, T(0)))
    a = (g - c) / (g + c)
    b = (c * (g + c) - T(1)) / (c * (g - c) + T(1))
    return T(0.5) * a * a * (T(1) + b * b) if g2 > T(0) else T(1)


@jit
def fresnel_conductor(c, eta, k, T):
    """facets.fresnel_conductor in real arithmetic (Born & Wolf 1999, Sec. 14.4.1; pbrt-v3's
    FrConductor, Pharr et al. 2016, Sec. 8.2.1): with t = η² - k² - sin²θ and
    s = |n² - sin²θ| = sqrt(t² + 4η²k²), the root n cos θt = a + ib has a² = (s + t)/2 and
    b² = (s - t)/2, each taken in the form without cancellation, (2η²k²)/(s ∓ t), where t's
    sign cancels it. Then |r⊥|² = ((a - c)² + b²) / ((a + c)² + b²) and |r∥|² = |r⊥|²
    ((ac - sin²θ)² + c²b²) / ((ac + sin²θ)² + c²b²). No complex numbers and no branch: LLVM
    vectorizes it, where the complex form's calls kept the row loop scalar (issue #13); it
    agrees with the complex form to rounding (tests/test_kernels.py)."""
    sin2 = T(1) - c * c
    t = eta * eta - k * k - sin2
    e2k2 = T(2) * (eta * k) * (eta * k)
    s = math.sqrt(t * t + T(2) * e2k2)
    a2 = T(0.5) * (s + t) if t >= T(0) else e2k2 / (s - t)
    b2 = T(0.5) * (s - t) if t <= T(0) else e2k2 / (s + t)
    a = math.sqrt(a2)
    r_perp = (sq(a - c) + b2) / (sq(a + c) + b2)
    r_parl = r_perp * (sq(a * c - sin2) + c * c * b2) / (sq(a * c + sin2) + c * c * b2)
    return T(0.5) * (r_perp + r_parl)


@jit
def fresnel(kind, cos_d, colours, c, tiny, T):
    """F(cos θd) of channel c (CookTorrance.fresnel_term); colours = (f0, η, k, ρ_d/π)."""
    if kind == SCHLICK:
        return fresnel_schlick(cos_d, colours[0, c], T)
    if kind == DIELECTRIC:
        return fresnel_dielectric(cos_d, colours[1, c], T)
    if kind == CONDUCTOR:
        return fresnel_conductor(cos_d, colours[1, c], colours[2, c], T)
    return T(1)


@jit(inline="always")
def cook_torrance_row(o, i, C, distribution, kind, ix, iy, iz, ox, oy, oz, cosine, colours,
                      ax, ay, tiny, T):
    """CookTorrance._f_numpy: (F D G1 G1 / 4 + ρ_d/π) times the masked cosine; directions
    below the horizon are replaced by the normal, so every lane computes finite numbers."""
    w = masked_cosine(iz, oz, cosine, T)
    up = (iz > T(0)) & (oz > T(0))
    ix, iy, iz = (ix if up else T(0)), (iy if up else T(0)), (iz if up else T(1))
    ox, oy, oz = (ox if up else T(0)), (oy if up else T(0)), (oz if up else T(1))
    hx, hy, hz = half_vector(ix, iy, iz, ox, oy, oz, T)
    d = normal_distribution(distribution, hx, hy, hz, ax, ay, T(np.pi) * ax * ay, T)
    spec = (d * g1_over_cos(distribution, ix, iy, iz, ax, ay, tiny, T)
            * g1_over_cos(distribution, ox, oy, oz, ax, ay, tiny, T) / T(4))
    cos_d = min(max(ix * hx + iy * hy + iz * hz, T(0)), T(1))
    for c in range(C):
        put(o, i, C, c, (fresnel(kind, cos_d, colours, c, tiny, T) * spec + colours[3, c]) * w)


@jit(inline="always")
def ggx_schlick_row_float32(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, ax, ay, T):
    """cook_torrance_row's GGX and Schlick in 3 divisions and 3 square roots per pair instead
    of 11 and 5 (float32's vector loop was bound by them; issue #13). With s = (wi + wo)/m,
    m its largest component (so |s|² lies in [1, 3] and cannot underflow), h = s/|s|:
    D(h) = |s|⁴ / (π αx αy q²), q = sx²/αx² + sy²/αy² + sz² (d_ggx's q times |s|²), and
    G1(w)/cos θ = 2/g, g = cos θ + sqrt(cos²θ + αx² wx² + αy² wy²) (g1_over_cos_ggx with its
    square root squared away), so D G1(wi) G1(wo) / 4 = |s|⁴ / (π αx αy q² gi go): one
    division; cos θd = (wi·s) / |s|. Directions below the horizon are replaced by the normal,
    as there."""
    w = masked_cosine(iz, oz, cosine, T)
    up = (iz > T(0)) & (oz > T(0))
    ix, iy, iz = (ix if up else T(0)), (iy if up else T(0)), (iz if up else T(1))
    ox, oy, oz = (ox if up else T(0)), (oy if up else T(0)), (oz if up else T(1))
    sx, sy, sz = ix + ox, iy + oy, iz + oz
    m = max(max(abs(sx), abs(sy)), sz)              # > 0: both directions are above
    # a subnormal m (wi near -wo, both grazing: 1/m overflows float32) is first scaled up by
    # 2^64, exactly; |s|⁴/q² does not depend on the scale of s
    k = T(2.0 ** 64) if m < T(2.0 ** -64) else T(1)
    r = T(1) / (m * k)
    sx, sy, sz = sx * k * r, sy * k * r, sz * k * r
    n2 = sx * sx + sy * sy + sz * sz
    iax, iay = T(1) / ax, T(1) / ay                  # loop constants: hoisted out of it
    q = sq(sx * iax) + sq(sy * iay) + sz * sz
    gi = iz + math.sqrt(iz * iz + (sq(ax * ix) + sq(ay * iy)))
    go = oz + math.sqrt(oz * oz + (sq(ax * ox) + sq(ay * oy)))
    spec = n2 * n2 / (T(np.pi) * ax * ay * q * q * gi * go)
    cos_d = min(max((ix * sx + iy * sy + iz * sz) / math.sqrt(n2), T(0)), T(1))
    for c in range(C):
        put(o, i, C, c, (fresnel_schlick(cos_d, colours[0, c], T) * spec + colours[3, c]) * w)


# ---- Oren-Nayar (the qualitative model) ------------------------------------------------

@jit(inline="always")
def oren_nayar_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, A, B, tiny, T):
    """OrenNayar._f_numpy: f = ρ/π (A + B cos(φi - φo) sin α tan β), the last factor written
    as max(0, wi_xy·wo_xy) / max(cos θi, cos θo, tiny)."""
    xy = max(ix * ox + iy * oy, T(0))
    c_max = max(max(iz, oz), tiny)
    s, w = A + B * (xy / c_max), masked_cosine(iz, oz, cosine, T)
    for c in range(C):
        put(o, i, C, c, colours[0, c] * s * w)


# ---- Ward (isotropic and anisotropic) --------------------------------------------------

@jit(inline="always")
def ward_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, ax, ay, tiny, T):
    """Ward._f_numpy: f = ρ_d/π + ρ_s exp(-e) / (4π αx αy max(sqrt(cos θi) sqrt(cos θo),
    sqrt(tiny))), where e = (hx/hz/αx)² + (hy/hz/αy)² of the unnormalized h = wi + wo, hz
    clamped at tiny: grazing pairs give e = inf, lobe 0."""
    hz = max(iz + oz, tiny)
    tx, ty = (ix + ox) / hz / ax, (iy + oy) / hz / ay
    root = max(math.sqrt(max(iz, T(0))) * math.sqrt(max(oz, T(0))), T(math.sqrt(tiny)))
    s = math.exp(-(tx * tx + ty * ty)) / (T(4 * np.pi) * ax * ay * root)
    w = masked_cosine(iz, oz, cosine, T)
    for c in range(C):
        put(o, i, C, c, (colours[0, c] + colours[1, c] * s) * w)


# ---- the Disney principled BRDF (Burley 2012; the BRDF Explorer's disney.brdf) -------------
# f_r = (1 - m) C/π mix(f_d, f_ss, subsurface) + (1 - m) sheen C_sheen F(cos θd)
# + mix(C_spec0, 1, F(cos θd)) D G1 G1 / 4 + 0.25 clearcoat D_GTR1 mix(0.04, 1, F(cos θd)) G1 G1 / 4,
# each factor as in Principled._terms (the colour rows are made once, by Principled.colors).

@jit
def schlick_weight(c, T):
    """principled.schlick_weight: (1 - c)^5, c clamped to [0, 1]."""
    m = min(max(T(1) - c, T(0)), T(1))
    m2 = m * m
    return m2 * m2 * m


@jit
def mix(a, b, t, T):
    """principled.mix: a (1 - t) + b t."""
    return a * (T(1) - t) + b * t


@jit
def gtr1_distribution(hx, hy, hz, a2, T):
    """facets.d_gtr1: (α² - 1) / (π ln α² (hx² + hy² + α² hz²)) (Burley 2012, App. B,
    eq. 4)."""
    return (a2 - T(1)) / (T(np.pi) * math.log(a2) * (hx * hx + hy * hy + a2 * hz * hz))


@jit(inline="always")
def principled_row(o, i, C, ix, iy, iz, ox, oy, oz, cosine, colours, scalars, tiny, T):
    """Principled._terms: directions below the horizon are replaced by the normal, as in
    cook_torrance_row."""
    ax, ay, subsurface, rough, coat_weight, a2c = (scalars[0], scalars[1], scalars[2],
                                                   scalars[3], scalars[4], scalars[5])
    w = masked_cosine(iz, oz, cosine, T)
    up = (iz > T(0)) & (oz > T(0))
    ix, iy, iz = (ix if up else T(0)), (iy if up else T(0)), (iz if up else T(1))
    ox, oy, oz = (ox if up else T(0)), (oy if up else T(0)), (oz if up else T(1))
    hx, hy, hz = half_vector(ix, iy, iz, ox, oy, oz, T)
    cos_d = min(max(T(0.5) * ((ix * hx + iy * hy + iz * hz) + (ox * hx + oy * hy + oz * hz)),
                    T(0)), T(1))
    fl, fv, fh = schlick_weight(iz, T), schlick_weight(oz, T), schlick_weight(cos_d, T)
    fd90 = T(0.5) + T(2) * cos_d * cos_d * rough
    fd = mix(T(1), fd90, fl, T) * mix(T(1), fd90, fv, T)
    fss90 = cos_d * cos_d * rough
    fss = mix(T(1), fss90, fl, T) * mix(T(1), fss90, fv, T)
    ss = T(1.25) * (fss * (T(1) / max(iz + oz, tiny) - T(0.5)) + T(0.5))
    spec = (normal_distribution(GGX, hx, hy, hz, ax, ay, T(np.pi) * ax * ay, T)
            * g1_over_cos(GGX, ix, iy, iz, ax, ay, tiny, T)
            * g1_over_cos(GGX, ox, oy, oz, ax, ay, tiny, T) / T(4))
    ac = T(CLEARCOAT_ROUGHNESS)
    coat = (gtr1_distribution(hx, hy, hz, a2c, T) * mix(T(0.04), T(1), fh, T)
            * g1_over_cos(GGX, ix, iy, iz, ac, ac, tiny, T)
            * g1_over_cos(GGX, ox, oy, oz, ac, ac, tiny, T) / T(4))
    dmix = mix(fd, ss, subsurface, T)
    for c in range(C):
        f = (colours[0, c] * dmix + colours[2, c] * fh + mix(colours[1, c], T(1), fh, T) * spec
             + coat_weight * coat)
        put(o, i, C, c, f * w)
