"""The adaptive option (controller adaptive_payload): the law's model takes the payload the estimator
learns in flight (its payload_estimate: mass and link length), and the feedforward the difference that
makes to the equilibrium input. One implementation for the controller node and the offline loop.

The reference keeps the controller's configured model (its plans are made once per move); what the
learnt payload changes at rest is the hover input, which the feedforward carries.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from uav_payload_core.model import Params, equilibrium_input

from .base import Controller

#: a learnt mass or length is taken only within this factor of the configured model's (either way): a
#: filter diverging, or a first estimate from a bad start, must not fly the law on a wild model
MODEL_FACTOR = 4.0


class PayloadAdaptation:
    """The law's model following the learnt payload, for one run.

    law: a law with set_model (hinf, lqr); configured: its model as the params file gives it."""

    def __init__(self, law: Controller, configured: Params) -> None:
        if not hasattr(law, 'set_model'):
            msg = f"the {law.kind} law does not take a learnt model (adaptive_payload is for hinf and lqr)"
            raise ValueError(msg)
        if law.runs != 1:
            msg = 'the adaptive option flies one run a law'
            raise ValueError(msg)
        self.law, self.configured = law, configured
        self.model = configured
        self._u_eq = equilibrium_input(configured, law.inputs)
        self._offset = np.zeros_like(self._u_eq)
        self.updates = 0

    def update(self, mass_kg: float, length_m: float) -> None:
        """Take a learnt payload mass (kg) and link length (m), bounded to MODEL_FACTOR of the configured."""
        c = self.configured
        m = float(np.clip(mass_kg, c.m / MODEL_FACTOR, c.m * MODEL_FACTOR))
        l = float(np.clip(length_m, c.l / MODEL_FACTOR, c.l * MODEL_FACTOR))  # noqa: E741 - the paper's name
        self.model = replace(c, m=m, l=l)
        self.law.set_model(self.model)
        self._offset = equilibrium_input(self.model, self.law.inputs) - self._u_eq
        self.updates += 1

    def feedforward(self, u_d: np.ndarray) -> np.ndarray:
        """The reference's feedforward (R, m), made with the configured model, moved by the learnt one's
        equilibrium input."""
        return np.asarray(u_d, dtype=float) + self._offset

    def reset(self) -> None:
        """Back to the configured model (a restarted filter learns afresh)."""
        self.model = self.configured
        self.law.set_model(self.configured)
        self._offset = np.zeros_like(self._u_eq)
