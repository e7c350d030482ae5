"""The simulated plant: true state, disturbance forces and noisy sensors, stepped every Ts."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uav_payload_core.checks import as_vector
from uav_payload_core.ground import PAYLOAD, UAV, Ground, Touchdown
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES, n_inputs
from uav_payload_core.model import BatchParams, Params, check_inputs, rk4_batch, rk4_unchecked


@dataclass(frozen=True)
class Disturbance:
    """External force on the UAV in the world frame (N): constant wind, a sinusoidal gust
    of the given amplitude and period, and white noise drawn once per sampling period; and
    quadratic drag -k |v| v on the payload (k in N s^2/m^2, still air)."""

    wind_force_n: tuple[float, float] = (0.0, 0.0)
    gust_amplitude_n: tuple[float, float] = (0.0, 0.0)
    gust_period_s: float = 4.0
    force_noise_std_n: tuple[float, float] = (0.0, 0.0)
    payload_drag_n_s2_m2: float = 0.0

    def force(self, t: float, rng: np.random.Generator) -> tuple[float, float]:
        """(dy, dz) in N at time t (s)."""
        phase = math.sin(2.0 * math.pi * t / self.gust_period_s)
        dy = self.wind_force_n[0] + self.gust_amplitude_n[0] * phase
        dz = self.wind_force_n[1] + self.gust_amplitude_n[1] * phase
        if self.force_noise_std_n[0] > 0.0 or self.force_noise_std_n[1] > 0.0:
            noise = rng.standard_normal(2)
            dy += self.force_noise_std_n[0] * noise[0]
            dz += self.force_noise_std_n[1] * noise[1]
        return dy, dz


class Plant:
    """The true system. rng: the generator for disturbance and sensor noise (seeded by the caller).
    ground: the plane it touches down on (None: no ground); after a touch-down (self.touchdown) the
    plant stays at rest where it touched."""

    def __init__(
        self,
        params: Params,
        *,
        inputs: str,
        x0,
        Ts: float,
        rng: np.random.Generator,
        substeps: int = 1,
        sensor_noise_std=(0.0, 0.0, 0.0, 0.0),
        disturbance: Disturbance | None = None,
        sensor_bias=(0.0, 0.0, 0.0, 0.0),
        mass_step: tuple[float, float] | None = None,
        ground: Ground | None = None,
    ) -> None:
        """mass_step: (time s, new payload mass kg), or None. ValueError if x0 is on or below the ground."""
        self.params = params
        self.inputs = check_inputs(inputs)
        self.x = as_vector('x0', x0, N_STATES).tolist()
        self.Ts = Ts
        self.substeps = substeps
        self.rng = rng
        self.sensor_noise_std = as_vector('sensor_noise_std', sensor_noise_std, len(MEASURED_INDEX))
        self.disturbance = disturbance if disturbance is not None else Disturbance()
        self.sensor_bias = as_vector('sensor_bias', sensor_bias, len(MEASURED_INDEX))
        self.mass_step = mass_step
        self.ground = ground
        self.touchdown: Touchdown | None = None
        self.k = 0
        self._reading: tuple[int, np.ndarray] | None = None  # (step, measurement) of the last measure()
        if ground is not None and ground.contact(self.x, params, 0.0) is not None:
            msg = f'the initial state has the vehicle on or below the ground (height {ground.height_m:g} m)'
            raise ValueError(msg)

    @property
    def t(self) -> float:
        """Simulated time of the current state (s)."""
        return self.k * self.Ts

    @property
    def state(self) -> np.ndarray:
        """True state (8,)."""
        return np.array(self.x)

    def measure(self) -> np.ndarray:
        """Noisy y, z, theta, phi (m, m, rad, rad) of the current state, sampled once a step: asked
        again in the same step (a lockstep re-send of the step) it gives the same reading, so the noise
        of every later step does not depend on how often a step went out."""
        if self._reading is None or self._reading[0] != self.k:
            clean = np.array([self.x[i] for i in MEASURED_INDEX])
            noise = self.sensor_noise_std * self.rng.standard_normal(len(MEASURED_INDEX))
            self._reading = (self.k, clean + self.sensor_bias + noise)
        return self._reading[1].copy()

    def advance(self, u) -> None:
        """Hold u (2,) physical or (3,) virtual for one sampling period."""
        uv = as_vector('u', u, n_inputs(self.inputs))
        if self.touchdown is not None:
            self.k += 1  # on the ground: time goes on, the vehicle stays
            return
        if self.mass_step is not None and self.t >= self.mass_step[0] - 1e-9:
            self.params = replace(self.params, m=self.mass_step[1])  # the load is picked up
            self.mass_step = None
        dy, dz = self.disturbance.force(self.t, self.rng)
        x = rk4_unchecked(self.x, uv.tolist(), self.params, self.Ts, self.inputs, self.substeps, dy, dz,
                          self.disturbance.payload_drag_n_s2_m2)
        if not all(math.isfinite(v) for v in x):
            msg = f'plant state became non-finite at t = {self.t:.2f} s'
            raise FloatingPointError(msg)
        self.k += 1
        if self.ground is not None:
            self.touchdown = self.ground.contact(x, self.params, self.t)
            if self.touchdown is not None:
                x = self.ground.rest(x, self.params)
        self.x = x


def disturbance_from_parameters(values: dict[str, Any]) -> Disturbance:
    """The Disturbance of validated sim parameter values."""
    return Disturbance(tuple(values['wind_force_n']), tuple(values['gust_amplitude_n']), values['gust_period_s'],
                       tuple(values['force_noise_std_n']), values['payload_drag_n_s2_m2'])


def plant_from_parameters(values: dict[str, Any], physical: Params, x0=None) -> Plant:
    """A Plant from validated shared + sim parameter values; x0 overrides initial_state."""
    return Plant(
        physical,
        inputs=values['inputs'],
        x0=values['initial_state'] if x0 is None else x0,
        Ts=values['Ts'],
        rng=np.random.default_rng(values['seed']),
        substeps=values['integration_substeps'],
        sensor_noise_std=values['sensor_noise_std'],
        disturbance=disturbance_from_parameters(values),
        sensor_bias=values['sensor_bias'],
        mass_step=((values['payload_mass_step_time_s'], values['payload_mass_step_kg'])
                   if values['payload_mass_step_kg'] > 0.0 else None),
        ground=ground_from_parameters(values),
    )


def ground_from_parameters(values: dict[str, Any]) -> Ground:
    """The Ground of validated sim parameter values."""
    return Ground(values['ground_height_m'], values['crash_speed_m_s'])


class BatchPlant:
    """Many plants side by side (one per run of a campaign batch), each the same as its own Plant:
    the same equations (model.rk4_batch), disturbances and sensors, and the same noise from a
    generator seeded as its Plant's, drawn in the same order.

    values: each run's validated shared + sim values (the same inputs, Ts and substeps); x0 (R, 8);
    n_steps: the steps that will be flown (the noise of all of them is drawn up front).
    """

    def __init__(self, values: list[dict[str, Any]], x0: np.ndarray, n_steps: int) -> None:
        first = values[0]
        for key in ('inputs', 'Ts', 'integration_substeps', 'g', 'ground_height_m', 'crash_speed_m_s'):
            if any(v[key] != first[key] for v in values):
                msg = f'every run of a batch needs the same {key}'
                raise ValueError(msg)
        self.inputs, self.Ts, self.substeps = first['inputs'], first['Ts'], first['integration_substeps']
        self.ground = ground_from_parameters(first)

        def column(key, width=None):
            return np.array([v[key] for v in values], dtype=float) if width is None else \
                np.array([v[key] for v in values], dtype=float).reshape(len(values), width)

        self.params = BatchParams(column('M'), column('m'), column('l'), column('J'), first['g'])
        self.x = np.array(x0, dtype=float).T.copy()  # (8, R): the model's batch layout
        self.sensor_noise_std = column('sensor_noise_std', 4)
        self.sensor_bias = column('sensor_bias', 4)
        self.wind = column('wind_force_n', 2)
        self.gust = column('gust_amplitude_n', 2)
        self.gust_period_s = column('gust_period_s')
        self.force_noise_std = column('force_noise_std_n', 2)
        self.drag = column('payload_drag_n_s2_m2')
        self.mass_step_time_s = column('payload_mass_step_time_s')
        self.mass_step_kg = column('payload_mass_step_kg')
        self.sensor_noise = np.empty((n_steps, len(values), N_MEASUREMENTS))
        self.force_noise = np.zeros((n_steps, len(values), 2))
        for r, v in enumerate(values):
            rng = np.random.default_rng(v['seed'])
            # a Plant draws the sensor noise of a step, then (with force noise) the force noise
            forced = self.force_noise_std[r, 0] > 0.0 or self.force_noise_std[r, 1] > 0.0
            draws = rng.standard_normal((n_steps, N_MEASUREMENTS + (2 if forced else 0)))
            self.sensor_noise[:, r] = draws[:, :N_MEASUREMENTS]
            if forced:
                self.force_noise[:, r] = draws[:, N_MEASUREMENTS:]
        self.k = 0

    @property
    def t(self) -> float:
        """Simulated time of the current states (s)."""
        return self.k * self.Ts

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""
        for name in ('sensor_noise_std', 'sensor_bias', 'wind', 'gust', 'gust_period_s', 'force_noise_std', 'drag',
                     'mass_step_time_s', 'mass_step_kg'):
            setattr(self, name, getattr(self, name)[index])
        self.sensor_noise, self.force_noise = self.sensor_noise[:, index], self.force_noise[:, index]
        self.params = BatchParams(self.params.M[index], self.params.m[index], self.params.l[index],
                                  self.params.J[index], self.params.g)
        self.x = self.x[:, index]

    def measure(self) -> np.ndarray:
        """Noisy y, z, theta, phi of every run (R, 4)."""
        clean = self.x[list(MEASURED_INDEX)].T
        return clean + self.sensor_bias + self.sensor_noise_std * self.sensor_noise[self.k]

    def advance(self, u: np.ndarray) -> np.ndarray:
        """Hold u (R, m) for one sampling period; returns the runs whose state became non-finite (R,) bool."""
        t = self.t
        stepped = (self.mass_step_kg > 0.0) & (t >= self.mass_step_time_s - 1e-9)
        if stepped.any():
            m = np.where(stepped, self.mass_step_kg, self.params.m)  # the load is picked up
            self.params = self.params._replace(m=m)
            self.mass_step_kg = np.where(stepped, 0.0, self.mass_step_kg)
        phase = np.sin(2.0 * np.pi * t / self.gust_period_s)
        force = self.wind + self.gust * phase[:, None] + self.force_noise_std * self.force_noise[self.k]
        self.x = rk4_batch(self.x, np.asarray(u, dtype=float).T, self.params, self.Ts, self.inputs, self.substeps,
                           force[:, 0], force[:, 1], self.drag)
        self.k += 1
        return ~np.isfinite(self.x).all(axis=0)

    def touchdowns(self) -> np.ndarray:
        """Per run (R,): '' while above the ground, else what the touch-down was (Touchdown.describe)."""
        touched, speed, payload_lower = self.ground.below(self.x, self.params.l)
        why = np.full(self.x.shape[1], '', dtype=object)
        for r in np.flatnonzero(touched):
            body = PAYLOAD if payload_lower[r] else UAV
            why[r] = Touchdown(self.t, body, float(speed[r]), bool(speed[r] > self.ground.crash_speed_m_s)).describe()
        return why
