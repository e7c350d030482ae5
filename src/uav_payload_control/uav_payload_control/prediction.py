"""Delay compensation: a law whose command reaches the vehicle tau late acts on where the vehicle will be
then. The estimate is predicted over tau through the controller's model with the commands already sent
and still on their way: the prediction-based form of a Smith predictor. Written once for R runs ((R, 8)
estimates); one run is R = 1.

A law without the design motors predicts the commands as acting at once: the filter, which the
prediction starts from, takes them so, and a prediction that lagged them behind that estimate
destabilised the loop (10 ms of modelled lag on a plant with none, and 30 ms on a plant with 30 ms, both
limit-cycled on the torque limit). A law with the design motors (design_*_time_constant_s; its filter
estimates the motors' outputs) predicts them too, from the filter's estimate of them: each piece of the
way the motors follow its command through their lag, and the plant flies their mean output (exact for
the lag, as the filter's own prediction).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.model import NO_LOADS, Loads, Params, equilibrium_input, rk4_batch, rk4_unchecked
from uav_payload_core.motors import per_input


class DelayCompensation:
    """The prediction over a command delay delay_s = d Ts + f (0 <= f < Ts): a command sent at step k acts
    over [t_k + f + j Ts, ...) as the plant's link delivers it, so over [t_k, t_k + delay_s] the plant
    flies u[k-d-1] for f s, then u[k-d], ..., u[k-1] a step each.

    params, inputs: the controller's model; Ts (s); start (R, m): the input in force before the first
    command (hover); substeps: RK4 substeps a step.
    """

    def __init__(self, params: Params, inputs: str, Ts: float, delay_s: float, start, *, substeps: int = 2,
                 motor_time_constants_s=None) -> None:
        if not (math.isfinite(delay_s) and delay_s > 0.0):
            msg = f'delay_s must be finite and > 0, got {delay_s}'
            raise ValueError(msg)
        self.params, self.inputs, self.Ts, self.substeps = params, inputs, Ts, substeps
        self.delay_s = delay_s
        self.motor_time_constants_s = None if motor_time_constants_s is None else np.array(motor_time_constants_s,
                                                                                             dtype=float)
        self.d = int(math.floor(delay_s / Ts + 1e-9))
        self.f = max(0.0, delay_s - self.d * Ts)
        start = np.array(start, dtype=float)
        # the commands sent, newest first: sent[0] = u[k-1], ..., sent[d] = u[k-d-1]
        self.sent_commands: deque[np.ndarray] = deque([start.copy() for _ in range(self.d + 1)], maxlen=self.d + 1)

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1) -> DelayCompensation | None:
        """From validated shared + controller values; None if delay_compensation_s is 0."""
        if values['delay_compensation_s'] <= 0.0:
            return None
        params = physical_params(values)
        start = np.tile(equilibrium_input(params, values['inputs']), (runs, 1))
        T = per_input(values['inputs'], values['design_lift_time_constant_s'], values['design_torque_time_constant_s'])
        return cls(params, values['inputs'], values['Ts'], values['delay_compensation_s'], start,
                   motor_time_constants_s=T if all(T) else None)

    def _pieces(self) -> list[tuple[np.ndarray, float]]:
        """(input (R, m), seconds) from now to when this step's command acts."""
        pieces = [(self.sent_commands[self.d], self.f)]
        pieces += [(self.sent_commands[self.d - 1 - j], self.Ts) for j in range(self.d)]
        return [(u, h) for u, h in pieces if h > 0.0]

    def predict(self, xhat: np.ndarray, actuators: np.ndarray | None = None, uav_force_n: np.ndarray | None = None):
        """The estimates (R, 8) predicted delay_s ahead; with the design motors and their outputs' estimate
        actuators (R, m), (the estimates, the motors' outputs (R, m) then). uav_force_n: a world force on
        the UAV (R, 2) N held over the prediction (the force compensation's estimate: a vehicle leaning
        into a steady wind predicted without it would be seen to accelerate against it, and the law's
        answer to that velocity held it 1.6 cm off in a 0.3 N wind)."""
        if len(xhat) == 1:  # one run (the node's): the same steps on floats, several times numpy's speed there
            return self._predict_one(xhat, actuators, uav_force_n)
        x = np.asarray(xhat, dtype=float).T
        loads = NO_LOADS if uav_force_n is None else Loads(uav_y_n=np.asarray(uav_force_n)[:, 0],
                                                           uav_z_n=np.asarray(uav_force_n)[:, 1])
        if self.motor_time_constants_s is None or actuators is None:
            for u, seconds in self._pieces():
                x = rk4_batch(x, u.T, self.params, seconds, self.inputs, self.substeps, loads)
            return x.T if actuators is None else (x.T, actuators)
        a, T = np.array(actuators, dtype=float), self.motor_time_constants_s
        for u, seconds in self._pieces():
            h = seconds / self.substeps  # as the plant: each substep flies the motors' mean over it
            decay = np.exp(-h / T)
            for _ in range(self.substeps):
                felt = u + (a - u) * (T / h) * (1.0 - decay)  # the lag's exact mean over the substep
                x = rk4_batch(x, felt.T, self.params, h, self.inputs, 1, loads)
                a = u + (a - u) * decay
        return x.T, a

    def _predict_one(self, xhat, actuators, uav_force_n):
        """predict for one run ((1, 8) and (1, m) in and out) on float lists."""
        x = [float(v) for v in np.asarray(xhat, dtype=float)[0]]
        loads = NO_LOADS if uav_force_n is None else Loads(*map(float, np.asarray(uav_force_n, dtype=float)[0]))
        if self.motor_time_constants_s is None or actuators is None:
            for u, seconds in self._pieces():
                x = rk4_unchecked(x, u[0].tolist(), self.params, seconds, self.inputs, self.substeps, loads)
            return np.array([x]) if actuators is None else (np.array([x]), actuators)
        a, T = np.array(actuators, dtype=float)[0].tolist(), self.motor_time_constants_s.tolist()
        for u, seconds in self._pieces():
            h, u = seconds / self.substeps, u[0].tolist()
            decay = [math.exp(-h / t) for t in T]
            for _ in range(self.substeps):
                felt = [ui + (ai - ui) * (t / h) * (1.0 - di) for ui, ai, t, di in zip(u, a, T, decay)]
                x = rk4_unchecked(x, felt, self.params, h, self.inputs, 1, loads)
                a = [ui + (ai - ui) * di for ui, ai, di in zip(u, a, decay)]
        return np.array([x]), np.array([a])

    def sent(self, u: np.ndarray) -> None:
        """This step's commands (R, m) went out."""
        self.sent_commands.appendleft(np.array(u, dtype=float))

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only."""
        self.sent_commands = deque([u[index] for u in self.sent_commands], maxlen=self.d + 1)
