"""Multi-rate and late measurements for the H-infinity filter: each sample is fused at the step it
was taken, whenever it arrives.

The filter keeps its last steps (prior, the samples fused there, the input that follows). A sample
of the current step updates it; a sample of an earlier step (one that arrives late: a payload GNSS
fix 50 ms old, a camera frame) goes into its own step, and the filter is run again from that step's
prior to now with the inputs it had. The samples of one step are fused as one update, their
channels stacked in uav_payload_core.sensing.CHANNELS order, so the result does not depend on the
order the samples arrived in: a late sample gives exactly what it would have given on time.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from uav_payload_core.sensing import CHANNELS, MeasurementModel, check_channels

from .hinf_filter import ChannelNoise, FilterStatus, HinfKalmanFilter, channel_noise


class Sample(NamedTuple):
    """Readings of some channels taken at stamp_ns: values (k,) in the order of channels."""

    stamp_ns: int
    channels: tuple[str, ...]
    values: np.ndarray


class SampleError(ValueError):
    """A sample that cannot be fused: newer than the filter, or older than its history."""


@dataclass
class _Step:
    stamp_ns: int
    x_prior: np.ndarray
    P_prior: np.ndarray
    u_held: list[float]  # the input over the step before (the accelerometer's readings need it)
    readings: dict[str, float] = field(default_factory=dict)
    u_next: list[float] | None = None  # the input the prediction to the next step flew


class MultiRateFilter:
    """A HinfKalmanFilter of one run fed samples of any channels at any step of its last history_steps.

    noise_std: each channel's measurement noise std (its unit, uav_payload_core.sensing.CHANNEL_UNITS).
    The filter's x, P are the estimate of the current step (the last one predicted to)."""

    def __init__(self, filter_: HinfKalmanFilter, noise_std: Mapping[str, float], history_steps: int,
                 stamp_ns: int, u_held) -> None:
        missing = [c for c in CHANNELS if c not in noise_std]
        bad = [c for c, v in noise_std.items() if not (np.isfinite(v) and v > 0.0)]
        if missing or bad:
            msg = f'noise_std needs a finite std > 0 for every channel: missing {missing}, bad {bad}'
            raise ValueError(msg)
        if int(history_steps) != history_steps or history_steps < 1:
            msg = f'history_steps must be a whole number >= 1, got {history_steps}'
            raise ValueError(msg)
        self.filter = filter_
        self.noise_var = {c: float(noise_std[c]) ** 2 for c in CHANNELS}
        self.Ts_ns = int(round(filter_.Ts * 1e9))
        self._models: dict[tuple[str, ...], tuple[MeasurementModel, ChannelNoise]] = {}  # and each set's R
        self._steps: deque[_Step] = deque(maxlen=int(history_steps) + 1)
        self._steps.append(_Step(int(stamp_ns), filter_.x_prior, filter_.P_prior, list(u_held)))
        self.refused = 0  # samples too old for the history, or from the future
        self.last_status: FilterStatus | None = None

    def set_noise_std(self, noise_std: Mapping[str, float]) -> None:
        """New noise std of some channels (the others keep theirs), from the next update on."""
        self.noise_var.update({c: float(v) ** 2 for c, v in noise_std.items() if c in self.noise_var})
        self._models.clear()

    @property
    def stamp_ns(self) -> int:
        """The step of the current estimate."""
        return self._steps[-1].stamp_ns

    def predict(self, u) -> None:
        """On to the next step with the input u (n_inputs,) or (1, n_inputs) held over this one."""
        last = self._steps[-1]
        last.u_next = np.reshape(np.asarray(u, dtype=float), -1).tolist()
        self.filter.predict([last.u_next])
        self._steps.append(_Step(last.stamp_ns + self.Ts_ns, self.filter.x_prior, self.filter.P_prior, last.u_next))

    def fuse(self, sample: Sample) -> FilterStatus | None:
        """Fuse a sample at its own step and carry the estimate to the current step. SampleError if it
        is newer than the current step or older than the history (counted in refused)."""
        channels = check_channels(sample.channels)
        values = np.asarray(sample.values, dtype=float)
        if values.shape != (len(channels),) or not np.isfinite(values).all():
            msg = f'a sample of {list(channels)} needs {len(channels)} finite values, got {values.tolist()}'
            raise SampleError(msg)
        back = (self.stamp_ns - int(sample.stamp_ns)) / self.Ts_ns
        index = len(self._steps) - 1 - int(round(back))
        if back < -1e-6 or index < 0 or abs(back - round(back)) > 1e-6:
            self.refused += 1
            msg = (f'a sample stamped {sample.stamp_ns} ns is not one of the filter\'s steps '
                   f'({self._steps[0].stamp_ns}..{self.stamp_ns} ns, every {self.Ts_ns} ns)')
            raise SampleError(msg)
        self._steps[index].readings.update(zip(channels, values.tolist()))
        return self._run_from(index)

    def _run_from(self, index: int) -> FilterStatus | None:
        f = self.filter
        status = None
        for i in range(index, len(self._steps)):
            step = self._steps[i]
            if i > index:  # the prior of a later step follows from the new posterior
                f.predict([self._steps[i - 1].u_next])
                step.x_prior, step.P_prior = f.x_prior, f.P_prior
            else:
                f.x_prior, f.P_prior = step.x_prior, step.P_prior
                f.x, f.P = step.x_prior, step.P_prior
            if step.readings:
                channels = tuple(c for c in CHANNELS if c in step.readings)
                model, R = self._model(channels)
                status = f.update_channels([step.readings[c] for c in channels], model, R, step.u_held)
        self.last_status = status if status is not None else self.last_status
        return status

    def _model(self, channels: tuple[str, ...]) -> tuple[MeasurementModel, ChannelNoise]:
        """The measurement model of a set of channels and their noise covariance R, made once a set."""
        found = self._models.get(channels)
        if found is None:
            found = self._models[channels] = (MeasurementModel(channels, self.filter.params, self.filter.inputs),
                                              channel_noise(np.diag([self.noise_var[c] for c in channels]),
                                                            len(channels)))
        return found

    def samples_at(self, stamp_ns: int) -> dict[str, float]:
        """The readings fused at the step stamp_ns (empty if none, or out of the history)."""
        for step in self._steps:
            if step.stamp_ns == stamp_ns:
                return dict(step.readings)
        return {}

