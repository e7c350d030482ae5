"""The simulated plant: true state, disturbances (disturbances.py) and noisy sensors, stepped every Ts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uav_payload_core.cable import Cable, tension_n
from uav_payload_core.ground import Ground, Touchdown
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES
from uav_payload_core.model import NO_LOADS, BatchParams, Loads, Params, check_inputs, rk4_batch, rk4_unchecked

from uav_payload_core.motors import Motors, hover_start
from .disturbances import Disturbance, Disturbances
from .sampling import Arrival, SuiteSampler

_MEASURED = np.array(MEASURED_INDEX)


def _load_due(t: float, mass_step_time_s, mass_step_kg):
    """The runs whose payload mass step is due at time t (s): floats or (R,) arrays."""
    return (mass_step_kg > 0.0) & (t >= mass_step_time_s - 1e-9)


#: steps of noise drawn at a time, per run
NOISE_CHUNK_STEPS = 128


class _Noise:
    """Each run's unit normal draws for step k: its sensors' (4), then its disturbance's (draws of
    it, Disturbance.draws), in that order from its own generator. Drawn NOISE_CHUNK_STEPS steps at a
    time, which gives the same numbers as drawing them step by step."""

    def __init__(self, rngs: list[np.random.Generator], draws: np.ndarray, k0: int) -> None:
        self.rngs = list(rngs)
        self.draws = np.array(draws, dtype=int)
        self._start = k0  # the step of the chunk's first row
        self._chunk = self._draw()

    def _draw(self) -> np.ndarray:
        chunk = np.zeros((NOISE_CHUNK_STEPS, len(self.rngs), N_MEASUREMENTS + max(1, int(self.draws.max(initial=0)))))
        for r, (rng, draws) in enumerate(zip(self.rngs, self.draws)):
            width = N_MEASUREMENTS + int(draws)
            chunk[:, r, :width] = rng.standard_normal((NOISE_CHUNK_STEPS, width))
        return chunk

    def row(self, k: int) -> np.ndarray:
        """(R, 6): step k's sensor and force draws (steps are asked for in order)."""
        while k >= self._start + NOISE_CHUNK_STEPS:
            self._start += NOISE_CHUNK_STEPS
            self._chunk = self._draw()
        return self._chunk[k - self._start]

    def keep(self, index: np.ndarray) -> None:
        self.rngs = [self.rngs[i] for i in index]
        self.draws, self._chunk = self.draws[index], self._chunk[:, index]


class Plant:
    """The true system for R runs side by side: a campaign batch, or one run (R = 1, the sim node's).
    Each run has its own parameters, initial state, sensors, disturbance and noise generator. One run
    steps on floats (rk4_unchecked, the same equations as rk4_batch specialised to one run), which is
    several times faster at 100 Hz; tested equal to the R-run arithmetic.

    params: BatchParams (R,), or one Params for every run; x0 (R, 8); rngs: R generators for the
    disturbance and sensor noise (seeded by the caller); sensor_noise_std, sensor_bias (R, 4) or (4,)
    for every run; disturbances: R Disturbance; mass_step_time_s, mass_step_kg (R,): the payload mass
    becomes mass_step_kg (kg) at that time (s), 0 kg: never; ground: the plane the runs touch down on
    (None: no ground). A run that touches down stays at rest where it touched (touchdown_of); time goes
    on. actuators: the motors between the input and the force (None: the input acts at once).
    sensor_suite: what the sensors read (sensor_suites.SUITES): 'paper' is measure(), y, z, theta, phi
    every step; any other is arrivals() (sampling.py), with sensor_noise_std and sensor_bias the std and
    bias of those four channels where its sensors read them. cable: the payload on a cable that can go
    slack (core.cable; None: the rigid link, the paper's).
    """

    def __init__(self, params: BatchParams | Params, *, inputs: str, x0, Ts: float, rngs: list[np.random.Generator],
                 substeps: int = 1, sensor_noise_std=None, sensor_bias=None, disturbances=None,
                 mass_step_time_s=None, mass_step_kg=None, ground: Ground | None = None,
                 actuators: Motors | None = None, sensor_suite: str = 'paper', cable: Cable | None = None) -> None:
        """ValueError if a run's x0 is on or below the ground, or the sensor suite is unknown."""
        self.inputs = check_inputs(inputs)
        x0 = np.array(x0, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != N_STATES or not np.isfinite(x0).all():
            msg = f'x0 must be finite with shape (runs, {N_STATES}), got shape {x0.shape}'
            raise ValueError(msg)
        runs = len(x0)
        if len(rngs) != runs:
            msg = f'one generator per run: {len(rngs)} for {runs} runs'
            raise ValueError(msg)

        def per_run(name, value, width, default=0.0):
            value = np.full((runs, width), default) if value is None else np.array(value, dtype=float)
            if value.shape in ((width,), ()) and width > 1:
                value = np.tile(value, (runs, 1))
            try:
                return value.reshape(runs, width) if width > 1 else value.reshape(runs)
            except ValueError:
                msg = f'{name} must have shape ({runs}, {width}) or ({width},), got {value.shape}'
                raise ValueError(msg) from None

        if isinstance(params, Params):
            params = BatchParams(*(np.full(runs, getattr(params, key)) for key in ('M', 'm', 'l', 'J')), params.g)
        self._params = params
        self._x = x0.T.copy()  # (8, R): the model's batch layout
        self.Ts, self.substeps = Ts, substeps
        self.sensor_noise_std = per_run('sensor_noise_std', sensor_noise_std, N_MEASUREMENTS)
        self.sensor_bias = per_run('sensor_bias', sensor_bias, N_MEASUREMENTS)
        self.mass_step_time_s = per_run('mass_step_time_s', mass_step_time_s, 1)
        self.mass_step_kg = per_run('mass_step_kg', mass_step_kg, 1)
        self.ground = ground
        self.actuators = actuators
        self.k = 0
        self._disturbances = Disturbances(disturbances if disturbances is not None else [Disturbance()] * runs)
        self._noise = _Noise(rngs, self._disturbances.draws, 0)
        self._touchdowns: list[Touchdown | None] = [None] * runs
        self.sensor_suite = sensor_suite
        self.cable = cable
        if cable is not None and sensor_suite != 'paper':
            msg = "a cable plant flies the paper's sensors (the suites' payload channels read a rigid link)"
            raise ValueError(msg)
        self.sampler = None if sensor_suite == 'paper' else SuiteSampler(
            sensor_suite, self.sensor_noise_std, self.sensor_bias, rngs, Ts, params.run(0), self.inputs)
        # the force the plant felt last (R, m) and the loads over the last step: the accelerometer's
        self._felt = hover_start(self.inputs, params.hover_force_n)
        self._loads = NO_LOADS
        # one run: the float path; _single is its Params now (None: the R-run arithmetic)
        self._single = params.run(0) if runs == 1 else None
        if ground is not None and self._contacts().any():
            msg = f'the initial state has the vehicle on or below the ground (height {ground.height_m:g} m)'
            raise ValueError(msg)

    @classmethod
    def from_parameters(cls, values: list[dict[str, Any]], x0=None) -> Plant:
        """R runs from each one's validated shared + sim values (the same inputs, Ts, substeps and
        ground); x0 (R, 8) overrides their initial_state."""
        first = values[0]
        for key in ('inputs', 'Ts', 'integration_substeps', 'g', 'ground_height_m', 'crash_speed_m_s', 'sensor_suite',
                    'link'):
            if any(v[key] != first[key] for v in values):
                msg = f'every run of a batch needs the same {key}'
                raise ValueError(msg)
        return cls(
            BatchParams(*(np.array([v[key] for v in values], dtype=float) for key in ('M', 'm', 'l', 'J')), first['g']),
            inputs=first['inputs'], x0=[v['initial_state'] for v in values] if x0 is None else x0, Ts=first['Ts'],
            substeps=first['integration_substeps'], rngs=[np.random.default_rng(v['seed']) for v in values],
            sensor_noise_std=[v['sensor_noise_std'] for v in values], sensor_bias=[v['sensor_bias'] for v in values],
            disturbances=[Disturbance.from_parameters(v) for v in values],
            mass_step_time_s=[v['payload_mass_step_time_s'] for v in values],
            mass_step_kg=[v['payload_mass_step_kg'] for v in values], ground=ground_from_parameters(first),
            actuators=actuators_from_parameters(values), sensor_suite=first['sensor_suite'],
            cable=Cable.from_parameters(values))

    @property
    def runs(self) -> int:
        return self._x.shape[1]

    @property
    def params(self) -> BatchParams:
        """Each run's physical parameters now (the payload mass changes with a mass step)."""
        return self._params

    @property
    def t(self) -> float:
        """Simulated time of the current states (s)."""
        return self.k * self.Ts

    @property
    def disturbances(self) -> list[Disturbance]:
        return self._disturbances.each

    def set_disturbances(self, disturbances: list[Disturbance]) -> None:
        """New disturbances from this step on. A run whose disturbance draws a different number of
        noise values draws them from its generator's next numbers."""
        self._disturbances = Disturbances(disturbances)
        if (self._disturbances.draws != self._noise.draws).any():
            self._noise = _Noise(self._noise.rngs, self._disturbances.draws, self.k)

    def set_mass_step(self, time_s, mass_kg) -> None:
        """Every run's payload mass becomes mass_kg (kg; 0: no step) from time_s (s) on ((R,) or floats),
        at the next step if that is past."""
        self.mass_step_time_s = np.broadcast_to(np.asarray(time_s, dtype=float), (self.runs,)).copy()
        self.mass_step_kg = np.broadcast_to(np.asarray(mass_kg, dtype=float), (self.runs,)).copy()

    def set_sensor_errors(self, noise_std, bias) -> None:
        """New noise std and bias of y, z, theta, phi ((4,) for every run, or (R, 4)), from the next sample on."""
        runs = self.runs
        self.sensor_noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (runs, N_MEASUREMENTS)).copy()
        self.sensor_bias = np.broadcast_to(np.asarray(bias, dtype=float), (runs, N_MEASUREMENTS)).copy()
        if self.sampler is not None:
            self.sampler.set_noise(self.sensor_noise_std, self.sensor_bias)

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""
        for name in ('sensor_noise_std', 'sensor_bias', 'mass_step_time_s', 'mass_step_kg'):
            setattr(self, name, getattr(self, name)[index])
        self._params = BatchParams(self._params.M[index], self._params.m[index], self._params.l[index],
                                  self._params.J[index], self._params.g)
        self._x = self._x[:, index]
        self._felt = self._felt[index]
        if self.cable is not None:
            self.cable.keep(index)
        if self.sampler is not None:
            self.sampler.keep(index)
        if not isinstance(self._loads.uav_y_n, float):
            self._loads = Loads(*(np.asarray(v)[index] if np.ndim(v) else v for v in self._loads))
        self._disturbances = self._disturbances.keep(index)
        self._noise.keep(index)
        if self.actuators is not None:
            self.actuators.keep(index)
        self._touchdowns = [self._touchdowns[i] for i in index]
        self._single = None  # what is left flies the R-run arithmetic

    @property
    def states(self) -> np.ndarray:
        """True states (R, 8): a read-only view, which a step does not change (it replaces the array)."""
        view = self._x.T
        view.flags.writeable = False
        return view

    @property
    def hover_forces_n(self) -> np.ndarray:
        """Each run's hover force (M + m) g now (R,), N."""
        return self._params.hover_force_n

    def measure(self) -> np.ndarray:
        """Noisy y, z, theta, phi (m, m, rad, rad) of every run (R, 4) at the current step. The noise
        is the step's own: asked again in the same step (a lockstep re-send) it gives the same reading."""
        clean = self._x[_MEASURED].T
        return clean + self.sensor_bias + self.sensor_noise_std * self._noise.row(self.k)[:, :N_MEASUREMENTS]

    def link_tension_n(self) -> np.ndarray:
        """Each run's link tension now (R,) (N): at the current state with the force the plant feels (the
        input held over the last step, or the motors' output) and that step's loads; 0 where a cable is
        slack. The rigid link's is negative where it would have to push (core.cable.tension_n)."""
        felt = self._felt if self.actuators is None else self.actuators.output
        if self._single is not None:
            if self.cable is not None and self.cable.slack[0]:
                return np.zeros(1)
            return np.array([tension_n(self._x[:, 0].tolist(), felt[0].tolist(), self._single, self.inputs,
                                       self._loads, math.sin, math.cos, math.sqrt)])
        tension = tension_n(self._x, np.asarray(felt).T, self._params, self.inputs, self._loads)
        return tension if self.cable is None else np.where(self.cable.slack, 0.0, tension)

    def arrivals(self) -> list[Arrival]:
        """The samples of a suite other than the paper's that reach the estimator at the current step
        (SuiteSampler.arrived: late ones first, the step's own last); the sensors of this step take theirs
        now. Asked again in the same step (a lockstep re-send), the same samples."""
        if self.sampler is None:
            msg = "the paper's suite is measure(): y, z, theta, phi every step"
            raise ValueError(msg)
        felt = self._felt if self.actuators is None else self.actuators.output
        self.sampler.take(self.k, self._x, np.asarray(felt).T, self._params, self._loads)
        return self.sampler.arrived(self.k)

    def advance(self, u, switch: tuple | None = None) -> np.ndarray:
        """Hold u (R, m) for one sampling period; returns the runs whose state became non-finite (R,) bool.
        switch: (switch_s (R,), u_after (R, m)): run r flies u until switch_s[r] s into the step, then
        u_after (a command that arrives within the step; switch_s Ts: none). Runs on the ground stay where
        they are."""
        u = np.asarray(u, dtype=float)
        if u.shape != self._felt.shape:
            msg = f'u must have shape {self._felt.shape}, got {u.shape}'
            raise ValueError(msg)
        t = self.t
        self._pick_up(t)
        loads = self._disturbances_loads(t)
        x = self._integrate(u, loads, switch) if self._single is None else self._integrate_one(u, loads, switch)
        self._loads = loads
        self._felt = np.asarray(u if switch is None else switch[1], dtype=float).reshape(self._felt.shape)
        self.k += 1
        return self._land(x) if self._single is None else self._land_one(x)

    def _pick_up(self, t: float) -> None:
        """The payload mass steps of the runs due at t (s)."""
        stepped = _load_due(t, self.mass_step_time_s, self.mass_step_kg)
        if stepped.any():
            self._params = self._params._replace(m=np.where(stepped, self.mass_step_kg, self._params.m))
            self.mass_step_kg = np.where(stepped, 0.0, self.mass_step_kg)
            if self._single is not None:
                self._single = self._params.run(0)

    def _disturbances_loads(self, t: float):
        if self._single is not None:
            d = self._disturbances.each[0]
            return d.loads(t, self._noise.row(self.k)[0, N_MEASUREMENTS:].tolist() if d.draws else ())
        return self._disturbances.loads(t, self._noise.row(self.k)[:, N_MEASUREMENTS:])

    def _pieces(self, u, switch):
        """[(input (R, m), seconds (float or (R,)))] of a step: u for Ts, or u then switch's."""
        if switch is None:
            return [(u, self.Ts)]
        switch_s = np.asarray(switch[0], dtype=float)
        return [(u, switch_s), (np.asarray(switch[1], dtype=float), self.Ts - switch_s)]

    def _integrate(self, u, loads, switch=None):
        """The states after Ts with u (then switch's) and the loads held (runs on the ground included);
        with actuators, each substep with their mean output over it."""
        if self.actuators is None and switch is None and self.cable is None:
            return rk4_batch(self._x, u.T, self._params, self.Ts, self.inputs, self.substeps, loads)
        x = self._x
        for u_piece, seconds in self._pieces(u, switch):
            h = np.asarray(seconds, dtype=float) / self.substeps  # a float, or (R,): each run's own
            for _ in range(self.substeps):
                applied = u_piece if self.actuators is None else self.actuators.substep(u_piece, np.reshape(h, (-1, 1)))
                if self.cable is None:
                    x = rk4_batch(x, applied.T, self._params, h, self.inputs, 1, loads)
                else:
                    x = self.cable.substep(x, applied.T, self._params, h, self.inputs, loads)
        return x

    def _integrate_one(self, u, loads, switch):
        """_integrate of the one run on floats: a list (8), or None on the ground (time goes on, the
        vehicle stays). With a cable and motors or a switch, the cable's R-run equations."""
        if self._touchdowns[0] is not None:
            return None
        if self.cable is not None and (self.actuators is not None or switch is not None):
            return self._integrate(u, loads, switch)[:, 0].tolist()
        x = self._x[:, 0].tolist()
        if self.actuators is None and switch is None and self.cable is None:
            return rk4_unchecked(x, u[0].tolist(), self._single, self.Ts, self.inputs, self.substeps, loads)
        for u_piece, seconds in self._pieces(u, switch):
            h = float(np.reshape(seconds, -1)[0]) / self.substeps
            for _ in range(self.substeps):
                applied = u_piece if self.actuators is None else self.actuators.substep(u_piece, h)
                if self.cable is None:
                    x = rk4_unchecked(x, applied[0].tolist(), self._single, h, self.inputs, 1, loads)
                else:
                    x = self.cable.substep_floats(x, applied[0].tolist(), self._single, h, self.inputs, loads)
        return x

    def _land(self, x) -> np.ndarray:
        """Take the new states x: runs on the ground stay, new touch-downs come to rest. Returns the
        runs whose state is non-finite (R,) bool."""
        grounded = np.array([td is not None for td in self._touchdowns])
        self._x = np.where(grounded, self._x, x)
        if self.ground is not None:
            self._settle()
        return ~np.isfinite(self._x).all(axis=0)

    def _land_one(self, x) -> np.ndarray:
        """_land of the one run's float state (None: on the ground)."""
        if x is None:
            return np.zeros(1, dtype=bool)
        broken = not all(math.isfinite(v) for v in x)
        if not broken and self.ground is not None:
            if self.cable is None:
                touchdown = self.ground.contact(x, self._single, self.t)
                distance = self._single.l
            else:
                self._x = np.array(x, dtype=float).reshape(N_STATES, 1)
                distance = float(self.payload_distance_m()[0])
                rdot = float(self.cable.rdot[0]) if self.cable.slack[0] else 0.0
                touchdown = self.ground.touchdowns(self._x, [distance], self.t, rdot)[0]
            if touchdown is not None:
                self._touchdowns[0] = touchdown
                x = self.ground.rest(x, distance)
        self._x = np.array(x, dtype=float).reshape(N_STATES, 1)
        return np.array([broken])

    def payload_distance_m(self) -> np.ndarray:
        """Each run's distance from the UAV to the payload (R,) (m): the link's length unless a cable is slack."""
        return self._params.l if self.cable is None else self.cable.distance(self._params)

    def _contacts(self) -> np.ndarray:
        return np.array([td is not None for td in self.ground.touchdowns(self._x, self._params.l, self.t)])

    def _settle(self) -> None:
        """Record each new touch-down, and put its run at rest on the ground."""
        distance = self.payload_distance_m()
        rdot = 0.0 if self.cable is None else np.where(self.cable.slack, self.cable.rdot, 0.0)
        for r, touchdown in enumerate(self.ground.touchdowns(self._x, distance, self.t, rdot)):
            if touchdown is not None and self._touchdowns[r] is None:
                self._touchdowns[r] = touchdown
                self._x[:, r] = self.ground.rest(self._x[:, r], float(distance[r]))

    def touchdown_of(self, r: int) -> Touchdown | None:
        """Run r's touch-down, or None while it is in the air."""
        return self._touchdowns[r]

    def touchdowns(self) -> np.ndarray:
        """Per run (R,): '' while above the ground, else what the touch-down was (Touchdown.describe)."""
        return np.array(['' if td is None else td.describe() for td in self._touchdowns], dtype=object)


def actuators_from_parameters(values: list[dict[str, Any]]) -> Motors | None:
    """The motors of R runs from their validated shared + sim values, at hover at the start; None if
    every run's act at once."""
    hover = np.array([(v['M'] + v['m']) * v['g'] for v in values])
    return Motors.from_parameters(values, hover_start(values[0]['inputs'], hover))


def ground_from_parameters(values: dict[str, Any]) -> Ground:
    """The Ground of validated sim parameter values."""
    return Ground(values['ground_height_m'], values['crash_speed_m_s'])


