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

from .base import ControlStatus, Law, step_arguments
from .shaping import BatchShaping, ErrorShaping


def hover_lqr(params: Params, inputs: str, Q, r: float, shaping: ErrorShaping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q (n x n) with the integral weights, P, K = (1/r) B'P) of the LQR at hover; ValueError if none."""
    Q = shaping.state_weights(Q)
    A, B = shaping.augment(*hover_jacobians(params, inputs))
    P, K = lqr_gain(A, B, Q, r, where='at hover')
    return Q, P, K


class LqrController:
    """A fixed LQR gain at hover. params: the controller's model; Q (8x8), r; shaping as HinfController's."""

    kind = 'lqr'

    def __init__(self, params: Params, Q, r: float, *, inputs: str = PHYSICAL,
                 shaping: ErrorShaping | None = None) -> None:
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping if shaping is not None else ErrorShaping(params, inputs)
        self.u_ref = equilibrium_input(params, inputs)
        self.failures = 0
        self.Q, _, self.gain = hover_lqr(params, inputs, Q, r, self.shaping)
        self.r = float(r)

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> LqrController:
        """The controller of validated shared + controller parameter values."""
        params = physical_params(values)
        return cls(params, np.diag(values['Q_diag']), values['r'], inputs=values['inputs'],
                   shaping=ErrorShaping.from_parameters(values, params))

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
        self.shaping = shaping

    def describe(self) -> str:
        """How the log names this law."""
        return 'LQR controller (fixed hover gain)'

    def reset(self) -> None:
        """Forget the integral."""
        self.shaping.reset()

    def compute(self, xhat, x_d, u_d=None, preview=None) -> tuple[np.ndarray, ControlStatus]:
        """u = u_d - K e for estimate xhat (8,) towards x_d (8,), shaped."""
        xv, xd, ud = step_arguments(xhat, x_d, u_d, self.u_ref)
        t0 = time.perf_counter()
        u, saturated = self.shaping.apply(self.gain, xv, xd, ud)
        return u.copy(), ControlStatus(True, False, 0, time.perf_counter() - t0, saturated, '')


class BatchLqr:
    """LqrController for R runs: the one hover gain, shaped per run. newton: unused (nothing is solved)."""

    def __init__(self, controller: LqrController, runs: int, *, newton: bool = True) -> None:
        self.controller = controller
        self.shaping = BatchShaping(controller.shaping, runs)
        self.failures = np.zeros(runs, dtype=int)
        self.consecutive_failures = np.zeros(runs, dtype=int)

    def keep(self, index: np.ndarray) -> None:
        self.shaping.keep(index)
        self.failures, self.consecutive_failures = self.failures[index], self.consecutive_failures[index]

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
                previews=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u (R, m), saturated (R,), seconds (R,): this step's time shared out over the runs)."""
        t0 = time.perf_counter()
        u, saturated = self.shaping.apply(self.controller.gain, xhat, x_d, u_d)
        return u, saturated, np.full(len(u), (time.perf_counter() - t0) / len(u))


LAW = Law(LqrController.kind, LqrController, BatchLqr,
          {'lqr': {'controller_type': 'lqr'}})
