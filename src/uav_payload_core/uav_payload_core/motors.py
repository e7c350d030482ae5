"""The motors between a command and the force: a first-order lag and a rate bound per input, written
once for R runs ((R, m) arrays; one run is R = 1). The plant flies them (uav_payload_sim), and a
controller that compensates them models them with the same code."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .layout import PHYSICAL, n_inputs


def per_input(inputs: str, lift, torque) -> list:
    """A setting per input component: the lift's for each force component (f; v1, v2), the torque's for tau."""
    return [lift] * (n_inputs(inputs) - 1) + [torque]


class Motors:
    """The motors of R runs: each input component follows its command through a first-order lag of time
    constant T (s; 0: at once), its rate bounded by r (units of the input per s; 0: unbounded).

    time_constants_s, rate_limits: (R, m); start: (R, m) the outputs at the start (the first command's
    hover, say). Over a substep of h s with the command u held, the output goes from a0 to
    a1 = u + (a0 - u) exp(-h / T), and the plant feels its mean over the substep,
    u + (a0 - u) (T / h) (1 - exp(-h / T)) (exact for the lag); a rate-limited change is a ramp, whose
    mean is (a0 + a1) / 2 (exact without lag, as is a ramp that reaches the command within the substep).
    """

    def __init__(self, time_constants_s, rate_limits, start) -> None:
        self.T = np.array(time_constants_s, dtype=float)
        self.rate = np.array(rate_limits, dtype=float)
        self.output = np.array(start, dtype=float)
        if not (self.T.shape == self.rate.shape == self.output.shape and self.T.ndim == 2):
            msg = (f'time_constants_s, rate_limits and start must have one shape (runs, inputs), got '
                   f'{self.T.shape}, {self.rate.shape}, {self.output.shape}')
            raise ValueError(msg)
        if (self.T < 0).any() or (self.rate < 0).any():
            msg = 'time constants and rate limits must be >= 0'
            raise ValueError(msg)

    @classmethod
    def from_parameters(cls, values: list[dict[str, Any]], start, *, model_of: str = 'sim') -> Motors | None:
        """The actuators of R runs from their validated values; None if every run's act at once. model_of:
        'sim', the plant's (lift_time_constant_s, ..., the rate limits); 'filter', the estimator's model of
        them (filter_lift_time_constant_s, filter_torque_time_constant_s; no rate limits)."""
        inputs = values[0]['inputs']
        prefix = {'sim': '', 'filter': 'filter_'}[model_of]
        T = [per_input(inputs, v[f'{prefix}lift_time_constant_s'], v[f'{prefix}torque_time_constant_s'])
             for v in values]
        rate = ([per_input(inputs, v['lift_rate_limit_n_s'], v['torque_rate_limit_nm_s']) for v in values]
                if model_of == 'sim' else np.zeros_like(T))
        if not np.any(T) and not np.any(rate):
            return None
        return cls(T, rate, start)

    def substep(self, u: np.ndarray, h: float) -> np.ndarray:
        """Follow the commands u (R, m) for h s; returns the mean outputs over the substep (R, m)."""
        if len(self.output) == 1:  # one run (the sim node's): the same arithmetic on floats
            return self._substep_one(np.asarray(u, dtype=float)[0].tolist(), h)
        a0, T, rate = self.output, self.T, self.rate
        lagged = T > 0.0
        decay = np.exp(-h / np.where(lagged, T, 1.0))
        a1 = np.where(lagged, u + (a0 - u) * decay, u)
        mean = np.where(lagged, u + (a0 - u) * np.where(lagged, T, 0.0) / h * (1.0 - decay), u)
        step = rate * h
        bounded = rate > 0.0
        limited = bounded & (np.abs(a1 - a0) > step)
        # a motor without lag but with a rate limit that reaches its command within the substep: a ramp
        # of |d| / rate s, then the command
        d = u - a0
        ramp = bounded & ~lagged & ~limited
        mean = np.where(ramp, a0 + d * (1.0 - np.abs(d) / (2.0 * np.where(bounded, step, 1.0))), mean)
        a1 = np.where(limited, a0 + np.clip(a1 - a0, -step, step), a1)
        self.output = a1
        return np.where(limited, 0.5 * (a0 + a1), mean)

    def _substep_one(self, u: list, h: float) -> np.ndarray:
        """substep of the one run, u (m,) floats; (1, m)."""
        outputs, means = [], []
        for a0, T, rate, c in zip(self.output[0].tolist(), self.T[0].tolist(), self.rate[0].tolist(), u):
            if T > 0.0:
                decay = math.exp(-h / T)
                a1, mean = c + (a0 - c) * decay, c + (a0 - c) * T / h * (1.0 - decay)
            else:
                a1 = mean = c
            step = rate * h
            if rate > 0.0 and abs(a1 - a0) > step:
                a1 = a0 + min(max(a1 - a0, -step), step)
                mean = 0.5 * (a0 + a1)
            elif rate > 0.0 and T <= 0.0:  # reaches its command within the substep: a ramp, then the command
                mean = a0 + (c - a0) * (1.0 - abs(c - a0) / (2.0 * step))
            outputs.append(a1)
            means.append(mean)
        self.output = np.array([outputs])
        return np.array([means])

    def keep(self, index: np.ndarray) -> None:
        self.T, self.rate, self.output = self.T[index], self.rate[index], self.output[index]


def hover_start(inputs: str, hover_forces_n: np.ndarray) -> np.ndarray:
    """(R, m): the actuators' outputs at the start, the hover input of each run (physical: (M + m) g and
    no torque; virtual: no force beyond the hover's)."""
    runs = len(hover_forces_n)
    if inputs == PHYSICAL:
        return np.column_stack([hover_forces_n, np.zeros(runs)])
    return np.zeros((runs, n_inputs(inputs)))


