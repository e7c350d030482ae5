"""The H-infinity algebraic Riccati equation of the seed paper.

    A'P + PA + Q - P ((2/r) B B' - (1/rho^2) L L') P = 0

solved through the stable invariant subspace of the Hamiltonian
[[A, -S], [-Q, -A']], S = (2/r) B B' - rho^-2 L L', by an ordered real Schur form.
Below the minimal attenuation level rho* a matrix still comes out of any solver but
it is indefinite or not stabilising; this module checks and raises instead.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse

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
    """The Lyapunov map X -> Acl'X + X Acl of symmetric X, many at once: the n(n+1)/2 unknowns of the upper
    triangle as one matrix per Acl (system), built by a fixed sparse map (no Kronecker
    products at run time)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._rows, self._cols = np.triu_indices(n)
        size = len(self._rows)
        position = {}
        for m, (k, l) in enumerate(zip(self._rows, self._cols)):
            position[k, l] = position[l, k] = m
        rows, sources = [], []
        for eq, (i, j) in enumerate(zip(self._rows, self._cols)):
            # (Acl' X)_ij = sum_k Acl'_ik X_kj and (X Acl)_ij = sum_k X_ik Acl'_jk
            for k in range(n):
                rows.append(eq * size + position[k, j])
                sources.append(i * n + k)
                rows.append(eq * size + position[i, k])
                sources.append(j * n + k)
        self.size = size
        self._map_t = scipy.sparse.csr_matrix((np.ones(len(rows)), (rows, sources)), shape=(size * size, n * n))

    def system(self, Acl: np.ndarray) -> np.ndarray:
        """The (R, m, m) linear systems of Acl (R, n, n) in the m = n(n+1)/2 upper-triangle unknowns."""
        runs = len(Acl)
        acl_t = np.swapaxes(Acl, 1, 2).reshape(runs, -1)
        return (self._map_t @ acl_t.T).T.reshape(runs, self.size, self.size)

    def upper(self, X: np.ndarray) -> np.ndarray:
        """The (R, m) upper triangles of symmetric X (R, n, n)."""
        return X[:, self._rows, self._cols]

    def symmetric(self, s: np.ndarray) -> np.ndarray:
        """The symmetric (R, n, n) of upper triangles s (R, m)."""
        X = np.empty((len(s), self.n, self.n))
        X[:, self._rows, self._cols] = s
        X[:, self._cols, self._rows] = s
        return X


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
    Lyapunov system (LyapunovOperator.system) of an earlier step (rows of NaN: none yet), updated in
    place. With it a run first takes chord steps, D = inverse @ -residual (a product instead of a
    solve, the system changing little from one sampling period to the next), while they converge by
    CHORD_RATE; then Newton steps, whose inverted systems are kept for the next call.
    Returns (P, converged (R,) bool, steps (R,): chord and Newton steps). A run converges when its
    residual is below NEWTON_RESIDUAL_TOL within the steps and it stays within NEWTON_MAX_STEP
    (relative) of its warm start: the continuation of the warm start's solution, not a jump to another
    one. Converged P are symmetric; the caller solves the rest with schur_solve and checks SPD.
    """
    runs = len(A)
    P = P0.copy()
    converged = np.zeros(runs, dtype=bool)
    iterations = np.zeros(runs, dtype=int)
    scale = max(1.0, float(np.abs(Q).max()))
    residual = _riccati_residuals(A, S, Q, P)
    size = np.abs(residual).max(axis=(1, 2)) / scale
    converged[:] = size < NEWTON_RESIDUAL_TOL  # the warm start solves this step already
    todo = np.flatnonzero(~converged & np.isfinite(size))
    if inverse is not None and len(todo):
        todo = _chord_steps(A, S, Q, P0, P, residual, size, inverse, todo, converged, iterations, operator, scale)
    for _ in range(max_iterations):
        if len(todo) == 0:
            break
        a, s, p = A[todo], S[todo], P[todo]
        system = operator.system(a - s @ p)
        try:  # the inverse where the chord steps of the next call use it, else a solve (2.4x cheaper)
            step = np.linalg.inv(system) if inverse is not None else system
            keep = _correct(step, a, s, Q, P0[todo], p, operator, scale, residual, size, todo, converged, iterations,
                            P, solve=inverse is None)
        except np.linalg.LinAlgError:
            break  # a singular step somewhere: leave those that remain to the Schur solve
        if inverse is not None:
            inverse[todo] = step
        todo = todo[keep]
    return P, converged, iterations


def _riccati_residuals(A, S, Q, P) -> np.ndarray:
    """A'P + PA + Q - PSP of symmetric P (R, n, n): A'P is (PA)', one product fewer."""
    PA = P @ A
    return PA + np.swapaxes(PA, 1, 2) + Q - (P @ S) @ P


def _moved(P: np.ndarray, P0: np.ndarray) -> np.ndarray:
    """How far each P (R, n, n) is from its warm start P0, relative to its largest entry (R,)."""
    return np.abs(P - P0).max(axis=(1, 2)) / np.maximum(np.abs(P).max(axis=(1, 2)), 1e-300)


def _correct(step, a, s, Q, p0, p, operator, scale, residual, size, todo, converged, iterations, P, *,
             solve: bool = False) -> np.ndarray:
    """One correction D = step @ -residual (solve: step^-1 @ -residual, LinAlgError if singular) of the runs
    todo, written into P, residual, size, converged and iterations; returns which of todo go on (not
    converged, near their warm start, finite)."""
    rhs = -operator.upper(residual[todo])[..., None]
    new = p + operator.symmetric((np.linalg.solve(step, rhs) if solve else step @ rhs)[..., 0])
    iterations[todo] += 1
    res = _riccati_residuals(a, s, Q, new)
    new_size = np.abs(res).max(axis=(1, 2)) / scale
    moved = _moved(new, p0)
    P[todo], residual[todo], size[todo] = new, res, new_size
    near = moved < NEWTON_MAX_STEP
    done = (new_size < NEWTON_RESIDUAL_TOL) & near
    converged[todo[done]] = True
    return ~done & near & np.isfinite(new_size)


def _chord_steps(A, S, Q, P0, P, residual, size, inverse, todo, converged, iterations, operator, scale) -> np.ndarray:
    """The chord steps of the runs todo that have an inverse, written into P, residual, size, converged
    and iterations; returns the runs left for Newton's steps. The runs are gathered once and stepped
    together (a run that has converged or left keeps its value), cheaper than gathering each step."""
    has = np.isfinite(inverse[todo, 0, 0])
    chord = todo[has]
    a, s, inv, p0 = A[chord], S[chord], inverse[chord], P0[chord]
    p, res, before = P[chord], residual[chord], size[chord]
    going = np.ones(len(chord), dtype=bool)
    done = np.zeros(len(chord), dtype=bool)
    steps = np.zeros(len(chord), dtype=int)
    for _ in range(CHORD_ITERATIONS):
        if not going.any():
            break
        new = p + operator.symmetric((inv @ -operator.upper(res)[..., None])[..., 0])
        new_res = _riccati_residuals(a, s, Q, new)
        new_size = np.abs(new_res).max(axis=(1, 2)) / scale
        # a step that does not cut the residual by CHORD_RATE is not taken
        taken = going & (new_size <= CHORD_RATE * before)
        steps += going
        p[taken], res[taken], before[taken] = new[taken], new_res[taken], new_size[taken]
        done |= taken & (new_size < NEWTON_RESIDUAL_TOL)
        going = taken & ~done
    # the continuation of the warm start's solution (as in Newton's steps), checked once at the end: a run
    # that left it is back where it began, for Newton's steps
    far = _moved(p, p0) >= NEWTON_MAX_STEP
    done &= ~far
    p[far], res[far], before[far] = P[chord[far]], residual[chord[far]], size[chord[far]]
    P[chord], residual[chord], size[chord] = p, res, before
    converged[chord[done]] = True
    iterations[chord] += steps
    return np.sort(np.concatenate([todo[~has], chord[~done]]))
