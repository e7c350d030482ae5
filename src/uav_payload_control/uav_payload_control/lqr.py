"""The baseline most people try first: one LQR gain computed at hover, never re-linearised.

Minimises the integral of e'Qe + r u'u for the hover linearisation: K = (1/r) B'P with
A'P + PA - (1/r) P B B' P + Q = 0. The same error shaping (clamp, integral, saturation) as the
H-infinity law.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.feedback import lqr_gain
from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import Params, check_inputs, equilibrium_input, hover_jacobians

from .base import ControlStatus, Law, RunCounts, actuator_rows, step_arguments
from .shaping import ErrorShaping


def hover_lqr(params: Params, inputs: str, Q, r: float, shaping: ErrorShaping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q (n x n) with the integral weights, P, K = (1/r) B'P) of the LQR at hover; ValueError if none."""
    Q = shaping.state_weights(Q)
    A, B = shaping.augment(*hover_jacobians(params, inputs))
    P, K = lqr_gain(A, B, Q, r, where='at hover')
    return Q, P, K


class LqrController(RunCounts):
    """A fixed LQR gain at hover, for R runs (each with its own integral states). params: the
    controller's model; Q (8x8), r; shaping as HinfController's."""

    kind = 'lqr'

    def __init__(self, params: Params, Q, r: float, *, inputs: str = PHYSICAL,
                 shaping: ErrorShaping | None = None, runs: int = 1) -> None:
        self._start_counts(runs)
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping if shaping is not None else ErrorShaping(params, inputs)
        self.u_ref = equilibrium_input(params, inputs)
        self.Q, _, self.gain = hover_lqr(params, inputs, Q, r, self.shaping)
        self.r = float(r)
        self.reset()

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> LqrController:
        """The controller of validated shared + controller parameter values (newton: unused, nothing is
        solved on the way)."""
        params = physical_params(values)
        return cls(params, np.diag(values['Q_diag']), values['r'], inputs=values['inputs'],
                   shaping=ErrorShaping.from_parameters(values, params), runs=runs)

    @property
    def hover_gain(self) -> np.ndarray:
        """The gain (the only one)."""
        return self.gain

    def configure(self, values: dict[str, Any]) -> None:
        shaping = self.shaping.reconfigured(values)
        Q = np.diag(values['Q_diag'])
        if shaping is self.shaping and values['r'] == self.r and np.array_equal(shaping.state_weights(Q), self.Q):
            return
        self.Q, _, self.gain = hover_lqr(self.params, self.inputs, Q, values['r'], shaping)
        self.r = float(values['r'])
        self.integral = shaping.integral_kept(self.integral, self.shaping)
        self.shaping = shaping

    def set_model(self, params: Params) -> None:
        """A new model of the plant (the adaptive option's learnt payload): the hover gain of that model."""
        self.Q, _, self.gain = hover_lqr(params, self.inputs, self.Q[:8, :8], self.r, self.shaping)
        self.params = params
        self.shaping.params = params
        self.u_ref = equilibrium_input(params, self.inputs)

    def describe(self) -> str:
        """How the log names this law."""
        return 'LQR controller (fixed hover gain)'

    def reset(self) -> None:
        """Forget the integral and the last input."""
        self.integral = self.shaping.integral_start(self.runs)
        self.u_prev = np.tile(self.u_ref, (self.runs, 1))

    def keep(self, index: np.ndarray) -> None:
        self._keep_counts(index)
        self.integral, self.u_prev = self.integral[index], self.u_prev[index]

    def compute(self, xhat, x_d, u_d=None, previews=None, actuators=None) -> tuple[np.ndarray, ControlStatus]:
        """u = u_d - K e of each run's estimate xhat (R, 8) towards x_d (R, 8) (and the motors' outputs
        with the design motors), shaped."""
        xv, xd, ud = step_arguments(xhat, x_d, u_d, self.u_ref, self.runs)
        t0 = time.perf_counter()
        u, saturated, self.integral = self.shaping.apply(self.gain, xv, xd, ud, self.integral,
                                                         actuator_rows(actuators, self.shaping, self.u_prev))
        self.u_prev = u
        seconds = np.full(self.runs, (time.perf_counter() - t0) / self.runs)
        return u, self._status(np.ones(self.runs, dtype=bool), seconds, saturated, ('',) * self.runs)


LAW = Law(LqrController.kind, LqrController, {'lqr': {'controller_type': 'lqr'}})
