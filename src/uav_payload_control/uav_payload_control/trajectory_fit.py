"""The fit of a trajectory's points: a degree-7 penalised spline (a P-spline) on a fixed knot grid.

Why not interpolation: a spline through every point puts a knot at every point, and what it cannot
follow (the end conditions, a point off the smooth path) it bends into one knot interval, so its
derivatives 4..6, which the roll torque needs, grow as the points get denser (1/h^k). Here the knots
are KNOT_SPACING_S apart whatever the points, and the fit minimises

    sum_i |p(t_i) - y_i|^2 + lam * integral |p''''(t)|^2 dt,   lam = max(n / T, 1 Hz) / w^8

(n points over T seconds, w the reference filter's corner frequency): a low-pass of order 8 at w on
the points, the same for every sampling (lam grows with the density, as the data term does), and the
minimum-snap curve between points that are far apart. It starts from the current reference (value and
derivatives 1..3, exactly, by Lagrange multipliers), so the reference continues without a jump, and
it ends at rest at the last point a little after it (derivatives 1..6 zero,
exactly): a stop the penalty makes smooth. The normal equations are banded: the cost is linear in
the number of points and of knots.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.interpolate
import scipy.linalg
import scipy.sparse

DEGREE = 7
#: s between knots (at most: the span is divided evenly): fine enough for anything below the reference filter's corner (w = 12 rad/s:
#: a period of 0.52 s spans ten knots), coarse enough to keep the system small.
KNOT_SPACING_S = 0.05
#: derivatives 0..CONTINUED of the current reference are continued exactly. Not 4..6: a path that
#: starts with a snap of its own (most do: a ramp that is not C4) would have to build it up between
#: the first points, a spike in the torque that grows with their density.
CONTINUED = 3
#: derivatives 1..AT_REST are zero at the end of the stop after the last point: the reference flies
#: on at rest with everything continuous.
AT_REST = 6
PENALTY_ORDER = 4
MAX_CORNER_RAD_S = math.pi / (2.0 * KNOT_SPACING_S)
#: s: the shortest stop after the last point
MIN_REST_S = 2.0


class FitError(ValueError):
    """The points cannot be fitted (too few, or a singular system)."""


class PathFit:
    """The fitted path: p(t) and its derivatives for t in [0, end_s] (a (2,) value a time)."""

    def __init__(self, spline: scipy.interpolate.BSpline, end_s: float) -> None:
        self.spline, self.end_s = spline, end_s

    def derivatives(self, times_s: np.ndarray, orders: int) -> np.ndarray:
        """(orders + 1, len(times), 2): p and its derivatives up to `orders` at times_s."""
        times = np.asarray(times_s, dtype=float)
        return np.stack([self.spline(times, nu=n) if n <= DEGREE else np.zeros((len(times), 2))
                         for n in range(orders + 1)])


def _banded_upper(matrix: scipy.sparse.spmatrix, bandwidth: int) -> np.ndarray:
    """A symmetric sparse matrix in solveh_banded's upper form (bandwidth + 1, N)."""
    n = matrix.shape[0]
    out = np.zeros((bandwidth + 1, n))
    dia = scipy.sparse.dia_matrix(matrix)
    for offset, row in zip(dia.offsets, dia.data):
        if 0 <= offset <= bandwidth:
            # dia_matrix stores diagonal `offset` at columns offset..n-1 of its row
            out[bandwidth - offset, offset:] = row[offset:]
    return out


def _snap_penalty(knots: np.ndarray) -> scipy.sparse.csr_matrix:
    """The matrix S with c'Sc = the integral of the squared 4th derivative of the degree-7 spline with
    coefficients c: that derivative is the degree-3 spline of the coefficients D c (D: four
    differences of the coefficients over their knots), and S = D' G D with G the degree-3 basis'
    Gram matrix (Gauss-Legendre with 4 nodes: exact for its degree-6 products)."""
    difference = scipy.sparse.identity(len(knots) - DEGREE - 1, format='csr')
    for degree in range(DEGREE, DEGREE - PENALTY_ORDER, -1):
        inner = knots[DEGREE - degree:len(knots) - (DEGREE - degree)]
        size = len(inner) - degree - 1
        spans = inner[degree + 1:degree + size] - inner[1:size]
        step = scipy.sparse.diags([-degree / spans, degree / spans], [0, 1], shape=(size - 1, size))
        difference = step @ difference
    low = knots[PENALTY_ORDER:len(knots) - PENALTY_ORDER]
    nodes, weights = np.polynomial.legendre.leggauss(PENALTY_ORDER)
    edges = np.unique(low)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * np.diff(edges)
    points = (mid[:, None] + half[:, None] * nodes[None]).ravel()
    basis = scipy.interpolate.BSpline.design_matrix(points, low, DEGREE - PENALTY_ORDER)
    gram = basis.T @ scipy.sparse.diags((half[:, None] * weights[None]).ravel()) @ basis
    return (difference.T @ gram @ difference).tocsr()


def _end_rows(knots: np.ndarray, at_start: bool, orders: int) -> np.ndarray:
    """(orders + 1, DEGREE + 1): h^k times the k-th derivative, k = 0..orders, of the DEGREE + 1 basis
    functions alive at the start (or the end) of clamped knots; h^k keeps the rows comparable."""
    local_knots = knots[:2 * DEGREE + 2] if at_start else knots[-(2 * DEGREE + 2):]
    h = float(np.diff(np.unique(local_knots))[0 if at_start else -1])
    local = scipy.interpolate.BSpline(local_knots, np.eye(DEGREE + 1), DEGREE)
    where = local_knots[0] if at_start else local_knots[-1]
    return np.array([h ** order * local(where, nu=order) for order in range(orders + 1)])


def rest_time_s(times: np.ndarray, points: np.ndarray, max_acceleration_m_s2: float) -> float:
    """How long the fit takes to stop at the last point after it: MIN_REST_S, or longer for a path that
    ends moving (about 2.5 v / a_max, which keeps the stop's deceleration within a_max)."""
    if len(times) < 2:
        return MIN_REST_S
    speed = float(np.hypot(*(points[-1] - points[-2])) / (times[-1] - times[-2]))
    return max(MIN_REST_S, 2.5 * speed / max_acceleration_m_s2)


def fit_path(times_s, points, start: np.ndarray, smoothing_rad_s: float, rest_s: float = 1.0) -> PathFit:
    """Fit the points (n, 2) at times_s (n,) > 0 (increasing), from t = 0 at start (CONTINUED + 1, 2):
    the current reference's value and derivatives 1..3, exactly; and to rest at the last point
    rest_s after it (every derivative 1..6 zero there, exactly). smoothing_rad_s: the corner of the
    fit's low-pass (rad/s). The fit spans [0, times[-1] + rest_s]."""
    times = np.asarray(times_s, dtype=float)
    pts = np.asarray(points, dtype=float)
    n = len(times)
    end = float(times[-1]) + rest_s
    intervals = max(int(math.ceil(end / KNOT_SPACING_S - 1e-9)), 2 * DEGREE)
    # clamped at both ends (no basis function lives outside [0, end], so nothing there is left to
    # the penalty alone), uniform inside
    knots = np.concatenate([np.zeros(DEGREE), np.linspace(0.0, end, intervals + 1), np.full(DEGREE, end)])
    size = len(knots) - DEGREE - 1
    design = scipy.interpolate.BSpline.design_matrix(times, knots, DEGREE)
    rows = CONTINUED + 1
    constraints = np.zeros((rows + AT_REST + 1, size))
    constraints[:rows, :DEGREE + 1] = _end_rows(knots, True, CONTINUED)
    constraints[rows:, -(DEGREE + 1):] = _end_rows(knots, False, AT_REST)
    h = end / intervals
    targets = np.zeros((rows + AT_REST + 1, 2))
    targets[:rows] = start[:rows] * (h ** np.arange(rows))[:, None]
    targets[rows] = pts[-1]
    # the corner at most what the knots resolve; at least a point a second in the weight, so that
    # sparse points keep the system well conditioned (between them the snap is small anyway)
    corner = min(smoothing_rad_s, MAX_CORNER_RAD_S)
    lam = max(n / float(times[-1]), 1.0) / corner ** 8
    normal = (design.T @ design + lam * _snap_penalty(knots)).tocsr()
    # adding mu C'C does not change the constrained solution, and makes the matrix definite however
    # few the points (the penalty's null space, the cubics, is fixed by the constraints)
    mu = max(float(normal.diagonal().max()), 1.0)
    normal = normal + scipy.sparse.csr_matrix(mu * constraints.T @ constraints)
    banded = _banded_upper(normal, DEGREE)
    rhs = np.concatenate([design.T @ pts + mu * constraints.T @ targets, constraints.T], axis=1)
    try:
        solved = scipy.linalg.solveh_banded(banded, rhs, check_finite=False)
        free, towards = solved[:, :2], solved[:, 2:]
        # the Lagrange multipliers that make C c = targets exactly
        multipliers = np.linalg.solve(constraints @ towards, constraints @ free - targets)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise FitError(f'no smooth fit of the points: {exc}') from None
    coefficients = free - towards @ multipliers
    return PathFit(scipy.interpolate.BSpline(knots, coefficients, DEGREE), end)
