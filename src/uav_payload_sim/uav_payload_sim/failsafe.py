"""The vehicle's own failsafe, the plant side of the link: which input the plant applies.

While commands come, the plant applies them (EXTERNAL). After command_timeout_s without a valid
command the vehicle flies itself with the loss action: HOLD (an onboard LQR from the one model,
linearised at hover, holds the position where the link was lost), LAND (the same law tracks a
descent at land_speed_m_s down to the ground) or CUT (no thrust, no torque). When commands come
back the plant hands over to them bumplessly (HANDOVER): the applied input moves from the onboard
law's to the external one linearly over handover_s, so neither a jump in the input nor a wrong
hold point reaches the vehicle. A touch-down ends it all (LANDED or CRASHED, see core.ground).

The onboard law reads the true state: a flight controller has its own sensors and estimator on
board, which this simulation does not model.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from uav_payload_core.checks import as_vector, positive_scalar
from uav_payload_core.feedback import ActuatorLimits, lqr_gain, saturate_runs
from uav_payload_core.layout import N_STATES, PHYSICAL, Y, Z, ZDOT, n_inputs
from uav_payload_core.model import Params, equilibrium_input, hover_jacobians
from uav_payload_core.parameters import CONTROLLER_PARAMETERS, spec_table

#: Weights of the onboard hold law: the controller's defaults (position first, then the swing and the roll).
HOLD_STATE_WEIGHTS = tuple(spec_table(CONTROLLER_PARAMETERS)['Q_diag'].default)
HOLD_INPUT_WEIGHT = spec_table(CONTROLLER_PARAMETERS)['r'].default
TRANSITIONS_KEPT = 100


#: commands must be this fresh (a share of command_timeout_s) to begin a handover: commands that come
#: about command_timeout_s late (a controller catching up) would otherwise start and abort a handover
#: every step, each abort a failsafe entry of its own
HANDOVER_FRESHNESS = 0.5


class Mode(str, Enum):
    """What the plant applies."""

    EXTERNAL = 'external'  # the commands on the command topic
    HOLD = 'hold'  # failsafe: the onboard law holds the position where commands stopped
    LAND = 'land'  # failsafe: the onboard law descends to the ground
    CUT = 'cut'  # failsafe: motors off
    HANDOVER = 'handover'  # commands are back: blending from the onboard law to them
    LANDED = 'landed'  # on the ground, at rest
    CRASHED = 'crashed'  # hit the ground too fast

    @property
    def failsafe(self) -> bool:
        """The vehicle flies itself (a loss action)."""
        return self in (Mode.HOLD, Mode.LAND, Mode.CUT)

    @property
    def on_ground(self) -> bool:
        """Terminal: the plant has stopped."""
        return self in (Mode.LANDED, Mode.CRASHED)


LOSS_ACTIONS: tuple[str, ...] = (Mode.HOLD.value, Mode.LAND.value, Mode.CUT.value)


@dataclass(frozen=True)
class FailsafeSettings:
    """command_timeout_s: silence (s) before the loss action; loss_action: 'hold', 'land' or 'cut';
    handover_s: blend time (s) back to the commands (0: at once); land_speed_m_s: descent speed
    (m/s); lift_force_max_n, roll_torque_max_nm: the onboard law's actuator limits (N, N m)."""

    command_timeout_s: float = 0.1
    loss_action: str = Mode.HOLD.value
    handover_s: float = 0.5
    land_speed_m_s: float = 0.5
    lift_force_max_n: float = 30.0
    roll_torque_max_nm: float = 2.0

    def __post_init__(self) -> None:
        if self.loss_action not in LOSS_ACTIONS:
            msg = f'loss_action must be one of {LOSS_ACTIONS}, got {self.loss_action!r}'
            raise ValueError(msg)
        for name in ('command_timeout_s', 'land_speed_m_s', 'lift_force_max_n', 'roll_torque_max_nm'):
            positive_scalar(name, getattr(self, name))
        if not (math.isfinite(self.handover_s) and self.handover_s >= 0.0):
            msg = f'handover_s must be finite and >= 0, got {self.handover_s!r}'
            raise ValueError(msg)

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> FailsafeSettings:
        """The settings of validated sim parameter values."""
        return cls(values['command_timeout_s'], values['command_loss_action'], values['handover_s'],
                   values['land_speed_m_s'], values['onboard_lift_force_max_n'], values['onboard_roll_torque_max_nm'])


class HoverHold:
    """The onboard stabilising law: u = u_eq - K (x - x_target), the hover LQR gain (feedback.lqr_gain)
    with the controller's default weights, saturated to the onboard limits: lift force in [0, max]
    (virtual: the world force's magnitude), torque within +-max."""

    def __init__(self, params: Params, inputs: str, lift_force_max_n: float, roll_torque_max_nm: float) -> None:
        self.params = params
        self.inputs = inputs
        self.u_eq = equilibrium_input(params, inputs)
        A, B = hover_jacobians(params, inputs)
        _, self.gain = lqr_gain(A, B, np.diag(HOLD_STATE_WEIGHTS), HOLD_INPUT_WEIGHT, where='at hover')
        self.closed_loop_eigenvalues = np.linalg.eigvals(A - B @ self.gain)
        self.limits = ActuatorLimits(0.0, lift_force_max_n, roll_torque_max_nm)

    def input(self, x, target) -> np.ndarray:
        """The input (n_inputs,) for state x (8,) towards the target state (8,)."""
        u = self.u_eq - self.gain @ (np.asarray(x, dtype=float) - target)
        return self.clip(u)

    def clip(self, u: np.ndarray) -> np.ndarray:
        """u within the onboard limits."""
        return saturate_runs(np.asarray(u, dtype=float)[None, :], self.limits, self.inputs, self.params.hover_force_n)[0][0]

    def motors_off(self) -> np.ndarray:
        """No thrust and no torque, in the plant's convention."""
        if self.inputs == PHYSICAL:
            return np.zeros(2)
        return np.array([0.0, -self.params.hover_force_n, 0.0])


class FlightModes:
    """The mode machine. Times are on the caller's clock in s (wall time in real time, simulated time
    in lockstep). transitions: (time s, old mode, new mode, why) of the latest changes, oldest first."""

    def __init__(self, params: Params, inputs: str, settings: FailsafeSettings, now_s: float) -> None:
        self.settings = settings
        self.law = HoverHold(params, inputs, settings.lift_force_max_n, settings.roll_torque_max_nm)
        self.n_inputs = n_inputs(inputs)
        # until the first command the vehicle holds where it starts; that command takes over at once
        # (at rest at the target the hold law's input is the equilibrium input: nothing to blend)
        self.mode = Mode.HOLD
        self.awaiting_first_command = True
        self.commands = 0
        self.external = self.law.u_eq.copy()
        self.last_command_s = now_s
        self.target = np.zeros(N_STATES)
        self.entered_s = now_s
        self.failsafe_mode = Mode(settings.loss_action)
        self.failsafe_since_s = now_s
        # the latest changes (a flapping link must not grow memory)
        self.transitions: deque[tuple[float, Mode, Mode, str]] = deque(maxlen=TRANSITIONS_KEPT)
        self.failsafe_entries = 0
        self.transitions_total = 0

    def start(self, now_s: float, x) -> None:
        """The plant starts stepping now from x (8,): the hold target until the first command."""
        self.last_command_s = now_s
        self.target = np.zeros(N_STATES)
        self.target[Y], self.target[Z] = x[Y], x[Z]

    def configure(self, settings: FailsafeSettings) -> None:
        """New settings, from the next step on (the hold law's limits too)."""
        self.settings = settings
        self.law.limits = ActuatorLimits(0.0, settings.lift_force_max_n, settings.roll_torque_max_nm)

    def command(self, u, now_s: float) -> None:
        """A valid external command (n_inputs,) arrived at now_s."""
        self.external = as_vector('u', u, self.n_inputs).copy()
        self.last_command_s = now_s
        self.commands += 1

    def touchdown(self, crashed: bool, now_s: float, why: str) -> None:
        """The plant touched the ground: the end of the flight."""
        self._enter(Mode.CRASHED if crashed else Mode.LANDED, now_s, why)

    def input(self, x, now_s: float) -> np.ndarray:
        """The input to apply for the next step from state x (8,) at now_s."""
        mode, s = self.mode, self.settings
        if mode.on_ground:
            return self.law.motors_off()
        silent_s = now_s - self.last_command_s
        if self.awaiting_first_command:
            if not self.commands:
                return self.law.input(x, self.target)
            self.awaiting_first_command = False
            self._enter(Mode.EXTERNAL, now_s, 'first command')
            return self.external
        if mode in (Mode.EXTERNAL, Mode.HANDOVER) and silent_s > s.command_timeout_s:
            self._enter_failsafe(x, now_s, silent_s)
        elif mode.failsafe and silent_s <= HANDOVER_FRESHNESS * s.command_timeout_s:
            self._enter(Mode.HANDOVER, now_s, f'commands again after {now_s - self.failsafe_since_s:.2f} s')
        mode = self.mode
        if mode == Mode.EXTERNAL:
            return self.external
        if mode == Mode.HANDOVER:
            share = 1.0 if s.handover_s == 0.0 else (now_s - self.entered_s) / s.handover_s
            if share >= 1.0:
                self._enter(Mode.EXTERNAL, now_s, 'handover complete')
                return self.external
            # the onboard law goes on as it was (same target) while its share fades: no jump either way
            return (1.0 - share) * self._onboard(x, now_s) + share * self.external
        return self._onboard(x, now_s)

    def _onboard(self, x, now_s: float) -> np.ndarray:
        """The loss action's input, its target as set when the failsafe began."""
        if self.failsafe_mode == Mode.CUT:
            return self.law.motors_off()
        if self.failsafe_mode == Mode.LAND:
            target = self.target.copy()
            target[Z] -= self.settings.land_speed_m_s * (now_s - self.failsafe_since_s)
            target[ZDOT] = -self.settings.land_speed_m_s
            return self.law.input(x, target)
        return self.law.input(x, self.target)

    def _enter_failsafe(self, x, now_s: float, silent_s: float) -> None:
        if self.mode == Mode.EXTERNAL:  # from a handover the failsafe goes on with its target
            self.target = np.zeros(N_STATES)
            self.target[Y], self.target[Z] = x[Y], x[Z]
            self.failsafe_mode = Mode(self.settings.loss_action)
            self.failsafe_since_s = now_s
        self.failsafe_entries += 1
        self._enter(self.failsafe_mode, now_s, f'no command for {silent_s:.2f} s')

    def _enter(self, mode: Mode, now_s: float, why: str) -> None:
        if mode == self.mode:
            return
        self.transitions.append((now_s, self.mode, mode, why))
        self.transitions_total += 1
        self.mode = mode
        self.entered_s = now_s
