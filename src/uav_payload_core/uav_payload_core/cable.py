"""The payload on a cable instead of a rigid link: taut, it is the rigid link (model.py) with the
tension it carries; slack, the UAV and the payload fly apart, the payload ballistic under gravity,
its loads and its drag. Written for R runs at once ((R,) arrays, the model's batch layout (8, R));
docs/model.md, The cable, derives it.

Slack, the payload's place relative to the UAV is polar: the state's theta and thetadot, plus its
distance r <= l and rate rdot. The cable re-tightens when r reaches l moving out: an impulse along the
cable stops the relative motion along it (restitution e: it bounces back at e times the speed).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .layout import PHI, PHIDOT, THETA, THETADOT, YDOT, ZDOT
from .model import NO_LOADS, Loads, rk4_batch, rk4_step, rk4_step_floats, rk4_unchecked, world_force

RIGID, CABLE = 'rigid', 'cable'
LINKS = (RIGID, CABLE)
#: a slack cable re-tightens within this much of its length (m): the step in which it reaches l
_TAUT_TOLERANCE_M = 1e-12


def _forces(x, u, p, inputs: str, loads: Loads, payload_velocity, sin=np.sin, cos=np.cos, sqrt=np.sqrt):
    """The world force on the UAV (thrust and its loads), the roll torque, and the payload's force
    (its loads and drag at payload_velocity (vy, vz))."""
    fy, fz, tau = world_force(u, x[PHI], p, inputs, sin, cos)
    vy, vz = payload_velocity
    k = loads.payload_drag_n_s2_m2 * sqrt(vy * vy + vz * vz)
    return (fy + loads.uav_y_n, fz + loads.uav_z_n), tau, (loads.payload_y_n - k * vy, loads.payload_z_n - k * vz)


def tension_n(x: np.ndarray, u: np.ndarray, p, inputs: str, loads: Loads = NO_LOADS, sin=np.sin, cos=np.cos,
              sqrt=np.sqrt) -> np.ndarray:
    """The tension (N) a taut link of length p.l carries at x (8, R) with the input u (m, R): from the
    payload's and the UAV's accelerations along the link, T = mu (e_r.F_p / m - e_r.F_u / M + l thetadot^2)
    with mu = M m / (M + m) and e_r the unit vector from the UAV to the payload. Negative: the rigid link
    would push. One run on floats: x (8 floats), u (m floats), a Params, and math's sin, cos, sqrt."""
    s, c = sin(x[THETA]), cos(x[THETA])
    thd = x[THETADOT]
    v_p = (x[YDOT] + p.l * thd * c, x[ZDOT] + p.l * thd * s)
    (fuy, fuz), _, (fpy, fpz) = _forces(x, u, p, inputs, loads, v_p, sin, cos, sqrt)
    mu = p.M * p.m / (p.M + p.m)
    return mu * ((fpy * s - fpz * c) / p.m - (fuy * s - fuz * c) / p.M + p.l * thd * thd)


def slack_derivative(x: np.ndarray, r: np.ndarray, rdot: np.ndarray, u: np.ndarray, p, inputs: str,
                     loads: Loads = NO_LOADS) -> tuple[np.ndarray, np.ndarray]:
    """(dx/dt (8, R), rddot (R,)) with the cable slack: the UAV under its thrust and loads, the payload
    at distance r (m, rate rdot) under gravity, its loads and drag, in polar coordinates about the UAV:
    rddot = r thetadot^2 + e_r.(a_p - a_u), thetaddot = (e_theta.(a_p - a_u) - 2 rdot thetadot) / r."""
    rates = slack_rates([*x, r, rdot], u, p, inputs, loads, np.sin, np.cos, np.sqrt)
    return np.stack(rates[:8]), rates[9]


def slack_rates(state, u, p, inputs: str, loads: Loads, sin=math.sin, cos=math.cos, sqrt=math.sqrt) -> list:
    """The rates of (x, r, rdot) (10 entries) with the cable slack, as slack_derivative: floats with math's
    functions (one run), or rows of arrays with numpy's."""
    x, r, rdot = state, state[8], state[9]
    s, c = sin(x[THETA]), cos(x[THETA])
    thd = x[THETADOT]
    v_p = (x[YDOT] + rdot * s + r * thd * c, x[ZDOT] - rdot * c + r * thd * s)
    (fuy, fuz), tau, (fpy, fpz) = _forces(x, u, p, inputs, loads, v_p, sin, cos, sqrt)
    a_uy, a_uz = fuy / p.M, fuz / p.M - p.g
    rel_y, rel_z = fpy / p.m - a_uy, fpz / p.m - p.g - a_uz
    rddot = r * thd * thd + rel_y * s - rel_z * c
    thddot = (rel_y * c + rel_z * s - 2.0 * rdot * thd) / r
    return [x[YDOT], a_uy, x[ZDOT], a_uz, thd, thddot, x[PHIDOT], tau / p.J, rdot, rddot]


def retighten(x: np.ndarray, rdot: np.ndarray, p, restitution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The impulse when the cable reaches its length moving out at rdot > 0 (m/s): along the cable, it
    takes the relative speed to -e rdot, the UAV's velocity changing by J/M e_r (the payload's by
    -J/m e_r), with J = mu (1 + e) rdot. Returns the new x, rdot and J (N s). Momentum is kept, and the
    energy lost is mu rdot^2 (1 - e^2) / 2."""
    e = np.asarray(restitution, dtype=float)
    impulse = p.M * p.m / (p.M + p.m) * (1.0 + e) * np.maximum(rdot, 0.0)
    s, c = np.sin(x[THETA]), np.cos(x[THETA])
    x = x.copy()
    x[YDOT] += impulse / p.M * s
    x[ZDOT] -= impulse / p.M * c
    return x, np.where(rdot > 0.0, -e * rdot, rdot), impulse


def two_body_energy(x: np.ndarray, r: np.ndarray, rdot: np.ndarray, p) -> np.ndarray:
    """The mechanical energy (J) of the UAV and the payload at distance r (rate rdot): kinetic of both
    and of the roll, and potential."""
    s, c = np.sin(x[THETA]), np.cos(x[THETA])
    thd = x[THETADOT]
    vpy, vpz = x[YDOT] + rdot * s + r * thd * c, x[ZDOT] - rdot * c + r * thd * s
    kinetic = 0.5 * p.M * (x[YDOT] ** 2 + x[ZDOT] ** 2) + 0.5 * p.m * (vpy ** 2 + vpz ** 2) + 0.5 * p.J * x[PHIDOT] ** 2
    return kinetic + p.M * p.g * x[2] + p.m * p.g * (x[2] - r * c)


class Cable:
    """The cables of R runs: each taut (the rigid link) or slack (distance r < l), switched as the
    tension would go negative and as the payload reaches the cable's length again.

    restitution: (R,) in [0, 1]. Counts per run: the substeps slack, re-tightenings and the lowest
    tension (N) while taut, at the start of each substep."""

    def __init__(self, restitution, runs: int) -> None:
        self.restitution = np.broadcast_to(np.asarray(restitution, dtype=float), (runs,)).copy()
        if ((self.restitution < 0.0) | (self.restitution > 1.0)).any():
            msg = f'the cable restitution must be in [0, 1], got {self.restitution}'
            raise ValueError(msg)
        self.slack = np.zeros(runs, dtype=bool)
        self.r = np.full(runs, np.nan)  # the payload's distance while slack
        self.rdot = np.zeros(runs)
        self.min_tension_n = np.full(runs, np.inf)
        self.slack_substeps = np.zeros(runs, dtype=int)
        self.substeps = 0
        self.retightenings = np.zeros(runs, dtype=int)

    @classmethod
    def from_parameters(cls, values: list[dict[str, Any]]) -> Cable | None:
        """The cables of R runs from their validated sim values; None if every run's link is rigid."""
        if all(v['link'] == RIGID for v in values):
            return None
        if any(v['link'] != CABLE for v in values):
            msg = 'the runs of a batch have one kind of link'
            raise ValueError(msg)
        return cls([v['cable_restitution'] for v in values], len(values))

    def distance(self, p) -> np.ndarray:
        """The payload's distance from the UAV (R,) (m): the cable's length while taut."""
        return np.where(self.slack, self.r, p.l)

    def substep(self, x: np.ndarray, u: np.ndarray, p, h, inputs: str, loads: Loads) -> np.ndarray:
        """x (8, R) after h s (a float or (R,)) with u (m, R) and loads held: a taut cable whose tension
        would go negative goes slack first; a slack one that reaches its length re-tightens after."""
        tension = tension_n(x, u, p, inputs, loads)
        taut = ~self.slack
        going = taut & (tension < 0.0)
        if going.any():
            self.slack = self.slack | going
            self.r = np.where(going, p.l, self.r)
            self.rdot = np.where(going, 0.0, self.rdot)
        self.min_tension_n = np.where(self.slack, self.min_tension_n, np.minimum(self.min_tension_n, tension))
        self.substeps += 1
        self.slack_substeps += self.slack
        rigid = rk4_batch(x, u, p, h, inputs, 1, loads)
        if not self.slack.any():
            return rigid
        r = np.where(self.slack, self.r, p.l)
        free, r_new, rdot_new = _rk4_slack(x, r, self.rdot, u, p, h, inputs, loads)
        x = np.where(self.slack, free, rigid)
        self.r = np.where(self.slack, r_new, self.r)
        self.rdot = np.where(self.slack, rdot_new, self.rdot)
        out = self.slack & _reaches_length(self.r, self.rdot, p.l)
        if out.any():
            tight, rdot_after, _ = retighten(x, self.rdot, p, self.restitution)
            x = np.where(out, tight, x)
            self.retightenings += out
            self.r = np.where(out, p.l, self.r)
            self.rdot = np.where(out, rdot_after, self.rdot)
            self.slack = self.slack & ~(out & ~_stays_slack(self.rdot))
        return x

    def substep_floats(self, x: list, u: list, p, h: float, inputs: str, loads: Loads) -> list:
        """substep for one run (R = 1) on floats, p a Params: the plant's one-run path at float speed
        (the rigid link's rk4_unchecked while taut); the switches are substep's own."""
        if not self.slack[0]:
            tension = tension_n(x, u, p, inputs, loads, math.sin, math.cos, math.sqrt)
            if tension >= 0.0:
                self.substeps += 1
                self.min_tension_n[0] = min(self.min_tension_n[0], tension)
                return rk4_unchecked(x, u, p, h, inputs, 1, loads)
            self.slack[0], self.r[0], self.rdot[0] = True, p.l, 0.0
        self.substeps += 1
        self.slack_substeps[0] += 1
        state = rk4_step_floats(lambda s: slack_rates(s, u, p, inputs, loads), [*x, self.r[0], self.rdot[0]], h)
        x, self.r[0], self.rdot[0] = state[:8], state[8], state[9]
        if _reaches_length(self.r[0], self.rdot[0], p.l):
            tight, rdot_after, _ = retighten(np.array(x, dtype=float).reshape(-1, 1), self.rdot[:1], p,
                                             self.restitution[:1])
            x = tight[:, 0].tolist()
            self.retightenings[0] += 1
            self.r[0], self.rdot[0] = p.l, rdot_after[0]
            self.slack[0] = _stays_slack(self.rdot[0])
        return x

    def keep(self, index: np.ndarray) -> None:
        for name in ('restitution', 'slack', 'r', 'rdot', 'min_tension_n', 'slack_substeps',
                     'retightenings'):
            setattr(self, name, getattr(self, name)[index])


def _reaches_length(r, rdot, length_m):
    """A slack cable whose payload is back at the cable's length and still moving out re-tightens."""
    return (r >= length_m - _TAUT_TOLERANCE_M) & (rdot >= 0.0)


def _stays_slack(rdot_after):
    """After the re-tightening impulse: slack again if the payload bounces back in (restitution > 0)."""
    return rdot_after < 0.0


def _rk4_slack(x, r, rdot, u, p, h, inputs, loads):
    """One RK4 step of (x, r, rdot) with the cable slack."""
    def f(state):
        xs, rs, rds = state[:8], state[8], state[9]
        dx, rdd = slack_derivative(xs, rs, rds, u, p, inputs, loads)
        return np.concatenate([dx, rds[None, :], rdd[None, :]])

    out = rk4_step(f, np.concatenate([x, r[None, :], rdot[None, :]]), h)
    return out[:8], out[8], out[9]
