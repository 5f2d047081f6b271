"""The SCP's subproblem (:mod:`.subproblem` states it) assembled and solved in compiled code:
OSQP and DAQP called through their C APIs from numba, with no Python between the SCP's
iterations.

The QP in z = [dx (2N), δ1 (M), δ2 (r), δ3 (h), σ (1)] is held dense: ½zᵀPz + qᵀz subject to
``lower ≤ A z ≤ upper`` (its general rows, in the order of :class:`.subproblem.Layout`) and
``z_lo ≤ z ≤ z_hi``. Dense is what DAQP takes; OSQP gets the same matrices gathered into CSC
on the structural pattern :func:`pattern` fixes once per step, so that a later kind of row
(an obstacle's clearance half-plane, MODEL.md §13) is one more block of rows written in
:func:`~mjtrack.controllers.scp_kernel.assemble` and in :func:`pattern`, nothing else.

The C libraries are the ones the ``osqp`` and ``daqp`` packages ship: their extension modules
export the C API (OSQP 1.x, DAQP 0.11), and :func:`load` puts them in LLVM's symbol table so
that the kernels, cached by numba, link to them by name in every process. The structs are
written and read as int32/int64/float64 words at the offsets of those versions' public
headers (OSQP 1.0's ``osqp_api_types.h``, DAQP 0.11's ``types.h`` and ``api.h``), which is
why pyproject.toml bounds both packages to those series; a test holds this path to each
package's own Python interface.
"""

import importlib.metadata
import importlib.util
from pathlib import Path

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

INFINITY = 1e30
"""OSQP_INFTY and DAQP_INF alike: a row bound of this size is no bound."""
LARGEST = 1e15
"""Data beyond this magnitude is not handed to a solver (as :class:`.subproblem.OsqpSubproblem`)."""

OSQP_SOLVED, OSQP_SOLVED_INACCURATE, OSQP_MAX_ITER_REACHED, OSQP_SIGINT = 1, 2, 7, 10
"""The OSQP statuses (``osqp_api_constants.h``) the SCP tells apart."""
DAQP_OPTIMAL, DAQP_SOFT_OPTIMAL = 1, 2
DAQP_ACTIVE, DAQP_LOWER = 1, 2
"""DAQP's sense bits (``constants.h``): in the working set, and at its lower bound."""

SETTINGS_WORDS = 64
"""Room for a settings struct (OSQP 1.0's is 192 bytes, DAQP 0.11's 136): the C code writes
all of it, so the buffer is larger than either."""
INFO_BYTES = 152  # sizeof(OSQPInfo) in OSQP 1.0
SERIES = {"osqp": ("1.0.", "1.1."), "daqp": ("0.11.",)}
"""The releases whose structs sit at these offsets (pyproject.toml's bounds, checked again at
import: an install with ``--no-deps`` can bring any version, and a struct written at the wrong
offsets corrupts answers without an error)."""


def check_versions(version=importlib.metadata.version) -> None:
    """Refuse (ImportError, naming the package, its version and the series) an osqp or daqp
    outside :data:`SERIES`; ``version`` maps a distribution's name to its version."""
    for package, series in SERIES.items():
        installed = version(package)
        if not installed.startswith(series):
            accepted = " or ".join(f"{prefix}x" for prefix in series)
            raise ImportError(f"the compiled scp step needs {package} {accepted} (it writes "
                              f"that series' C structs); {package} {installed} is installed: "
                              f"reinstall with `make setup`, or run scp with compiled=False")


def _library(package: str, pattern: str) -> str:
    spec = importlib.util.find_spec(package)
    if spec is None:
        raise ImportError(f"the {package!r} package is not installed")
    folder = Path(spec.origin).parent
    found = sorted(folder.glob(pattern))
    if not found:
        raise ImportError(f"{package}: no extension module {pattern!r} in {folder}")
    return str(found[0])


def load() -> None:
    """Make OSQP's and DAQP's C symbols resolvable by the compiled kernels (idempotent).
    Found without importing either package's Python layer; refused for releases outside
    :data:`SERIES`."""
    check_versions()
    llvm.load_library_permanently(_library("osqp", "ext_builtin*.so"))
    llvm.load_library_permanently(_library("daqp", "daqp*.so"))


load()

_P = types.intp
memcpy = types.ExternalFunction("memcpy", _P(_P, _P, _P))
osqp_set_default_settings = types.ExternalFunction("osqp_set_default_settings",
                                                   types.void(_P))
osqp_setup = types.ExternalFunction("osqp_setup", types.int32(_P, _P, _P, _P, _P, _P,
                                                              types.int32, types.int32, _P))
osqp_solve = types.ExternalFunction("osqp_solve", types.int32(_P))
osqp_update_data_vec = types.ExternalFunction("osqp_update_data_vec",
                                              types.int32(_P, _P, _P, _P))
osqp_update_data_mat = types.ExternalFunction(
    "osqp_update_data_mat", types.int32(_P, _P, _P, types.int32, _P, _P, types.int32))
osqp_update_settings = types.ExternalFunction("osqp_update_settings", types.int32(_P, _P))
osqp_cleanup = types.ExternalFunction("osqp_cleanup", types.int32(_P))
daqp_default_settings = types.ExternalFunction("daqp_default_settings", types.void(_P))
daqp_quadprog = types.ExternalFunction("daqp_quadprog", types.void(_P, _P, _P))


@njit(cache=True)
def keep_alive(*arrays):
    """A use of ``arrays`` after a C call that was given their addresses: numba frees an array
    after its last use, and taking ``.ctypes.data`` would otherwise be the last one, leaving
    the C code to read freed memory."""
    return len(arrays)


@njit(cache=True)
def osqp_settings(tight):
    """OSQP's settings struct as int64 words: its defaults with
    :attr:`.subproblem.OsqpSubproblem.SETTINGS` (``tight``: and ``TIGHT``) set, but for
    polishing: :func:`_make_exact` takes its place (the polish solves the KKT system of the
    same active set, and a failed polish costs as much as a good one)."""
    words = np.zeros(SETTINGS_WORDS, np.int64)
    osqp_set_default_settings(words.ctypes.data)
    ints, floats = words.view(np.int32), words.view(np.float64)
    ints[3] = 0  # verbose
    ints[5] = 1  # warm_starting
    ints[7] = 0  # polishing
    floats[6] = 1e-4  # sigma
    ints[21] = 1  # adaptive_rho (every adaptive_rho_interval iterations)
    ints[22] = 25  # adaptive_rho_interval
    ints[28] = 4000 if tight else 400  # max_iter
    floats[15] = 1e-6 if tight else 1e-4  # eps_abs
    floats[16] = 1e-6 if tight else 1e-4  # eps_rel
    ints[46] = 5  # polish_refine_iter
    return words


@njit(cache=True)
def daqp_settings():
    """DAQP's settings struct at its defaults."""
    words = np.zeros(SETTINGS_WORDS, np.int64)
    daqp_default_settings(words.ctypes.data)
    keep_alive(words)
    return words


@njit(cache=True)
def pattern(mask_a, mask_p):
    """The CSC structure of OSQP's A = [general rows; I] and of P's upper triangle from the
    structural masks of the dense rows (rows × nz) and of P (nz × nz): (indptr, indices,
    source) per matrix, ``source`` the flat index of each entry in the dense array (−1 for
    the identity's ones)."""
    rows, nz = mask_a.shape
    a_ptr = np.zeros(nz + 1, np.int32)
    count = 0
    for c in range(nz):
        for r in range(rows):
            if mask_a[r, c]:
                count += 1
        count += 1
        a_ptr[c + 1] = count
    a_idx = np.empty(count, np.int32)
    a_src = np.empty(count, np.int64)
    at = 0
    for c in range(nz):
        for r in range(rows):
            if mask_a[r, c]:
                a_idx[at] = r
                a_src[at] = r * nz + c
                at += 1
        a_idx[at] = rows + c
        a_src[at] = -1
        at += 1
    p_ptr = np.zeros(nz + 1, np.int32)
    count = 0
    for c in range(nz):
        for r in range(c + 1):
            if mask_p[r, c]:
                count += 1
        p_ptr[c + 1] = count
    p_idx = np.empty(count, np.int32)
    p_src = np.empty(count, np.int64)
    at = 0
    for c in range(nz):
        for r in range(c + 1):
            if mask_p[r, c]:
                p_idx[at] = r
                p_src[at] = r * nz + c
                at += 1
    return a_ptr, a_idx, a_src, p_ptr, p_idx, p_src


@njit(cache=True)
def _sane(values, largest):
    for v in values.ravel():
        if not abs(v) <= largest:
            return False
    return True


@njit(cache=True)
def _csc(header, rows, cols, ptr, idx, data):
    """Fill an OSQPCscMatrix (6 int64 words) pointing at (ptr, idx, data)."""
    ints = header.view(np.int32)
    ints[0] = rows
    ints[1] = cols
    header[1] = ptr.ctypes.data
    header[2] = idx.ctypes.data
    header[3] = data.ctypes.data
    ints[8] = data.size
    ints[9] = -1
    ints[10] = 0


@njit(cache=True)
def osqp_read(solver, nz, rows, z, y, info):
    """Copy OSQP's primal and dual solution into z (nz) and y (rows), and its info struct
    into ``info`` (19 int64 words); returns (status, iterations, run time)."""
    handles = np.zeros(3, np.int64)
    memcpy(handles.ctypes.data, solver, 24)
    memcpy(info.ctypes.data, handles[2], INFO_BYTES)
    pointers = np.zeros(2, np.int64)
    memcpy(pointers.ctypes.data, handles[1], 16)
    memcpy(z.ctypes.data, pointers[0], 8 * nz)
    memcpy(y.ctypes.data, pointers[1], 8 * rows)
    keep_alive(handles, pointers, info, z, y)
    ints, floats = info.view(np.int32), info.view(np.float64)
    return ints[8], ints[20], floats[16]


@njit(cache=True)
def active_sides(a, lower, upper, z_lo, z_hi, z, y):
    """The active set an approximate primal-dual pair (z, y) identifies, per row of [A; I]:
    −1 where the lower bound binds (Az − l < −y), +1 where the upper does (u − Az < y),
    0 elsewhere: the rule of OSQP's polish."""
    rows, nz = a.shape
    az = a @ z
    side = np.zeros(rows + nz, np.int64)
    for r in range(rows + nz):
        value = az[r] if r < rows else z[r - rows]
        low = lower[r] if r < rows else z_lo[r - rows]
        high = upper[r] if r < rows else z_hi[r - rows]
        if value - low < -y[r]:
            side[r] = -1
        elif high - value < y[r]:
            side[r] = 1
    return side


@njit(cache=True)
def exact_on_active_set(p, q, a, lower, upper, z_lo, z_hi, side):
    """The exact optimum of ½zᵀPz + qᵀz subject to l ≤ [A; I]z ≤ u if the active set ``side``
    (:func:`active_sides`) is the optimal one: its KKT system solved densely (regularised by
    1e-9, LU with partial pivoting, three steps of iterative refinement), then checked.
    Returns (True, z*, y*) when z* is primal feasible, its multipliers have the right signs
    and it is stationary, so that it is a KKT point of the convex QP and hence its optimum;
    else (False, ·, ·)."""
    rows, nz = a.shape
    total = rows + nz
    lo = np.concatenate((lower, z_lo))
    hi = np.concatenate((upper, z_hi))
    solved, z, y = _kkt(p, q, a, lo, hi, side)
    if not solved:
        return False, z, y
    scale = 1.0 + np.max(np.abs(q))
    for r in range(total):
        if side[r] * y[r] < -1e-9 * scale:
            return False, z, y
    az = np.concatenate((a @ z, z))
    for r in range(total):
        tolerance = 1e-9 * (1.0 + abs(az[r]))
        if side[r] == 0 and (az[r] < lo[r] - tolerance or az[r] > hi[r] + tolerance):
            return False, z, y
    residual = p @ z + q + a.T @ y[:rows] + y[rows:]
    if np.max(np.abs(residual)) > 1e-9 * scale:
        return False, z, y
    return True, z, y


@njit(cache=True)
def _kkt(p, q, a, lo, hi, side):
    """z and y of the KKT system of the rows in ``side`` held at their bounds."""
    rows, nz = a.shape
    total = rows + nz
    count = 0
    for r in range(total):
        if side[r] != 0:
            count += 1
    active = np.empty(count, np.int64)
    at = 0
    for r in range(total):
        if side[r] != 0:
            active[at] = r
            at += 1
    size = nz + count
    kkt = np.zeros((size, size))
    rhs = np.zeros(size)
    kkt[:nz, :nz] = p
    rhs[:nz] = -q
    for k in range(count):
        r = active[k]
        if r < rows:
            kkt[nz + k, :nz] = a[r]
            kkt[:nz, nz + k] = a[r]
        else:
            kkt[nz + k, r - rows] = 1.0
            kkt[r - rows, nz + k] = 1.0
        rhs[nz + k] = lo[r] if side[r] < 0 else hi[r]
    regular = kkt.copy()
    for k in range(nz):
        regular[k, k] += 1e-9
    for k in range(nz, size):
        regular[k, k] -= 1e-9
    z = np.zeros(nz)
    y = np.zeros(total)
    pivots = np.empty(size, np.int64)
    if not _lu_factor(regular, pivots):
        return False, z, y
    solution = _lu_solve(regular, pivots, rhs)
    for _ in range(3):
        solution += _lu_solve(regular, pivots, rhs - kkt @ solution)
    if not np.all(np.isfinite(solution)):
        return False, z, y
    z[:] = solution[:nz]
    for k in range(count):
        y[active[k]] = solution[nz + k]
    return True, z, y


@njit(cache=True)
def _lu_factor(m, pivots):
    """LU factorisation with partial pivoting of the square ``m`` in place (the KKT systems
    here have 10–60 rows: factored once for the solve and its refinement steps, where
    LAPACK through np.linalg.solve would cost its call overhead four times). False where a
    pivot is 0."""
    size = m.shape[0]
    for k in range(size):
        best, row = abs(m[k, k]), k
        for r in range(k + 1, size):
            if abs(m[r, k]) > best:
                best, row = abs(m[r, k]), r
        pivots[k] = row
        if best == 0.0:
            return False
        if row != k:
            for c in range(size):
                m[k, c], m[row, c] = m[row, c], m[k, c]
        for r in range(k + 1, size):
            factor = m[r, k] / m[k, k]
            m[r, k] = factor
            if factor != 0.0:
                for c in range(k + 1, size):
                    m[r, c] -= factor * m[k, c]
    return True


@njit(cache=True)
def _lu_solve(lu, pivots, b):
    """x with (the matrix :func:`_lu_factor` factored) x = b."""
    size = lu.shape[0]
    x = b.copy()
    for k in range(size):
        row = pivots[k]
        if row != k:
            x[k], x[row] = x[row], x[k]
    for r in range(size):
        for c in range(r):
            x[r] -= lu[r, c] * x[c]
    for r in range(size - 1, -1, -1):
        for c in range(r + 1, size):
            x[r] -= lu[r, c] * x[c]
        x[r] /= lu[r, r]
    return x


FAILED, UNFINISHED, FINISHED, INTERRUPTED, REFUSED = 0, 1, 2, 3, 4
"""What a QP solve returns: no usable answer, an answer not solved to tolerance, a solved
one, an OSQP solve stopped by SIGINT, and data a solver is not handed (out of range, or a
set-up OSQP refused)."""


@njit(cache=True)
def osqp_solve_qp(state, counters, loose, tight_settings, daqp, structure, p, q, a, lower,
                  upper, z_lo, z_hi, tight, z, y):
    """One QP by OSQP, as :meth:`.subproblem.OsqpSubproblem.solve`, then made exact where it
    can be: ``state`` = [solver pointer (0: none), σ scaled by 1/ν (1/0)] carries the step's
    solver (set up on the first solve, updated in place after), ``counters`` = [time in
    OSQP, ADMM iterations, of them in tight solves]. Each answer is made exact from the
    active set OSQP identifies (:func:`_make_exact`, with DAQP's settings ``daqp``); where
    that fails after the loose solve, OSQP goes on to the tight tolerance and it is tried
    again; an answer that is still not exact is OSQP's own. Without the exact step the SCP
    crawls: ADMM stops where what is left to gain is below its tolerance, near the wrong
    vertex, and the merit accepts a step of a few percent. Writes z and y (general rows,
    then the bound rows); returns FAILED, UNFINISHED, FINISHED, INTERRUPTED or REFUSED."""
    a_ptr, a_idx, a_src, p_ptr, p_idx, p_src = structure
    rows, nz = a.shape
    if not (_sane(p, LARGEST) and _sane(q, LARGEST) and _sane(a, LARGEST)
            and _sane(lower, INFINITY) and _sane(upper, INFINITY) and _sane(z_lo, INFINITY)
            and _sane(z_hi, INFINITY)):
        _drop(state)
        return REFUSED
    a_flat, p_flat = a.ravel(), p.ravel()
    a_values = np.empty(a_src.size)
    for k in range(a_src.size):
        a_values[k] = 1.0 if a_src[k] < 0 else a_flat[a_src[k]]
    p_values = np.empty(p_src.size)
    for k in range(p_src.size):
        p_values[k] = p_flat[p_src[k]]
    low = np.concatenate((lower, z_lo))
    high = np.concatenate((upper, z_hi))
    if state[0] == 0:
        a_header = np.zeros(6, np.int64)
        p_header = np.zeros(6, np.int64)
        _csc(a_header, rows + nz, nz, a_ptr, a_idx, a_values)
        _csc(p_header, nz, nz, p_ptr, p_idx, p_values)
        holder = np.zeros(1, np.int64)
        flag = osqp_setup(holder.ctypes.data, p_header.ctypes.data, q.ctypes.data,
                          a_header.ctypes.data, low.ctypes.data, high.ctypes.data,
                          rows + nz, nz, loose.ctypes.data)
        keep_alive(a_header, p_header, q, low, high, a_values, p_values, loose)
        if flag != 0:
            if holder[0] != 0:
                osqp_cleanup(holder[0])
            return REFUSED
        state[0] = holder[0]
    else:
        osqp_update_data_vec(state[0], q.ctypes.data, low.ctypes.data, high.ctypes.data)
        osqp_update_data_mat(state[0], p_values.ctypes.data, 0, p_values.size,
                             a_values.ctypes.data, 0, a_values.size)
        keep_alive(q, low, high, a_values, p_values)
    info = np.zeros(19, np.int64)
    status, run_time = _osqp_run(state, counters, tight_settings, tight, nz, rows, z, y, info)
    if status == OSQP_SIGINT:
        _drop(state)
        return INTERRUPTED
    exact = False
    if tight:
        osqp_update_settings(state[0], loose.ctypes.data)
        keep_alive(loose)
    else:
        if _answered(status) and _finite(z) and _finite(y):
            exact = _make_exact(daqp, p, q, a, lower, upper, z_lo, z_hi, z, y)
        if not exact:
            counters[0] += run_time
            status, run_time = _osqp_run(state, counters, tight_settings, np.bool_(True), nz,
                                         rows, z, y, info)
            osqp_update_settings(state[0], loose.ctypes.data)
            keep_alive(loose)
            if status == OSQP_SIGINT:
                _drop(state)
                return INTERRUPTED
    counters[0] += run_time
    ok = _answered(status) and _finite(z) and _finite(y)
    if not ok:
        _drop(state)
        return FAILED
    if exact or _make_exact(daqp, p, q, a, lower, upper, z_lo, z_hi, z, y):
        return FINISHED
    return FINISHED if status == OSQP_SOLVED else UNFINISHED


@njit(cache=True)
def _make_exact(daqp, p, q, a, lower, upper, z_lo, z_hi, z, y):
    """OSQP's (z, y) replaced by the exact optimum where it can be found from OSQP's active
    set: that set's KKT point if it is optimal, else DAQP started on that set (its working
    set, sense ACTIVE, LOWER where the lower bound binds), else DAQP from no working set.
    Returns whether it was; where not, z and y are OSQP's still."""
    side = active_sides(a, lower, upper, z_lo, z_hi, z, y)
    exact, z_exact, y_exact = exact_on_active_set(p, q, a, lower, upper, z_lo, z_hi, side)
    if exact:
        z[:] = z_exact
        y[:] = y_exact
        return True
    if daqp_solve_qp(daqp, p, q, a, lower, upper, z_lo, z_hi, z, y, side) == FINISHED:
        return True
    # A working set DAQP cannot start from (more rows than variables, say): from none.
    return daqp_solve_qp(daqp, p, q, a, lower, upper, z_lo, z_hi, z, y,
                         np.zeros(side.size, np.int64)) == FINISHED


@njit(cache=True)
def _osqp_run(state, counters, tight_settings, tight, nz, rows, z, y, info):
    if tight:
        osqp_update_settings(state[0], tight_settings.ctypes.data)
        keep_alive(tight_settings)
    osqp_solve(state[0])
    status, iterations, run_time = osqp_read(state[0], nz, rows + nz, z, y, info)
    counters[1] += iterations
    if tight:
        counters[2] += iterations
    return status, run_time


@njit(cache=True)
def _answered(status):
    """An OSQP status whose iterate is a usable (if inexact) answer."""
    return (status == OSQP_SOLVED or status == OSQP_SOLVED_INACCURATE
            or status == OSQP_MAX_ITER_REACHED)


@njit(cache=True)
def _drop(state):
    if state[0] != 0:
        osqp_cleanup(state[0])
        state[0] = 0


@njit(cache=True)
def osqp_release(state):
    """Free the step's OSQP solver, if any."""
    _drop(state)


@njit(cache=True)
def _finite(values):
    for v in values:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def daqp_solve_qp(settings, p, q, a, lower, upper, z_lo, z_hi, z, y, start):
    """One QP by DAQP (dense dual active set, exact up to its tolerances): P, A and the
    bounds handed over as copies (DAQP may work in place), z_lo ≤ z ≤ z_hi as its simple
    bounds, ``start`` its initial working set (per row of [A; I] as :func:`active_sides`;
    all 0: a cold start). Writes z and y (general rows, then the bound rows, OSQP's signs:
    positive where an upper bound binds); returns FAILED, FINISHED or REFUSED."""
    rows, nz = a.shape
    if not (_sane(p, LARGEST) and _sane(q, LARGEST) and _sane(a, LARGEST)
            and _sane(lower, INFINITY) and _sane(upper, INFINITY) and _sane(z_lo, INFINITY)
            and _sane(z_hi, INFINITY)):
        return REFUSED
    h = p.copy()
    f = q.copy()
    rows_a = a.copy()
    high = np.concatenate((z_hi, upper))
    low = np.concatenate((z_lo, lower))
    sense = np.zeros(nz + rows, np.int32)
    for r in range(nz + rows):
        side = start[r - nz] if r >= nz else start[rows + r]
        if side != 0:
            sense[r] = DAQP_ACTIVE | (DAQP_LOWER if side < 0 else 0)
    lam = np.zeros(nz + rows)
    problem = np.zeros(10, np.int64)
    ints = problem.view(np.int32)
    ints[0], ints[1], ints[2] = nz, nz + rows, nz
    problem[2] = h.ctypes.data
    problem[3] = f.ctypes.data
    problem[4] = rows_a.ctypes.data
    problem[5] = high.ctypes.data
    problem[6] = low.ctypes.data
    problem[7] = sense.ctypes.data
    result = np.zeros(8, np.int64)
    result[0] = z.ctypes.data
    result[1] = lam.ctypes.data
    daqp_quadprog(result.ctypes.data, problem.ctypes.data, settings.ctypes.data)
    keep_alive(h, f, rows_a, high, low, sense, lam, problem, settings, z)
    exitflag = result.view(np.int32)[8]
    y[:rows] = lam[nz:]
    y[rows:] = lam[:nz]
    if not (exitflag == DAQP_OPTIMAL or exitflag == DAQP_SOFT_OPTIMAL):
        return FAILED
    if not (_finite(z) and _finite(y)):
        return FAILED
    return FINISHED
