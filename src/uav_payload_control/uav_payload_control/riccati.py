"""The H-infinity algebraic Riccati equation of the seed paper.

    A'P + PA + Q - P ((2/r) B B' - (1/rho^2) L L') P = 0

solved through the stable invariant subspace of the Hamiltonian
[[A, -S], [-Q, -A']], S = (2/r) B B' - rho^-2 L L', by an ordered real Schur form.
Below the minimal attenuation level rho* a matrix still comes out of any solver but
it is indefinite or not stabilising; this module checks and raises instead.
"""

from __future__ import annotations

import numpy as np
import numba
import scipy.linalg

from uav_payload_core.checks import as_matrix, positive_scalar, symmetric_psd
from uav_payload_core.feedback import RiccatiError, check_solution

_dgees = scipy.linalg.lapack.dgees
_dtrsen = scipy.linalg.lapack.dtrsen
_dgesv = scipy.linalg.lapack.dgesv
_dpotrf = scipy.linalg.lapack.dpotrf
_LWORK = 16 * 64  # ample for the 16x16 Hamiltonian of the 8-state model; LAPACK needs >= 3n


def _stable(real: float, imag: float) -> bool:
    return real < 0.0


def _coerce(A, B, Q, r, rho, L):
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        msg = f'A must be a square matrix, got shape {A.shape}'
        raise ValueError(msg)
    n = A.shape[0]
    A = as_matrix('A', A, (n, n))
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != n:
        msg = f'B must have {n} rows (as A), got shape {B.shape}'
        raise ValueError(msg)
    B = as_matrix('B', B, B.shape)
    Q = symmetric_psd('Q', Q, n, definite=False)
    r = positive_scalar('r', r)
    rho = positive_scalar('rho', rho)
    if L is None:
        L = np.eye(n)
    else:
        L = np.asarray(L, dtype=float)
        if L.ndim != 2 or L.shape[0] != n:
            msg = f'L must have {n} rows (as A), got shape {L.shape}'
            raise ValueError(msg)
        L = as_matrix('L', L, L.shape)
    return A, B, Q, r, rho, L


def coupling_matrix(B: np.ndarray, r: float, rho: float, L: np.ndarray) -> np.ndarray:
    """S = (2/r) B B' - rho^-2 L L'."""
    return (2.0 / r) * (B @ B.T) - (L @ L.T) / (rho * rho)


def solve_hinf_riccati(A, B, Q, r, rho, L=None, *, method: str = 'schur') -> np.ndarray:
    """The stabilising solution P (n x n, symmetric positive definite).

    A (n x n), B (n x m), Q (n x n, symmetric PSD), r > 0, rho > 0, L (n x p, identity if None).
    method: 'schur' (ordered Schur of the Hamiltonian) or 'scipy'
    (scipy.linalg.solve_continuous_are on the extended input [B L]).
    Raises RiccatiError when no stabilising positive definite solution exists, ValueError on bad input.
    """
    A, B, Q, r, rho, L = _coerce(A, B, Q, r, rho, L)
    if method == 'schur':
        P = schur_solve(A, coupling_matrix(B, r, rho, L), Q)
    elif method == 'scipy':
        P = scipy_solve(A, B, Q, r, rho, L)
    else:
        msg = f"method must be 'schur' or 'scipy', got {method!r}"
        raise ValueError(msg)
    check_solution(P, A, B, r, hurwitz=not lyapunov_certified(Q, L))
    return P


def lyapunov_certified(Q: np.ndarray, L: np.ndarray) -> bool:
    """True when Q > 0 or L L' > 0, so that an SPD solution is always stabilising."""
    for M in (Q, L @ L.T):
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            continue
        return True
    return False


def schur_solve(A: np.ndarray, S: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The stabilising solution of A'P + PA + Q - P S P = 0 from the ordered real Schur form of the
    Hamiltonian [[A, -S], [-Q, -A']]: the unchecked entry for the control loop.

    A, S, Q: n x n float arrays (S, Q symmetric), not checked. Raises RiccatiError when the Hamiltonian
    has eigenvalues on the imaginary axis or its stable subspace is not a graph; the caller checks the
    result with check_solution.
    """
    n = A.shape[0]
    H = np.empty((2 * n, 2 * n), order='F')
    H[:n, :n] = A
    H[:n, n:] = -S
    H[n:, :n] = -Q
    H[n:, n:] = -A.T
    # LAPACK directly: scipy.linalg.schur adds checks that cost as much as the solve, and
    # reordering with dtrsen from a select array is cheaper than dgees calling back into Python.
    T, _, wr, _, Z, _, info = _dgees(_stable, H, compute_v=1, sort_t=0, lwork=_LWORK, overwrite_a=1)
    if info != 0:
        msg = f'Schur decomposition of the Hamiltonian failed (LAPACK dgees info = {info})'
        raise RiccatiError(msg)
    select = wr < 0.0
    sdim = int(np.count_nonzero(select))
    if sdim != n:
        # Eigenvalues on (or numerically at) the imaginary axis: no stabilising solution.
        msg = f'Hamiltonian has {sdim} stable eigenvalues, needs {n}: no stabilising solution'
        raise RiccatiError(msg)
    _, Z, _, _, _, _, _, info = _dtrsen(select, T, Z, job='N', lwork=_LWORK, liwork=1,
                                        overwrite_t=1, overwrite_q=1)
    if info != 0:
        msg = 'reordering the Schur form failed (eigenvalues too close to separate): no stabilising solution'
        raise RiccatiError(msg)
    # P U11 = U21, solved as U11' P' = U21'
    _, _, Pt, info = _dgesv(Z[:n, :n].T, Z[n:, :n].T, overwrite_a=1, overwrite_b=1)
    if info != 0:
        msg = 'stable subspace is not a graph (U11 singular): no stabilising solution'
        raise RiccatiError(msg)
    return 0.5 * (Pt + Pt.T)


def scipy_solve(A, B, Q, r, rho, L) -> np.ndarray:
    """The same solution through scipy.linalg.solve_continuous_are on the extended input [B L]
    (for comparison; unchecked as schur_solve)."""
    m, p = B.shape[1], L.shape[1]
    B_ext = np.hstack([B, L])
    R_ext = np.diag(np.concatenate([np.full(m, r / 2.0), np.full(p, -rho * rho)]))
    try:
        P = scipy.linalg.solve_continuous_are(A, B_ext, Q, R_ext)
    except (np.linalg.LinAlgError, ValueError) as exc:
        msg = f'scipy.linalg.solve_continuous_are failed: {exc}'
        raise RiccatiError(msg) from None
    return 0.5 * (P + P.T)


def riccati_residual(P, A, B, Q, r, rho, L=None) -> float:
    """Largest absolute entry of A'P + PA + Q - P S P, relative to max(1, |Q|)."""
    A, B, Q, r, rho, L = _coerce(A, B, Q, r, rho, L)
    P = np.asarray(P, dtype=float)
    R = A.T @ P + P @ A + Q - P @ coupling_matrix(B, r, rho, L) @ P
    return float(np.abs(R).max() / max(1.0, float(np.abs(Q).max())))


def min_attenuation(A, B, Q, r, L=None, *, rho_max: float = 1e4, rel_tol: float = 1e-4) -> float:
    """The minimal attenuation level rho*: the smallest rho with a stabilising SPD solution.

    Bisection on rho in (0, rho_max]; raises RiccatiError if even rho_max has no solution
    (A, B not stabilisable).
    """
    A, B, Q, r, _, L = _coerce(A, B, Q, r, 1.0, L)
    rho_max = positive_scalar('rho_max', rho_max)

    def solvable(rho: float) -> bool:
        try:
            solve_hinf_riccati(A, B, Q, r, rho, L)
        except RiccatiError:
            return False
        return True

    if not solvable(rho_max):
        msg = f'no stabilising solution even at rho = {rho_max}'
        raise RiccatiError(msg)
    lo, hi = 0.0, rho_max
    # Shrink hi geometrically first: rho* is usually orders of magnitude below rho_max.
    while hi > 1e-6 and solvable(hi / 2.0):
        hi /= 2.0
    lo = hi / 2.0
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if solvable(mid):
            hi = mid
        else:
            lo = mid
    return hi


class LyapunovOperator:
    """The Lyapunov map X -> Acl'X + X Acl of symmetric n x n X in its m = n(n+1)/2 upper-triangle
    unknowns: the index maps the compiled Newton steps build each run's m x m system from."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.rows, self.cols = (np.ascontiguousarray(i, dtype=np.int64) for i in np.triu_indices(n))
        self.size = len(self.rows)
        self.position = np.empty((n, n), dtype=np.int64)  # the unknown of entry (k, l), symmetric
        self.position[self.rows, self.cols] = np.arange(self.size)
        self.position[self.cols, self.rows] = np.arange(self.size)

    def system(self, Acl: np.ndarray) -> np.ndarray:
        """The m x m linear system of one Acl (n x n) in the upper-triangle unknowns."""
        return _lyapunov_system(np.ascontiguousarray(Acl, dtype=float), self.rows, self.cols, self.position)


#: Accept a Newton iterate when max |A'P + PA + Q - PSP| / max(1, max |Q|) is below this. Then P is
#: within 1e-9 (relative) of the Schur solution (tests/uav_payload_control/test_riccati.py).
NEWTON_RESIDUAL_TOL = 1e-11
#: A warm start more than this far (relative) from the solution is not continued: Schur instead.
NEWTON_MAX_STEP = 0.5


#: Chord steps (an earlier step's Lyapunov system, inverted once, applied to this step's residual) go
#: on while each cuts a run's residual by this factor at least; a run where one does not goes on with
#: Newton's steps, whose inverted system then replaces the one it had.
CHORD_RATE = 0.25
CHORD_ITERATIONS = 8


def newton_kleinman_batch(A: np.ndarray, S: np.ndarray, Q: np.ndarray, P0: np.ndarray, operator: LyapunovOperator,
                          *, inverse: np.ndarray | None = None,
                          max_iterations: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Many Riccati equations A'P + PA + Q - P S P = 0 at once, by Newton's method from the warm
    starts P0 (e.g. each run's solution of the step before), in correction form:

        (A - S P_k)' D + D (A - S P_k) = -(A'P_k + P_k A + Q - P_k S P_k),   P_k+1 = P_k + D

    A, S, P0: (R, n, n); Q: (n, n). inverse: None, or (R, m, m) with m = n(n+1)/2, each run's inverted
    Lyapunov system (LyapunovOperator.system) of an earlier step, transposed (rows of NaN: none yet),
    updated in place. With it a run first takes chord steps, D = inverse @ -residual (a product instead of a
    solve, the system changing little from one sampling period to the next), while they converge by
    CHORD_RATE; then at most max_iterations Newton steps, each followed by chord steps with the system it
    inverted, which is kept for the next call.
    Returns (P, converged (R,) bool, steps (R,): chord and Newton steps). A run converges when its
    residual is below NEWTON_RESIDUAL_TOL within the steps and it stays within NEWTON_MAX_STEP
    (relative) of its warm start: the continuation of the warm start's solution, not a jump to another
    one. Converged P are symmetric; the caller solves the rest with schur_solve and checks SPD.
    Compiled (numba): the residuals and the chord steps of all runs side by side, a run's steps ending
    when it has converged; Newton's steps run by run.
    """
    runs, n = len(A), operator.n
    if inverse is None:  # Newton's steps only, their inverses not kept
        inverse = np.full((runs, operator.size, operator.size), np.nan)
    P = np.empty((runs, n, n))
    converged = np.zeros(runs, dtype=np.bool_)
    iterations = np.zeros(runs, dtype=np.int64)
    _newton_runs(np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(S, dtype=float),
                 np.ascontiguousarray(Q, dtype=float), np.ascontiguousarray(P0, dtype=float), inverse,
                 operator.rows, operator.cols, operator.position, max(1.0, float(np.abs(Q).max())), max_iterations,
                 P, converged, iterations)
    return P, converged, iterations


# The compiled functions below spell copies out as loops: numba's slice assignments of strided arrays
# compile to far more code (seconds of compile time each) than they save.

@numba.njit(cache=True)
def _copy_lane(src, i, dst, j):
    """dst[:, :, j] = src[:, :, i]."""
    for a in range(src.shape[0]):
        for b in range(src.shape[1]):
            dst[a, b, j] = src[a, b, i]


@numba.njit(cache=True)
def _moved(p, lane, p0, r):
    """How far p[:, :, lane] is from its warm start p0[r], relative to its largest entry."""
    change = largest = 0.0
    for i in range(p.shape[0]):
        for j in range(p.shape[1]):
            change = max(change, abs(p[i, j, lane] - p0[r, i, j]))
            largest = max(largest, abs(p[i, j, lane]))
    return change / max(largest, 1e-300) if np.isfinite(change) else np.inf


@numba.njit(cache=True)
def _unlane(p, r, P):
    """P[r] = p[:, :, r]."""
    for i in range(p.shape[0]):
        for j in range(p.shape[1]):
            P[r, i, j] = p[i, j, r]


@numba.njit(cache=True)
def _lyapunov_system(acl, rows, cols, position):
    """The m x m matrix of X -> Acl'X + X Acl in the upper-triangle unknowns: equation (i, j) is
    sum_k Acl[k, i] X[k, j] + X[i, k] Acl[k, j]."""
    n, m = acl.shape[0], len(rows)
    system = np.zeros((m, m))
    for e in range(m):
        i, j = rows[e], cols[e]
        for k in range(n):
            system[e, position[k, j]] += acl[k, i]
            system[e, position[i, k]] += acl[k, j]
    return system


@numba.njit(cache=True)
def _lanes(X, runs):
    """X[runs] (R, n, n) as (n, n, R): the runs side by side in the innermost axis, where the compiled
    loops work on all of them at once."""
    n = X.shape[1]
    out = np.empty((n, n, len(runs)))
    for lane in range(len(runs)):
        for i in range(n):
            for j in range(n):
                out[i, j, lane] = X[runs[lane], i, j]
    return out


def compile_kernels() -> None:
    """Compile the batched Newton-Kleinman steps now (about 8 s), or load them from numba's cache in
    `__pycache__`: make's set-up runs it, so that the first batch a campaign or a test flies does not
    compile them, in every process at once."""
    A = np.array([[[0.0, 1.0], [0.0, 0.0]]] * 2)  # a double integrator, B = (0, 1)'
    S = np.array([[[0.0, 0.0], [0.0, 1.0]]] * 2)
    operator = LyapunovOperator(2)
    newton_kleinman_batch(A, S, np.eye(2), np.array([np.eye(2)] * 2), operator,
                          inverse=np.full((2, operator.size, operator.size), np.nan))


@numba.njit(cache=True)
def _residual_lanes(A, S, Q, P, out, size, scale):
    """A'P + PA + Q - PSP of symmetric P, the runs side by side ((n, n, R) each; Q (n, n)) into out, and
    each run's largest absolute entry / scale into size (R,) (inf where one is not finite)."""
    n, lanes = A.shape[0], A.shape[2]
    pa, ps = np.zeros((n, n, lanes)), np.zeros((n, n, lanes))
    for i in range(n):
        for j in range(n):
            for k in range(n):
                for lane in range(lanes):
                    pa[i, j, lane] += P[i, k, lane] * A[k, j, lane]
                    ps[i, j, lane] += P[i, k, lane] * S[k, j, lane]
    for lane in range(lanes):
        size[lane] = 0.0
    for i in range(n):
        for j in range(i, n):
            for lane in range(lanes):
                out[i, j, lane] = Q[i, j] + pa[i, j, lane] + pa[j, i, lane]
            for k in range(n):
                for lane in range(lanes):
                    out[i, j, lane] -= ps[i, k, lane] * P[k, j, lane]
            for lane in range(lanes):
                out[j, i, lane] = out[i, j, lane]
                value = abs(out[i, j, lane]) / scale
                if not value <= size[lane]:
                    size[lane] = value if value == value else np.inf


@numba.njit(cache=True)
def _chord_step(p, res, inverse_t, lane, r, rows, cols, rhs, d, new, into):
    """new[:, :, into] = P + D of the lane's P and residual, D = inverse @ -upper(res) with run r's
    inverse (stored transposed); rhs, d: buffers (m,)."""
    m = len(rows)
    for e in range(m):
        rhs[e] = -res[rows[e], cols[e], lane]
    for e in range(m):
        d[e] = 0.0
    for f in range(m):
        c = rhs[f]
        for e in range(m):
            d[e] += inverse_t[r, f, e] * c
    _copy_lane(p, lane, new, into)
    for e in range(m):
        new[rows[e], cols[e], into] += d[e]
        if rows[e] != cols[e]:
            new[cols[e], rows[e], into] += d[e]


@numba.njit(cache=True)
def _chord_lanes(A, S, Q, p, res, size, inverse, runs, rows, cols, scale, steps):
    """The chord steps of runs (whose P, residuals and sizes are p, res (n, n, R), size (R,)), side by
    side and in place; steps (R,) counts each run's, taken or tried. Returns which converged (R,)."""
    lanes, m = len(runs), len(rows)
    a, s = _lanes(A, runs), _lanes(S, runs)
    new, new_res, new_size = p.copy(), np.empty_like(res), np.empty(lanes)
    rhs, d = np.empty(m), np.empty(m)
    going, done = np.ones(lanes, dtype=np.bool_), np.zeros(lanes, dtype=np.bool_)
    for _ in range(CHORD_ITERATIONS):
        if not going.any():
            break
        for lane in range(lanes):
            if going[lane]:
                _chord_step(p, res, inverse, lane, runs[lane], rows, cols, rhs, d, new, lane)
        _residual_lanes(a, s, Q, new, new_res, new_size, scale)
        for lane in range(lanes):
            if not going[lane]:
                continue
            steps[lane] += 1
            # a step that does not cut the residual by CHORD_RATE is not taken
            if not new_size[lane] <= CHORD_RATE * size[lane]:
                going[lane] = False
                _copy_lane(p, lane, new, lane)
                continue
            _copy_lane(new, lane, p, lane)
            _copy_lane(new_res, lane, res, lane)
            size[lane] = new_size[lane]
            if size[lane] < NEWTON_RESIDUAL_TOL:
                done[lane], going[lane] = True, False
    return done


@numba.njit(cache=True)
def _newton(A, S, Q, P0, p, res, inverse, r, rows, cols, position, scale, max_iterations):
    """Newton's steps of run r from (p, res)[:, :, r] (the lanes' arrays), in place: (steps, converged);
    its inverted system into inverse[r] (transposed, as the chord steps read it). After each Newton step,
    chord steps with the system it inverted, while they converge by CHORD_RATE: an inverse costs as
    much as about a hundred of them."""
    n, m = A.shape[1], len(rows)
    this = np.array([r])
    a, s = _lanes(A, this), _lanes(S, this)
    acl, rhs, d = np.empty((n, n)), np.empty(m), np.empty(m)
    new, new_res, size, tried = np.empty((n, n, 1)), np.empty((n, n, 1)), np.empty(1), np.empty(1)
    steps = 0
    for _ in range(max_iterations):
        for i in range(n):
            for j in range(n):
                acc = A[r, i, j]
                for k in range(n):
                    acc -= S[r, i, k] * p[k, j, r]
                acl[i, j] = acc
        try:
            factor = np.linalg.inv(_lyapunov_system(acl, rows, cols, position))  # LAPACK: 3x a loop's speed
        except Exception:  # noqa: BLE001 (numba raises numpy's LinAlgError as Exception): singular, Schur's
            return steps, False
        for e in range(m):
            for f in range(m):
                inverse[r, e, f] = factor[f, e]
        _chord_step(p, res, inverse, r, r, rows, cols, rhs, d, new, 0)
        _residual_lanes(a, s, Q, new, new_res, size, scale)
        _copy_lane(new, 0, p, r)
        _copy_lane(new_res, 0, res, r)
        steps += 1
        near = _moved(p, r, P0, r) < NEWTON_MAX_STEP
        if size[0] < NEWTON_RESIDUAL_TOL and near:
            return steps, True
        if not (near and np.isfinite(size[0])):
            return steps, False
        for _ in range(CHORD_ITERATIONS):
            _chord_step(p, res, inverse, r, r, rows, cols, rhs, d, new, 0)
            _residual_lanes(a, s, Q, new, new_res, tried, scale)
            steps += 1
            if not tried[0] <= CHORD_RATE * size[0]:  # not taken: the next Newton step goes on from p
                break
            _copy_lane(new, 0, p, r)
            _copy_lane(new_res, 0, res, r)
            size[0] = tried[0]
            if size[0] < NEWTON_RESIDUAL_TOL:
                return steps, _moved(p, r, P0, r) < NEWTON_MAX_STEP
    return steps, False


@numba.njit(cache=True)
def _newton_runs(A, S, Q, P0, inverse, rows, cols, position, scale, max_iterations, P, converged, iterations):
    """newton_kleinman_batch's runs, written into P, converged and iterations: the warm starts' residuals
    and the chord steps of all runs side by side, then Newton's steps run by run where they are needed."""
    R = len(A)
    everyone = np.arange(R)
    p, res, size = _lanes(P0, everyone), np.empty((A.shape[1], A.shape[1], R)), np.empty(R)
    _residual_lanes(_lanes(A, everyone), _lanes(S, everyone), Q, p, res, size, scale)
    chord = np.zeros(R, dtype=np.bool_)
    for r in range(R):
        converged[r] = size[r] < NEWTON_RESIDUAL_TOL  # the warm start solves this step already
        chord[r] = not converged[r] and np.isfinite(size[r]) and np.isfinite(inverse[r, 0, 0])
    runs = np.flatnonzero(chord)
    if len(runs):
        n = p.shape[0]
        cp, cres, csize = np.empty((n, n, len(runs))), np.empty((n, n, len(runs))), np.empty(len(runs))
        for lane in range(len(runs)):
            _copy_lane(p, runs[lane], cp, lane)
            _copy_lane(res, runs[lane], cres, lane)
            csize[lane] = size[runs[lane]]
        steps = np.zeros(len(runs), dtype=np.int64)
        done = _chord_lanes(A, S, Q, cp, cres, csize, inverse, runs, rows, cols, scale, steps)
        for lane in range(len(runs)):
            r = runs[lane]
            iterations[r] += steps[lane]
            # the continuation of the warm start's solution (as in Newton's steps), checked at the end: a run
            # that left it goes on from where it began
            if _moved(cp, lane, P0, r) < NEWTON_MAX_STEP:
                _copy_lane(cp, lane, p, r)
                _copy_lane(cres, lane, res, r)
                size[r], converged[r] = csize[lane], done[lane]
    for r in range(R):
        _unlane(p, r, P)
        if converged[r] or not np.isfinite(size[r]):
            continue
        steps, converged[r] = _newton(A, S, Q, P0, p, res, inverse, r, rows, cols, position, scale, max_iterations)
        _unlane(p, r, P)
        iterations[r] += steps
