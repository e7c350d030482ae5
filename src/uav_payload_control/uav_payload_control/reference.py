"""The reference generator between the setpoint and the control law: smooth payload trajectories
within speed and acceleration limits, with the state and input feedforward (x_d(t), u_d(t)) that
the dynamics admit, by the flat map (uav_payload_core.flatness; docs/flatness.md).

- A setpoint becomes a shaped move. A rate-limited input q(t) goes from the current reference to the
  target with bang-coast-bang acceleration (|q''| <= a_max, |q'| <= v_max, each axis scaled so the
  vector norms hold), and an order-5 low-pass (s + w)^-5 smooths it into the payload reference p(t).
  The filter's impulse response is positive with unit area, so |p'| <= v_max and |p''| <= a_max
  hold exactly, and p is continuous to its 6th derivative (q is continuous to its 1st): tau needs
  p^(6). A new setpoint replans q from the filter's state: no jump, whatever the reference was doing.
- A trajectory (times, points) becomes a degree-7 penalised spline on a fixed knot grid
  (trajectory_fit.py), continuous to the 6th derivative, starting with the current reference's
  derivatives 1..3, and coming to rest at the last point (2 s after it, longer for a path that ends
  moving). Its derivatives are those of the path seen through a low-pass at the filter's corner,
  whatever the sampling (0.02 s or 2 s); refused, with the reason, if it misses a point by more than
  FIT_TOLERANCE_M, or if the path needs more than the limits or leaves the envelope.
- mode 'step': the setpoint itself, at rest, with the equilibrium input: the paper's law.
- target 'uav': the setpoint places the UAV (the payload goes to l below it; along the way the
  payload follows the UAV's path shifted by l, so the UAV leads it by l sin(theta)); 'payload': the
  payload itself.

Everything is tabulated on the control step grid when it is set (a few ms; a trajectory of 1,000
points about 9 ms, in the node's fitting process), so a control step only looks the reference up.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from uav_payload_core.checks import positive_scalar
from uav_payload_core.flatness import ORDER, flat_state_and_input
from uav_payload_core.layout import N_STATES, Y, Z
from uav_payload_core.model import Params, check_inputs, equilibrium_input

from .trajectory_fit import CONTINUED, FitError, fit_path, rest_time_s

MODES = ('shaped', 'step')
TARGETS = ('uav', 'payload')
FILTER_ORDER = 5
SPLINE_DEGREE = 7
#: When a shaped move is over: the reference within this of the target (relative to max(1 m, |target|)),
#: and each derivative below it on the filter's own scale w^k (m/s^k): about the rounding of the filter.
AT_REST = 1e-12
MAX_TABLE_S = 600.0
#: a shaped move checks whether it has come to rest every this many steps, and steps between the checks in one
#: product where the input does not switch
REST_CHECK_STEPS = 20
#: the most points a trajectory may have: its fit and table take about 14 ms here (make bench)
MAX_TRAJECTORY_POINTS = 10_000
#: m: a trajectory whose points the fit misses by more than this is not a smooth path, and is refused
FIT_TOLERANCE_M = 0.01


class TrajectoryError(ValueError):
    """A trajectory or setpoint cannot be flown: why, in one line."""


@dataclass(frozen=True)
class MoveLimits:
    """Speed (m/s) and acceleration (m/s^2) of the payload reference, and the reference filter's
    corner frequency (rad/s): higher is a sharper, quicker move with larger roll feedforward."""

    max_speed_m_s: float = 1.0
    max_acceleration_m_s2: float = 0.5
    smoothing_rad_s: float = 12.0

    def __post_init__(self) -> None:
        for name in ('max_speed_m_s', 'max_acceleration_m_s2', 'smoothing_rad_s'):
            positive_scalar(name, getattr(self, name))


def _bang_coast_bang(q0: float, v0: float, q1: float, v_max: float, a_max: float) -> list[tuple[float, float]]:
    """(duration s, acceleration) segments that take q from (q0, v0) to rest at q1 as fast as
    |q'| <= v_max, |q''| <= a_max allow: towards the goal at +-a_max, maybe coasting at v_max, then
    stopping at -+a_max."""
    d = q1 - q0
    if abs(d) < 1e-12 and abs(v0) < 1e-12:
        return []
    stop = v0 * abs(v0) / (2.0 * a_max)  # where v0 stops at full deceleration
    if abs(d - stop) < 1e-12 and abs(v0) <= v_max:
        return [(abs(v0) / a_max, -math.copysign(a_max, v0))]
    sigma = 1.0 if d > stop else -1.0
    dd, v = sigma * d, sigma * v0  # in the direction of travel: dd > 0
    peak = math.sqrt(max((2.0 * a_max * dd + v * v) / 2.0, 0.0))
    coast = 0.0
    if peak > v_max:
        peak = v_max
        first = (peak * peak - v * v) / (2.0 * a_max) if peak >= v else (v * v - peak * peak) / (2.0 * a_max)
        coast = max(0.0, (dd - first - peak * peak / (2.0 * a_max)) / peak)
    segments = []
    if abs(peak - v) > 1e-12:
        segments.append((abs(peak - v) / a_max, sigma * math.copysign(a_max, peak - v)))
    if coast > 0.0:
        segments.append((coast, 0.0))
    segments.append((peak / a_max, -sigma * a_max))
    return segments


class _Filter:
    """The order-5 reference filter and the input's double integrator, per axis, exactly discretised.
    State (8, 2): p, p', p'', p''', p'''', q, q', and q'' (held over a segment)."""

    def __init__(self, w: float) -> None:
        self.w = w
        c = [math.comb(FILTER_ORDER, k) * w ** (FILTER_ORDER - k) for k in range(FILTER_ORDER)]
        self.c = np.array(c)  # (s + w)^5 = s^5 + c4 s^4 + ... + c0
        F = np.zeros((8, 8))
        for k in range(4):
            F[k, k + 1] = 1.0
        F[4, :5] = -self.c
        F[4, 5] = w ** FILTER_ORDER
        F[5, 6] = F[6, 7] = 1.0
        self.F = F
        self._cache: dict[float, np.ndarray] = {}
        self._powers: dict[tuple[float, int], np.ndarray] = {}

    def phi(self, dt: float) -> np.ndarray:
        key = round(dt, 12)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = scipy.linalg.expm(self.F * dt)
        return self._cache[key]

    def powers(self, dt: float, count: int) -> np.ndarray:
        """phi(dt)^1 .. phi(dt)^count (count, 8, 8): count steps of dt in one product."""
        key = (round(dt, 12), count)
        if key not in self._powers:
            phi = self.phi(dt)
            out = [phi]
            for _ in range(count - 1):
                out.append(phi @ out[-1])
            self._powers[key] = np.array(out)
        return self._powers[key]

    def derivatives(self, X: np.ndarray) -> np.ndarray:
        """p and its derivatives 0..6 (7, 2) of a state (8, 2)."""
        return self.derivatives_of(X[None])[:, 0]

    def derivatives_of(self, states: np.ndarray) -> np.ndarray:
        """p and its derivatives 0..6 (7, N, 2) of states (N, 8, 2): p^(5) and p^(6) from the filter's law."""
        w5 = self.w ** FILTER_ORDER
        c = self.c[:, None, None]
        X = np.moveaxis(states, 1, 0)  # (8, N, 2)
        p5 = w5 * X[5] - (c * X[:5]).sum(axis=0)
        p6 = w5 * X[6] - (c * np.concatenate([X[1:5], p5[None]])).sum(axis=0)
        return np.concatenate([X[:5], p5[None], p6[None]])

    def state_from(self, p: np.ndarray) -> np.ndarray:
        """The state continuing a reference with derivatives p (7, 2): the filter at p and its first
        four derivatives, and the input (q, q') that the filter's law needs for p^(5) and p^(6): all
        seven derivatives continue."""
        w5 = self.w ** FILTER_ORDER
        X = np.zeros((8, 2))
        X[:5] = p[:5]
        X[5] = (p[5] + self.c @ p[:5]) / w5
        X[6] = (p[6] + self.c @ p[1:6]) / w5
        return X


class ReferenceGenerator:
    """The reference of the controller, sampled at the control steps.

    params: the controller's model (the flat map's). inputs: the convention. Ts: the step (s).
    limits: MoveLimits. mode: 'shaped' or 'step'. target: 'uav' or 'payload' (what a setpoint places).
    """

    def __init__(self, params: Params, inputs: str, Ts: float, limits: MoveLimits | None = None, *,
                 mode: str = 'shaped', target: str = 'uav') -> None:
        self.params = params
        self.inputs = check_inputs(inputs)
        self.Ts = positive_scalar('Ts', Ts)
        self.Ts_ns = int(round(Ts * 1e9))
        self.configure(limits or MoveLimits(), mode, target)
        self._u_rest = equilibrium_input(params, inputs)
        self.started = False
        self.tables_set = 0  # how many tables it has had: ReferenceTables restacks when this changes

    def configure(self, limits: MoveLimits, mode: str, target: str) -> None:
        """New limits, mode and target: they apply from the next setpoint or trajectory."""
        if mode not in MODES:
            msg = f'reference mode must be one of {MODES}, got {mode!r}'
            raise ValueError(msg)
        if target not in TARGETS:
            msg = f'reference target must be one of {TARGETS}, got {target!r}'
            raise ValueError(msg)
        self.limits, self.mode, self.target = limits, mode, target
        self._filter = _Filter(limits.smoothing_rad_s)
        self._rest_scale = AT_REST * limits.smoothing_rad_s ** np.arange(1, ORDER + 1)

    # --- the table: reference state, input and payload derivatives from t0_ns on, one row a step
    def _set_table(self, t0_ns: int, p: np.ndarray, x: np.ndarray | None = None, u: np.ndarray | None = None) -> None:
        """p (7, N, 2): the payload derivatives at t0 + k Ts; x, u: the step mode's own (else the flat map)."""
        if x is None:
            x, u = flat_state_and_input(p, self.params, self.inputs)
        self._t0_ns, self._p, self._x, self._u = int(t0_ns), p, x, u
        self.started = True
        self.tables_set += 1

    def _index(self, t_ns: int) -> int:
        return min(max(int(round((t_ns - self._t0_ns) / self.Ts_ns)), 0), self._x.shape[0] - 1)

    def payload_derivatives(self, t_ns: int) -> np.ndarray:
        """p and its derivatives (7, 2) at t_ns (held after the end)."""
        return self._p[:, self._index(t_ns)]

    def sample(self, t_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """(x_d (8,), u_d (m,)) at the step t_ns: the reference state and the feedforward input."""
        k = self._index(t_ns)
        return self._x[k], self._u[k]

    def preview(self, t_ns: int, offsets_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_d (K, 8), u_d (K, m)) at t_ns + each offset (s): what the reference will be, as planned now."""
        index = np.clip(np.rint((t_ns - self._t0_ns) / self.Ts_ns + np.asarray(offsets_s) / self.Ts).astype(int), 0,
                        self._x.shape[0] - 1)
        return self._x[index], self._u[index]

    def moving(self, t_ns: int) -> bool:
        """True while the reference moves (before the end of its table)."""
        return self._index(t_ns) < self._x.shape[0] - 1

    def payload_of_uav(self, yz) -> np.ndarray:
        """The payload's rest position under a UAV position (m)."""
        return np.array([float(yz[0]), float(yz[1]) - self.params.l])

    def start(self, uav_yz, t_ns: int) -> None:
        """At rest with the UAV at uav_yz (m): where the controller finds itself at its first estimate."""
        p = np.zeros((ORDER + 1, 1, 2))
        p[0, 0] = self.payload_of_uav(uav_yz)
        self._set_table(t_ns, p)

    def set_setpoint(self, yz, t_ns: int) -> None:
        """Go to the setpoint (m; the UAV's or the payload's, per target) from the step t_ns on."""
        goal = np.array([float(yz[0]), float(yz[1])]) if self.target == 'payload' else self.payload_of_uav(yz)
        if self.mode == 'step':
            x = np.zeros((1, N_STATES))
            x[0, Y], x[0, Z] = goal[0], goal[1] + self.params.l
            p = np.zeros((ORDER + 1, 1, 2))
            p[0, 0] = goal
            self._set_table(t_ns, p, x, self._u_rest[None].copy())
            return
        current = self.payload_derivatives(t_ns) if self.started else None
        if current is None:
            current = np.zeros((ORDER + 1, 2))
            current[0] = goal
        self._set_table(t_ns, self._shaped_move(current, goal))

    def _input_plans(self, X: np.ndarray, goal: np.ndarray) -> list[list[tuple[float, float]]]:
        """Each axis's input plan from the filter's state X (8, 2) to the goal: its switches (t s from now,
        acceleration from then), the last one (the input's arrival, 0)."""
        lim = self.limits
        delta = goal - X[5]
        norm = float(np.hypot(*delta))
        # each axis gets its share of the limits (at least 30 %, so a short axis can still stop its own
        # motion), scaled so that the vector limits hold
        share = np.maximum(np.abs(delta) / norm if norm > 1e-12 else np.full(2, 0.5 ** 0.5), 0.3)
        share = share / np.hypot(*share)
        plans = []
        for axis in range(2):
            segments = _bang_coast_bang(X[5, axis], X[6, axis], goal[axis], lim.max_speed_m_s * share[axis],
                                        lim.max_acceleration_m_s2 * share[axis])
            switches, t = [], 0.0
            for duration, accel in segments:
                switches.append((t, accel))
                t += duration
            switches.append((t, 0.0))
            plans.append(switches)
        return plans

    def _shaped_move(self, current: np.ndarray, goal: np.ndarray) -> np.ndarray:
        X = self._filter.state_from(current)
        plans = self._input_plans(X, goal)
        dt = self.Ts
        end_input = max(plan[-1][0] for plan in plans)
        switches = sorted({s for plan in plans for s, _ in plan})
        phi_step = self._filter.phi(dt)
        powers = self._filter.powers(dt, REST_CHECK_STEPS)
        states = []
        t, next_switch, k = 0.0, 0, 0
        limit = int((end_input + MAX_TABLE_S) / dt)
        while k < limit:
            if t > end_input and k % REST_CHECK_STEPS == 0:
                rest = self._filter.derivatives(X)
                scale = max(1.0, float(np.abs(goal).max()))
                if np.abs(rest[0] - goal).max() < AT_REST * scale and \
                        np.all(np.abs(rest[1:]).max(axis=1) < self._rest_scale * scale):
                    states.append(X.copy())
                    break
            # up to the next rest check in one product, where no switch of the input falls inside and the
            # input does not arrive inside
            steps = min(REST_CHECK_STEPS - k % REST_CHECK_STEPS, limit - k)
            t_end = (k + steps) * dt
            if (next_switch == len(switches) or switches[next_switch] >= t_end - 1e-12) and \
                    (t > end_input or t_end <= end_input):
                block = powers[:steps] @ X
                if t > end_input:
                    block[:, 5], block[:, 6], block[:, 7] = goal, 0.0, 0.0
                states.append(X.copy())
                states.extend(block[:-1])
                X, t, k = block[-1].copy(), t_end, k + steps
                continue
            states.append(X.copy())
            t_next = (k + 1) * dt
            if next_switch < len(switches) and switches[next_switch] < t_next - 1e-12:
                # a switch of the input inside this step: advance piece by piece
                edges = [t] + [s for s in switches[next_switch:] if s < t_next - 1e-12] + [t_next]
                for a, b in zip(edges[:-1], edges[1:]):
                    for axis, plan in enumerate(plans):
                        X[7, axis] = next(acc for s, acc in reversed(plan) if s <= a + 1e-12)
                    X = self._filter.phi(b - a) @ X
                next_switch += len(edges) - 2
            else:
                X = phi_step @ X
            t, k = t_next, k + 1
            if t > end_input:
                X[5], X[6], X[7] = goal, 0.0, 0.0  # the input has arrived: exactly, not within rounding
        p = self._filter.derivatives_of(np.array(states))
        p[1:, -1] = 0.0
        p[0, -1] = goal
        return p

    def set_trajectory(self, times_s, points, t_ns: int, *, envelope=None, velocities=None,
                       accelerations=None) -> None:
        """Follow the points (n, 2) (m; the UAV's or the payload's, per target) at times_s (n,) after
        t_ns: plan_trajectory, then install. TrajectoryError (and the running reference kept) if it
        cannot be flown."""
        self.install(self.plan_trajectory(times_s, points, t_ns, envelope=envelope, velocities=velocities,
                                          accelerations=accelerations).compute())

    def plan_trajectory(self, times_s, points, t_ns: int, *, current: np.ndarray | None = None, envelope=None,
                        velocities=None, accelerations=None) -> TrajectoryPlan:
        """Check a trajectory and take what its fit needs from the running reference (its derivatives at
        t_ns, the limits, the target), so that TrajectoryPlan.compute() can run on another thread while
        this generator goes on (current: the derivatives at t_ns, taken beforehand by a caller on
        another thread). TrajectoryError if the message itself cannot be flown: times not > 0 and
        increasing, non-finite values, more than MAX_TRAJECTORY_POINTS points or MAX_TABLE_S seconds."""
        times = np.asarray(times_s, dtype=float)
        pts = np.asarray(points, dtype=float)
        if times.ndim != 1 or pts.shape != (len(times), 2) or len(times) == 0:
            raise TrajectoryError(f'needs n times and n (y, z) points, got {times.shape} and {pts.shape}')
        if len(times) > MAX_TRAJECTORY_POINTS:
            raise TrajectoryError(f'has {len(times)} points, more than the {MAX_TRAJECTORY_POINTS} the controller '
                                  'takes: send it in parts, or sample it more coarsely (0.02 s is plenty)')
        if not (np.isfinite(times).all() and np.isfinite(pts).all()):
            raise TrajectoryError('times and points must be finite')
        if times[0] <= 0.0 or np.any(np.diff(times) <= 0.0):
            raise TrajectoryError('times_from_start must be > 0 and increasing')
        if times[-1] > MAX_TABLE_S:
            raise TrajectoryError(f'lasts {times[-1]:g} s, more than {MAX_TABLE_S:g} s')
        goal_pts = pts if self.target == 'payload' else pts - np.array([0.0, self.params.l])
        if current is None:
            current = self.payload_derivatives(t_ns) if self.started else np.zeros((ORDER + 1, 2))
            if not self.started:
                current[0] = goal_pts[0]
        checks = []
        for name, given, order, limit in (('velocities', velocities, 1, self.limits.max_speed_m_s),
                                          ('accelerations', accelerations, 2, self.limits.max_acceleration_m_s2)):
            if given is None:
                continue
            given = np.asarray(given, dtype=float)
            if given.shape != pts.shape or not np.isfinite(given).all():
                raise TrajectoryError(f'{name} must be finite, one (y, z) a point')
            checks.append((name, given, order, limit))
        return TrajectoryPlan(self, int(t_ns), times, goal_pts, current.copy(), envelope, tuple(checks))

    def without_table(self) -> ReferenceGenerator:
        """A copy that plans trajectories as this one does, without the running reference's table (what a
        fit in another process is sent: after a long trajectory the table is megabytes). It needs the
        running reference's derivatives passed in (plan_trajectory's current) and cannot fly."""
        planner = copy.copy(self)
        planner._t0_ns = planner._p = planner._x = planner._u = None
        return planner

    def install(self, plan: TrajectoryPlan) -> None:
        """Fly a computed plan from its start step on (the steps since then flew the old reference,
        which the plan continues to its 3rd derivative: what the late start changes is rounding)."""
        self._set_table(plan.t0_ns, plan.p, plan.x, plan.u)


class ReferenceTables:
    """Many runs' references (ReferenceGenerator, one a run) sampled at once: their tables stacked, so
    that a step looks every run's reference up in one gather. The stack is made again after any of them
    had a new table (start, set_setpoint, set_trajectory, install)."""

    def __init__(self, references: list[ReferenceGenerator]) -> None:
        self.references = references
        self._stacked = None
        self._tables_set: list[int] | None = None

    def _stack(self) -> tuple:
        refs = self.references
        lengths = np.array([r._x.shape[0] for r in refs])
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        return (np.array([r._t0_ns for r in refs], dtype=np.int64), starts, starts + lengths - 1,
                np.concatenate([r._x for r in refs]), np.concatenate([r._u for r in refs]), refs[0].Ts_ns)

    def sample(self, rows: np.ndarray, t_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """(x_d (R, 8), u_d (R, m)) of the references rows at t_ns: each one's sample(t_ns)."""
        tables_set = [r.tables_set for r in self.references]
        if tables_set != self._tables_set:
            self._stacked, self._tables_set = self._stack(), tables_set
        t0_ns, first, last, x, u, Ts_ns = self._stacked
        # in integer ns, as each generator's own lookup: a wall-clock stamp (~1.8e18 ns) is not exact as a float
        steps = np.rint((int(t_ns) - t0_ns[rows]) / Ts_ns).astype(np.int64)
        index = np.minimum(first[rows] + np.maximum(steps, 0), last[rows])
        return x[index], u[index]


class TrajectoryPlan:
    """A trajectory to fit, with everything taken from the generator when it was planned: compute()
    reads nothing the generator changes afterwards, so it may run on another thread or process."""

    def __init__(self, generator: ReferenceGenerator, t0_ns: int, times: np.ndarray, goal_pts: np.ndarray,
                 current: np.ndarray, envelope, checks: tuple) -> None:
        self.t0_ns, self.times, self.goal_pts, self.current = t0_ns, times, goal_pts, current
        self.envelope, self.checks = envelope, checks
        self.limits, self.params, self.inputs, self.Ts = generator.limits, generator.params, generator.inputs, generator.Ts
        self.p = self.x = self.u = None
        self.fit_miss_m = math.nan

    def compute(self) -> TrajectoryPlan:
        """Fit the points, tabulate the reference and check it; returns self. TrajectoryError with the
        reason if the path needs more than the limits, leaves the envelope or is not smooth enough to
        pass within FIT_TOLERANCE_M of every point."""
        lim = self.limits
        try:
            fit = fit_path(self.times, self.goal_pts, self.current[:CONTINUED + 1], lim.smoothing_rad_s,
                           rest_time_s(self.times, self.goal_pts, lim.max_acceleration_m_s2))
        except FitError as exc:
            raise TrajectoryError(str(exc)) from None
        misses = np.hypot(*(fit.derivatives(self.times, 0)[0] - self.goal_pts).T)
        worst = int(np.argmax(misses))
        self.fit_miss_m = float(misses[worst])
        if self.fit_miss_m > FIT_TOLERANCE_M:
            raise TrajectoryError(f'not a smooth path: the fit misses point {worst} (t = {self.times[worst]:g} s) by '
                                  f'{self.fit_miss_m:.3g} m, more than {FIT_TOLERANCE_M:g} m')
        grid = np.arange(0.0, fit.end_s + self.Ts / 2, self.Ts)
        p = fit.derivatives(np.minimum(grid, fit.end_s), ORDER)
        p[:, -1] = 0.0  # at rest at the last point: exactly, not within rounding
        p[0, -1] = self.goal_pts[-1]
        speed = np.hypot(p[1, :, 0], p[1, :, 1]).max()
        accel = np.hypot(p[2, :, 0], p[2, :, 1]).max()
        if speed > lim.max_speed_m_s * (1 + 1e-9):
            raise TrajectoryError(f'needs {speed:.3g} m/s, above the speed limit {lim.max_speed_m_s:g} m/s')
        if accel > lim.max_acceleration_m_s2 * (1 + 1e-9):
            raise TrajectoryError(f'needs {accel:.3g} m/s^2, above the acceleration limit '
                                  f'{lim.max_acceleration_m_s2:g} m/s^2')
        for name, given, order, limit in self.checks:
            worst_gap = float(np.abs(given - fit.derivatives(self.times, order)[order]).max())
            if worst_gap > 0.05 * limit + 1e-6:
                raise TrajectoryError(f'{name} disagree with the positions by {worst_gap:.3g} (the fit through them)')
        x, u = flat_state_and_input(p, self.params, self.inputs)
        if self.envelope is not None:
            (y_lo, y_hi), (z_lo, z_hi) = self.envelope
            if x[:, Y].min() < y_lo or x[:, Y].max() > y_hi or x[:, Z].min() < z_lo or x[:, Z].max() > z_hi:
                raise TrajectoryError('leaves the setpoint envelope')
        self.p, self.x, self.u = p, x, u
        return self
