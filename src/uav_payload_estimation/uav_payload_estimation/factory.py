"""The filter as the estimator's parameters (uav_payload_core.parameters.ESTIMATOR_PARAMETERS) configure it."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES

from .hinf_filter import N_FORCE_STATES, HinfKalmanFilter


def filter_from_parameters(values: dict[str, Any], first_measurements) -> HinfKalmanFilter:
    """A filter of R runs, each started at its first measurement (R, 4) (positions) with zero velocities
    (and, with wind_force_noise_n2_s > 0, a zero force on the UAV of std wind_force_initial_std_n)."""
    force_states = values['wind_force_noise_n2_s'] > 0.0
    extra = N_FORCE_STATES if force_states else 0
    first_measurements = np.asarray(first_measurements, dtype=float)
    if first_measurements.ndim != 2 or first_measurements.shape[1] != N_MEASUREMENTS:
        msg = f'first_measurements must have shape (runs, {N_MEASUREMENTS}), got {first_measurements.shape}'
        raise ValueError(msg)
    x0 = np.zeros((len(first_measurements), N_STATES + extra))
    x0[:, list(MEASURED_INDEX)] = first_measurements
    std = np.full(N_STATES + extra, values['initial_velocity_std'])
    std[list(MEASURED_INDEX)] = values['measurement_noise_std']
    std[N_STATES:] = values['wind_force_initial_std_n']
    # the random walk's variance per step; the H-infinity bound weighs the 8 states only
    q_force = [values['wind_force_noise_n2_s'] * values['Ts']] * extra
    return HinfKalmanFilter(
        physical_params(values),
        Q=np.diag(list(values['process_noise_diag']) + q_force),
        R=np.diag(np.square(values['measurement_noise_std'])),
        theta=values['theta'],
        W=np.diag(list(values['weight_diag']) + [0.0] * extra),
        Ts=values['Ts'],
        x0=x0,
        P0=np.diag(np.square(std)),
        inputs=values['inputs'],
        uav_force_states=force_states,
    )
