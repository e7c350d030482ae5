"""The controllers as the controller's parameters (uav_payload_core.parameters.CONTROLLER_PARAMETERS)
configure them, and run-time reconfiguration."""

from __future__ import annotations

import functools
from importlib.metadata import entry_points
from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.parameters import LAWS_GROUP, registered_laws

from .base import Controller, Law
from .reference import MoveLimits, ReferenceGenerator


@functools.cache
def law(kind: str) -> Law:
    """The registered law of this controller_type (its entry point in LAWS_GROUP, loaded on first use:
    offline, NMPC's CasADi is imported only when NMPC flies; the node loads them all, load_laws);
    ValueError if none is registered."""
    for entry in entry_points(group=LAWS_GROUP):
        if entry.name == kind:
            found = entry.load()
            if not isinstance(found, Law) or found.kind != kind:
                msg = f"entry point {entry.value} of '{kind}' in {LAWS_GROUP} is not the Law of '{kind}'"
                raise ValueError(msg)
            return found
    msg = f"no law '{kind}' is registered (entry points {LAWS_GROUP}: {', '.join(registered_laws())})"
    raise ValueError(msg)


def load_laws() -> tuple[Law, ...]:
    """Every registered law, loaded now with its modules. The controller node does this before its loop
    runs: a law switched to at run time is built off the loop's thread, but importing its extensions there
    (numba's 0.5 s, CasADi's) holds the GIL the loop needs for longer than its commands may wait (the
    vehicle's failsafe tripped on a switch from LQR to H-infinity). The H-infinity law's compiled Riccati
    steps are loaded from numba's cache too (0.19 s: the first step of the loop took 0.1 s without)."""
    from .riccati import compile_kernels  # with the laws: numba is an import of the H-infinity law's

    laws = tuple(law(kind) for kind in registered_laws())
    compile_kernels()
    return laws


def controller_from_parameters(values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> Controller:
    """The configured law of validated shared + controller values for R runs (1: the node's); newton: the
    H-infinity law's chord and Newton solve of R > 1 runs (False: the Schur solve every step). ValueError
    if they do not fit."""
    return law(values['controller_type']).controller.from_parameters(values, runs, newton=newton)


def reconfigure(controller: Controller, values: dict[str, Any]) -> Controller:
    """The controller for changed values: the same object updated where only its settings changed, a new
    one (of as many runs) where controller_type did. ValueError (nothing changed) if the values do not fit."""
    if values['controller_type'] != controller.kind:
        return controller_from_parameters(values, controller.runs)
    controller.configure(values)
    return controller


def setpoint_in_envelope(values: dict[str, Any], setpoint_yz) -> bool:
    """True if (y, z) is finite and inside the configured envelope."""
    (y_lo, y_hi), (z_lo, z_hi) = values['setpoint_y_range_m'], values['setpoint_z_range_m']
    y, z = float(setpoint_yz[0]), float(setpoint_yz[1])
    return bool(np.isfinite(y) and np.isfinite(z) and y_lo <= y <= y_hi and z_lo <= z <= z_hi)


def move_limits(values: dict[str, Any]) -> MoveLimits:
    """The reference's limits of validated controller values."""
    return MoveLimits(values['reference_max_speed_m_s'], values['reference_max_acceleration_m_s2'],
                      values['reference_smoothing_rad_s'])


def reference_from_parameters(values: dict[str, Any]) -> ReferenceGenerator:
    """The reference generator of validated shared + controller values (the controller's model)."""
    return ReferenceGenerator(physical_params(values), values['inputs'], values['Ts'], move_limits(values),
                              mode=values['reference_mode'], target=values['reference_target'])
