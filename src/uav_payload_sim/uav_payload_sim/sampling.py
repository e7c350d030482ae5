"""The plant's sensors of a suite other than the paper's (uav_payload_core.sensor_suites): each step,
the sensors whose clock ticks take a sample of the true state, which is queued until it arrives.

One implementation for R runs side by side ((R, k) values; one run is R = 1). Each run's sensor noise
comes from its own generator, spawned from the plant's, so the plant's own draws (the paper's sensors,
the disturbances) are the same numbers whatever the suite: runs that differ only in their suite fly
the same wind.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uav_payload_core.layout import JOINT_NAMES
from uav_payload_core.model import NO_LOADS, Loads, Params
from uav_payload_core.sensing import MeasurementModel
from uav_payload_core.sensor_suites import Sensor, suite


class Arrival(NamedTuple):
    """A sample that reaches the estimator at this step: taken at step `taken` (k), of `channels`,
    values (R, k) of every run."""

    taken: int
    channels: tuple[str, ...]
    values: np.ndarray


class SuiteSampler:
    """The sensors of one suite on R runs.

    name: the suite; state_std, bias: (R, 4) the std and bias of y, z, theta, phi where a sensor reads them
    (its own std where the suite's table gives one; Sensor.std); rngs: R generators for the noise;
    params: the model the sensors' h are written for (the accelerometer's specific force; each run's own
    parameters come with each sample); inputs: the input convention."""

    def __init__(self, name: str, state_std, bias, rngs: list[np.random.Generator], Ts: float, params: Params,
                 inputs: str) -> None:
        self.name = name
        self.sensors: tuple[Sensor, ...] = suite(name)
        self.Ts = Ts
        self.rngs = [rng.spawn(1)[0] for rng in rngs]
        self.models = [MeasurementModel(s.channels, params, inputs) for s in self.sensors]
        self.set_noise(state_std, bias)
        self.latency = [s.latency_steps(Ts) for s in self.sensors]
        self._queue: dict[int, list[Arrival]] = {}
        self._taken_through = -1  # the last step sampled (a lockstep re-send asks again)

    def set_noise(self, state_std, bias) -> None:
        """New std and bias (R, 4) of y, z, theta, phi, from the next sample on."""
        state_std, bias = np.atleast_2d(state_std).astype(float), np.atleast_2d(bias).astype(float)
        # each sensor's std and bias per run (R, k): the bias of the state channels it reads
        self.std = [np.array([s.std(row) for row in state_std]) for s in self.sensors]
        self.bias = [np.array([[dict(zip(JOINT_NAMES, row)).get(c, 0.0) for c in s.channels] for row in bias])
                     for s in self.sensors]

    def take(self, k: int, x: np.ndarray, u: np.ndarray | None, params, loads: Loads = NO_LOADS) -> None:
        """The samples of step k (once a step): x (8, R) the true states, u (m, R) the force the plant feels
        now (the motors' output) and loads the loads over the step before (the accelerometer's), params
        each run's parameters (BatchParams)."""
        if k <= self._taken_through:
            return
        self._taken_through = k
        for sensor, model, std, bias, latency in zip(self.sensors, self.models, self.std, self.bias, self.latency):
            if not sensor.sampled_at(k, self.Ts):
                continue
            noise = np.array([rng.standard_normal(len(sensor.channels)) for rng in self.rngs])
            values = model.values_batch(x, u, params, loads).T + bias + std * noise
            # step 0: the last sample before the start, of the initial state held until then, is there
            arrives = k if k == 0 else k + latency
            self._queue.setdefault(arrives, []).append(Arrival(k, sensor.channels, values))

    def arrived(self, k: int) -> list[Arrival]:
        """What reaches the estimator at step k, one Arrival per step a sample was taken at (the sensors'
        channels of that step together): the late ones first, oldest first, and last always step k's own,
        whose channels are none when no sensor took a sample at k without latency (the step's tick). A
        step's arrivals stay until a later step is asked for (a lockstep re-send asks again)."""
        for old in [step for step in self._queue if step < k]:
            del self._queue[old]
        by_step: dict[int, list[Arrival]] = {}
        for arrival in self._queue.get(k, []):
            by_step.setdefault(arrival.taken, []).append(arrival)
        by_step.setdefault(k, [])
        runs = len(self.rngs)
        return [Arrival(taken, tuple(c for a in parts for c in a.channels),
                        np.concatenate([a.values for a in parts], axis=1) if parts else np.zeros((runs, 0)))
                for taken, parts in sorted(by_step.items())]

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only."""
        self.rngs = [self.rngs[i] for i in index]
        self.std = [s[index] for s in self.std]
        self.bias = [b[index] for b in self.bias]
        self._queue = {k: [a._replace(values=a.values[index]) for a in arrivals] for k, arrivals in self._queue.items()}
