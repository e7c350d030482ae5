"""The filter as the estimator's parameters (uav_payload_core.parameters.ESTIMATOR_PARAMETERS) configure it."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.layout import MEASURED_INDEX, N_STATES

from .hinf_filter import HinfKalmanFilter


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
