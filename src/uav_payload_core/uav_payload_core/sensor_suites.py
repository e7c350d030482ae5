"""The sensor suites: which channels (uav_payload_core.sensing) a vehicle senses, at what rate, how
late and with what noise. The plant samples them, the filter fuses them; both read this table.

A sensor takes a sample on the steps where its clock ticks (at rate_hz, on the sim's grid of Ts) and
the sample arrives latency_s later, stamped with the step it was taken at. Before step 0 the plant
holds its initial state, so each sensor's last sample before the start describes it: at step 0 every
sensor's sample of the initial state is there at once (stamped 0), whatever its latency, and the
filter starts from it.

Noise: a sensor's own noise_std where the table gives one; otherwise the state channels (y, z, theta,
phi) take the std the parameters give them (the sim's sensor_noise_std, the estimator's
measurement_noise_std), and the others DEFAULT_NOISE_STD.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .layout import JOINT_NAMES
from .sensing import CHANNEL_UNITS, CHANNELS, check_channels

#: Each channel's noise std where a sensor does not set its own (the channel's unit).
DEFAULT_NOISE_STD: dict[str, float] = {'y': 0.01, 'z': 0.01, 'theta': 0.005, 'phi': 0.005, 'payload_y': 0.02,
                                       'payload_z': 0.02, 'accel_y': 0.05, 'accel_z': 0.05}


@dataclass(frozen=True)
class Sensor:
    """One sensor: its channels, rate (Hz), latency (s) and noise std per channel (the channel's unit)."""

    name: str
    channels: tuple[str, ...]
    rate_hz: float
    latency_s: float = 0.0
    noise_std: tuple[float, ...] | None = None  # None: DEFAULT_NOISE_STD of each channel

    def __post_init__(self) -> None:
        check_channels(self.channels)
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            msg = f'sensor {self.name}: rate_hz must be finite and > 0, got {self.rate_hz}'
            raise ValueError(msg)
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0.0):
            msg = f'sensor {self.name}: latency_s must be finite and >= 0, got {self.latency_s}'
            raise ValueError(msg)
        if self.noise_std is not None and (len(self.noise_std) != len(self.channels)
                                           or not all(math.isfinite(s) and s > 0.0 for s in self.noise_std)):
            msg = f'sensor {self.name}: noise_std needs a finite std > 0 per channel {self.channels}'
            raise ValueError(msg)

    def std(self, state_std=None) -> tuple[float, ...]:
        """The noise std of each channel; state_std: the std (4,) of y, z, theta, phi where the sensor sets
        none of its own (None: DEFAULT_NOISE_STD)."""
        if self.noise_std is not None:
            return self.noise_std
        given = {} if state_std is None else dict(zip(JOINT_NAMES, (float(v) for v in state_std)))
        return tuple(given.get(c, DEFAULT_NOISE_STD[c]) for c in self.channels)

    def sampled_at(self, k: int, Ts: float) -> bool:
        """True if the sensor takes a sample at step k (t = k Ts): its clock ticked since step k - 1."""
        if k == 0:
            return True
        return math.floor(k * Ts * self.rate_hz + 1e-9) != math.floor((k - 1) * Ts * self.rate_hz + 1e-9)

    def latency_steps(self, Ts: float) -> int:
        """The latency in whole steps of Ts (a sample arrives at the first step at or after it is due)."""
        return math.ceil(self.latency_s / Ts - 1e-9)


#: The suites, by the name the sim's `sensor_suite` parameter takes.
SUITES: dict[str, tuple[Sensor, ...]] = {
    # y, z, theta and phi at 100 Hz with white noise, as in the paper
    'paper': (Sensor('paper', ('y', 'z', 'theta', 'phi'), 100.0),),
    # the vehicle's position and roll, and a cable-angle encoder at the hook
    'encoder': (Sensor('vehicle', ('y', 'z', 'phi'), 100.0),
                Sensor('cable_encoder', ('theta',), 100.0, noise_std=(0.002,))),
    # a GNSS receiver on the payload, 10 Hz, 50 ms late (as in ArduPilot's slung-payload work)
    'payload_gnss': (Sensor('vehicle', ('y', 'z', 'phi'), 100.0),
                     Sensor('payload_gnss', ('payload_y', 'payload_z'), 10.0, 0.05)),
    # a downward camera that finds the payload: theta at 30 Hz, 50 ms late
    'camera': (Sensor('vehicle', ('y', 'z', 'phi'), 100.0),
               Sensor('camera', ('theta',), 30.0, 0.05, noise_std=(0.01,))),
    # nothing on the payload: GNSS at 10 Hz, the attitude and the accelerometer at 100 Hz
    'vehicle_imu': (Sensor('gnss', ('y', 'z'), 10.0, 0.05),
                    Sensor('imu', ('phi', 'accel_y', 'accel_z'), 100.0)),
}


def _check_suites() -> None:
    for name, sensors in SUITES.items():
        sensed = [c for sensor in sensors for c in sensor.channels]
        if len(set(sensed)) != len(sensed):
            msg = f'suite {name} senses a channel twice: {sensed}'
            raise ValueError(msg)


_check_suites()


def suite(name: str) -> tuple[Sensor, ...]:
    """The sensors of a suite; ValueError naming the suites if there is none of that name."""
    try:
        return SUITES[name]
    except KeyError:
        msg = f'unknown sensor suite {name!r}; the suites are {tuple(SUITES)}'
        raise ValueError(msg) from None


def channel_units(name: str) -> dict[str, str]:
    """The unit of every channel a suite senses."""
    return {c: CHANNEL_UNITS[c] for sensor in suite(name) for c in sensor.channels}


def noise_std(name: str, state_std=None) -> dict[str, float]:
    """Each channel's noise std in a suite, in CHANNELS order (Sensor.std with state_std)."""
    std = {c: v for sensor in suite(name) for c, v in zip(sensor.channels, sensor.std(state_std))}
    return {c: std[c] for c in CHANNELS if c in std}


def history_steps(name: str, Ts: float) -> int:
    """The steps a filter keeps to fuse the suite's latest sample at its own step (at least 1)."""
    return max(1, *(sensor.latency_steps(Ts) for sensor in suite(name)))
