"""The filter as the estimator's parameters (uav_payload_core.parameters.ESTIMATOR_PARAMETERS) configure it."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES
from uav_payload_core.model import equilibrium_input
from uav_payload_core.motors import per_input

from .hinf_filter import N_FORCE_STATES, PAYLOAD_PARAMETERS, HinfKalmanFilter


def filter_from_parameters(values: dict[str, Any], first_measurements, actuators_start=None, *,
                           sensed=(True,) * N_MEASUREMENTS) -> HinfKalmanFilter:
    """A filter of R runs, each started at its first measurement (R, 4) (positions) with zero velocities;
    of those positions, the ones not sensed ((4,) bools: the first sample did not read them) of prior std
    unsensed_initial_std, the others of measurement_noise_std (and, with wind_force_noise_n2_s > 0, a zero
    force on the UAV of std wind_force_initial_std_n; with the motors modelled, their outputs at
    actuators_start (R, m), default the hover input, of std motor_initial_std; with payload_estimation,
    the model's payload mass and link length, of std payload_initial_std)."""
    force_states = values['wind_force_noise_n2_s'] > 0.0
    n_force = N_FORCE_STATES if force_states else 0
    n_payload = len(PAYLOAD_PARAMETERS) if values['payload_estimation'] else 0
    first_measurements = np.asarray(first_measurements, dtype=float)
    if first_measurements.ndim != 2 or first_measurements.shape[1] != N_MEASUREMENTS:
        msg = f'first_measurements must have shape (runs, {N_MEASUREMENTS}), got {first_measurements.shape}'
        raise ValueError(msg)
    if len(sensed) != N_MEASUREMENTS:
        msg = f'sensed must say for each of the {N_MEASUREMENTS} measured positions, got {len(sensed)}'
        raise ValueError(msg)
    runs, inputs, params = len(first_measurements), values['inputs'], physical_params(values)
    T = per_input(inputs, values['filter_lift_time_constant_s'], values['filter_torque_time_constant_s'])
    motors = any(T)
    n_motors = len(T) if motors else 0
    x0 = np.zeros((runs, N_STATES + n_force + n_payload + n_motors))
    x0[:, list(MEASURED_INDEX)] = first_measurements
    std = np.full(x0.shape[1], values['initial_velocity_std'])
    std[list(MEASURED_INDEX)] = np.where(np.asarray(sensed, dtype=bool), values['measurement_noise_std'],
                                         values['unsensed_initial_std'])
    std[N_STATES:N_STATES + n_force] = values['wind_force_initial_std_n']
    # the random walks' variances per step; the H-infinity bound weighs the 8 states only
    q_extra = [values['wind_force_noise_n2_s'] * values['Ts']] * n_force
    if n_payload:
        payload = slice(N_STATES + n_force, N_STATES + n_force + n_payload)
        x0[:, payload] = [getattr(params, k) for k in PAYLOAD_PARAMETERS]
        std[payload] = values['payload_initial_std']
        q_extra += list(np.square(values['payload_noise_std']))
    if motors:
        start = (np.tile(equilibrium_input(params, inputs), (runs, 1)) if actuators_start is None
                 else np.asarray(actuators_start, dtype=float))
        if start.shape != (runs, n_motors) or not np.isfinite(start).all():
            msg = f'actuators_start must be finite with shape ({runs}, {n_motors}), got {start.shape}'
            raise ValueError(msg)
        x0[:, N_STATES + n_force + n_payload:] = start
        std[N_STATES + n_force + n_payload:] = per_input(inputs, *values['motor_initial_std'])
        q_extra += list(np.square(per_input(inputs, *values['motor_noise_std'])))
    return HinfKalmanFilter(
        params,
        Q=np.diag(list(values['process_noise_diag']) + q_extra),
        R=np.diag(np.square(values['measurement_noise_std'])),
        theta=values['theta'],
        W=np.diag(list(values['weight_diag']) + [0.0] * (n_force + n_payload + n_motors)),
        Ts=values['Ts'],
        x0=x0,
        P0=np.diag(np.square(std)),
        inputs=inputs,
        uav_force_states=force_states,
        motor_time_constants_s=T if motors else None,
        payload_states=bool(n_payload),
    )
