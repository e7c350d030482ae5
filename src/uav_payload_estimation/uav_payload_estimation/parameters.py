"""Declarations of the estimator's parameters (see uav_payload_sim.parameters)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_sim.config import physical_params
from uav_payload_sim.layout import MEASURED_INDEX, N_STATES
from uav_payload_sim.parameters import ParamSpec

from .hinf_filter import HinfKalmanFilter

ESTIMATOR_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('theta', 1e-3, '', 'H-infinity level of the filter (0: Kalman filter)', low=0.0, high=1e6),
    ParamSpec('weight_diag', [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0], '',
              'diagonal of W, the weight of the estimation error the filter bounds', kind='float_array',
              length=8, low=0.0, high=1e6),
    ParamSpec('process_noise_diag', [1e-6, 1e-3, 1e-6, 1e-3, 1e-6, 1e-3, 1e-6, 1e-3], 'SI^2',
              'diagonal of the process noise covariance Q per sampling period', kind='float_array', length=8,
              low=0.0, high=1e6, exclusive_low=True),
    ParamSpec('measurement_noise_std', [0.01, 0.01, 0.005, 0.005], 'm, m, rad, rad',
              'standard deviation assumed for the measurements of y, z, theta, phi', kind='float_array',
              length=4, low=0.0, high=1e3, exclusive_low=True),
    ParamSpec('initial_velocity_std', 1.0, 'm/s, rad/s',
              'prior standard deviation of the velocities at the first measurement', low=0.0, high=1e3,
              exclusive_low=True),
    ParamSpec('max_prediction_steps', 50, 'steps',
              'steps the estimator predicts through missing measurements before it reports an error and '
              'restarts from the next measurement', kind='int', low=1, high=100000),
)


def filter_from_parameters(values: dict[str, Any], first_measurement) -> HinfKalmanFilter:
    """A filter started at the first measurement (positions) with zero velocities."""
    x0 = np.zeros(N_STATES)
    x0[list(MEASURED_INDEX)] = first_measurement
    std = np.full(N_STATES, values['initial_velocity_std'])
    std[list(MEASURED_INDEX)] = values['measurement_noise_std']
    return HinfKalmanFilter(
        physical_params(values),
        Q=np.diag(values['process_noise_diag']),
        R=np.diag(np.square(values['measurement_noise_std'])),
        theta=values['theta'],
        W=np.diag(values['weight_diag']),
        Ts=values['Ts'],
        x0=x0,
        P0=np.diag(np.square(std)),
        inputs=values['inputs'],
    )
