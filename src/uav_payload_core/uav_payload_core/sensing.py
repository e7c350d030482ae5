"""What each sensor channel measures, h(x, u), and its Jacobian dh/dx: one definition for the
plant's sensors and the filter's measurement update.

Channels, by the JointState names the measurement topic carries them under:

- ``y``, ``z``, ``theta``, ``phi``: the state's own entries (m, m, rad, rad): the vehicle's
  position (GNSS), the link angle (an encoder or a camera) and the roll (the attitude estimate).
- ``payload_y``, ``payload_z``: the payload's world position (m), (y + l sin theta, z - l cos theta),
  as a GNSS receiver on the payload gives it.
- ``accel_y``, ``accel_z``: the accelerometer's specific force in the vehicle's body frame (m/s^2):
  the acceleration without gravity, R(phi)' (yddot, zddot + g). At rest it reads (0, g). The cable's
  pull on the vehicle shows in it, which is what makes theta observable without a payload sensor.
  It depends on the input: a reading at step k is taken with the input held over the step before.

A reading of the specific force is instantaneous here (no accelerometer bandwidth or vibration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .layout import N_STATES, PHI, THETA, YDOT, Z, ZDOT, Y, n_inputs
from .model import NO_LOADS, Loads, Params, _derivative, check_inputs, jacobians_unchecked, payload_position, \
    state_derivative_batch, uav_force_jacobian_unchecked

#: Every channel a measurement can carry, and its unit.
CHANNELS: tuple[str, ...] = ('y', 'z', 'theta', 'phi', 'payload_y', 'payload_z', 'accel_y', 'accel_z')
CHANNEL_UNITS: dict[str, str] = {'y': 'm', 'z': 'm', 'theta': 'rad', 'phi': 'rad', 'payload_y': 'm',
                                 'payload_z': 'm', 'accel_y': 'm/s^2', 'accel_z': 'm/s^2'}
_STATE_CHANNELS = {'y': Y, 'z': Z, 'theta': THETA, 'phi': PHI}
_PAYLOAD = ('payload_y', 'payload_z')
_ACCEL = ('accel_y', 'accel_z')


class ChannelError(ValueError):
    """A measurement names a channel that does not exist, or names one twice."""


def check_channels(channels: Sequence[str]) -> tuple[str, ...]:
    """channels as a tuple; ChannelError if one is unknown or repeated, or there are none."""
    channels = tuple(channels)
    unknown = [c for c in channels if c not in CHANNELS]
    if unknown:
        msg = f'unknown measurement channel(s) {unknown}; the channels are {CHANNELS}'
        raise ChannelError(msg)
    if len(set(channels)) != len(channels) or not channels:
        msg = f'measurement channels must be distinct and at least one, got {list(channels)}'
        raise ChannelError(msg)
    return channels


class MeasurementModel:
    """h(x, u) and dh/dx of a set of channels for the model params and input convention inputs.

    x (8,) float sequence, u the input held over the step before (n_inputs,), loads the external loads
    (the plant's sensors read the true specific force; the filter's model knows none)."""

    def __init__(self, channels: Sequence[str], params: Params, inputs: str) -> None:
        self.channels = check_channels(channels)
        self.params = params
        self.inputs = check_inputs(inputs)
        self.needs_input = any(c in _ACCEL for c in self.channels)

    def h(self, x, u=None, loads: Loads = NO_LOADS) -> np.ndarray:
        """The channels' noise-free values (k,) at (x, u)."""
        payload = payload_position(x, self.params)
        accel = self._specific_force_body(x, u, loads) if self.needs_input else None
        return np.array(_pick(self.channels, x, payload, accel), dtype=float)

    def H(self, x, u=None, uav_y_n: float = 0.0, uav_z_n: float = 0.0,
          uav_force_columns: bool = False, input_columns: bool = False) -> np.ndarray:
        """dh/dx (k, 8) at (x (8,), u) with the world force (uav_y_n, uav_z_n) on the UAV (the filter's
        model: none, or its estimate of it). uav_force_columns: with dh/d(that force) after (2 columns);
        input_columns: with dh/du after those (m columns: a filter whose state holds the motors' outputs)."""
        p = self.params
        m = n_inputs(self.inputs) if input_columns else 0
        H = np.zeros((len(self.channels), N_STATES + (2 if uav_force_columns else 0) + m))
        if self.needs_input:
            A, B = jacobians_unchecked(list(x), list(u), p, self.inputs, uav_y_n, uav_z_n)
            if uav_force_columns:
                A = np.hstack([A, uav_force_jacobian_unchecked(x[THETA], p)])
            if input_columns:
                A = np.hstack([A, B])
            a_by, a_bz = self._specific_force_body(x, u, Loads(uav_y_n=uav_y_n, uav_z_n=uav_z_n))
            sp, cp = math.sin(x[PHI]), math.cos(x[PHI])
            # a_b = R(phi)' s with s = (yddot, zddot + g): ds/dx are A's rows of yddot and zddot
            d_by = cp * A[YDOT] + sp * A[ZDOT]
            d_bz = -sp * A[YDOT] + cp * A[ZDOT]
            d_by[PHI] += a_bz
            d_bz[PHI] -= a_by
        for row, name in enumerate(self.channels):
            if name in _STATE_CHANNELS:
                H[row, _STATE_CHANNELS[name]] = 1.0
            elif name == 'payload_y':
                H[row, Y], H[row, THETA] = 1.0, p.l * math.cos(x[THETA])
            elif name == 'payload_z':
                H[row, Z], H[row, THETA] = 1.0, p.l * math.sin(x[THETA])
            else:
                H[row] = d_by if name == 'accel_y' else d_bz
        return H

    def _specific_force_body(self, x, u, loads: Loads) -> tuple[float, float]:
        if u is None:
            msg = f'the channels {[c for c in self.channels if c in _ACCEL]} need the input held (u)'
            raise ValueError(msg)
        xdot = _derivative(list(x), list(u), self.params, self.inputs, loads)
        return _body_frame(xdot[YDOT], xdot[ZDOT] + self.params.g, x[PHI], math.sin, math.cos)

    def values_batch(self, x: np.ndarray, u: np.ndarray | None, params, loads: Loads = NO_LOADS) -> np.ndarray:
        """h of R runs at once (the plant's sensors): x (8, R), u (m, R) the input held, params a BatchParams
        (each run's own) or Params, loads of (R,) arrays or floats; returns (k, R). The same equations as
        h, through the model's batch derivative."""
        payload = payload_position(x, params, np.sin, np.cos)
        if self.needs_input:
            if u is None:
                self._specific_force_body(x[:, 0], None, loads)  # the error h gives
            xdot = state_derivative_batch(x, u, params, self.inputs, loads)
            accel = _body_frame(xdot[YDOT], xdot[ZDOT] + params.g, x[PHI], np.sin, np.cos)
        else:
            accel = None
        return np.array(_pick(self.channels, x, payload, accel), dtype=float)


def _pick(channels, x, payload, accel) -> list:
    """Each channel's value from the state x (entries or rows), the payload's position and the specific force."""
    return [x[_STATE_CHANNELS[name]] if name in _STATE_CHANNELS else
            payload[_PAYLOAD.index(name)] if name in _PAYLOAD else accel[_ACCEL.index(name)] for name in channels]


def _body_frame(s_y, s_z, phi, sin, cos):
    """A world vector (s_y, s_z) in the vehicle's body frame, R(phi)' s (floats or arrays)."""
    sp, cp = sin(phi), cos(phi)
    return cp * s_y + sp * s_z, -sp * s_y + cp * s_z
