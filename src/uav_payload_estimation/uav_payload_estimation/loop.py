"""The estimator's sequencing, without ROS: which command the filter predicts with, how many
predictions a measurement needs, and what happens to repeated, late and missing measurements.

One object serves the estimator node (messages in, estimates out), the offline closed loop and
the NEES/NIS replay of a bag, so the three do the same thing step for step.

The paper's sensors (y, z, theta, phi every step) come in through on_measurement; any other sensor
suite's samples (any channels, some of them late) through on_sample, fused by MultiRateFilter at the
step they were taken.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from uav_payload_core.cable import tension_n
from uav_payload_core.config import physical_params
from uav_payload_core.layout import JOINT_NAMES, N_MEASUREMENTS, N_STATES, n_inputs
from uav_payload_core.model import equilibrium_input
from uav_payload_core.sensor_suites import DEFAULT_NOISE_STD, history_steps, noise_std

from .factory import filter_from_parameters
from .fusion import MultiRateFilter, Sample, SampleError
from .hinf_filter import FilterStatus, HinfKalmanFilter

#: steps a multi-rate filter keeps beyond its suite's longest latency (a sample that real time delays more)
HISTORY_MARGIN_STEPS = 3


class StampError(ValueError):
    """A measurement older than the last one: time does not go back, so it is dropped."""


#: the link counts as slack, and the payload unobserved, below this share of the payload's weight
SLACK_TENSION_SHARE = 0.1


class PayloadEstimate(NamedTuple):
    """What the filter has learnt of each run's payload: value (R, 2), its mass (kg) and its link's length
    (m); std (R, 2), their standard deviations; observed (R, 2): the measurements have told of each (its
    std below payload_observable_fraction of its prior's, and the link taut at the estimate: a slack link
    says nothing of either, a link that has hung still nothing of its length)."""

    value: np.ndarray
    std: np.ndarray
    observed: np.ndarray


def payload_diagnostics(value, std, observed) -> dict[str, object]:
    """The estimator's diagnostics values of one run's learnt payload (PayloadEstimate's rows (2,)): the live
    node's and the offline bags' alike."""
    return {'payload_mass_kg': float(value[0]), 'payload_mass_std_kg': float(std[0]),
            'payload_mass_observed': bool(observed[0]), 'cable_length_m': float(value[1]),
            'cable_length_std_m': float(std[1]), 'cable_length_observed': bool(observed[1])}


def reads_position(channels) -> bool:
    """True if a sample's channels place the vehicle: y and z, or the payload's payload_y and payload_z."""
    return {'y', 'z'} <= set(channels) or {'payload_y', 'payload_z'} <= set(channels)


class Estimate(NamedTuple):
    """An estimate to publish: the stamp of its step (ns), each run's state (R, 8); where the filter
    models the motors, their outputs (R, m) (the input convention's units); where it learns the payload,
    what it has learnt; where it has the wind states, the world force on the UAV beyond its model (R, 2)
    (N, y and z); None without. Read-only (the filter's own)."""

    stamp_ns: int
    x: np.ndarray
    actuators: np.ndarray | None = None
    payload: PayloadEstimate | None = None
    uav_force_n: np.ndarray | None = None


class EstimatorLoop:
    """The filter driven by measurements and commands as they arrive.

    values: validated shared + estimator parameter values (uav_payload_core.parameters).
    wait_for_command: a measurement waits for the command of the step before it (simulated time:
    the sim steps only once that command exists, so every run predicts with the same input, and a
    gap is never a lost measurement). False (real time): predict with the latest command received,
    and predict through missing measurements on tick() up to max_prediction_steps.
    """

    def __init__(self, values: dict[str, Any], *, wait_for_command: bool, runs: int = 1) -> None:
        """runs: R runs side by side that share their stamps (1: the node's; more: the offline batches, the
        paper's suite only: ValueError for another): inputs (R, m), measurements (R, 4), one filter of R
        runs."""
        self.multirate = values['sensor_suite'] != 'paper'
        if self.multirate and runs != 1:
            msg = f"runs side by side fly the paper's sensors; the {values['sensor_suite']} suite flies run by run"
            raise ValueError(msg)
        self.values = values
        self.wait_for_command = wait_for_command
        self.runs = runs
        self.Ts_ns = int(round(values['Ts'] * 1e9))
        self.n_inputs = n_inputs(values['inputs'])
        u_eq = equilibrium_input(physical_params(values), values['inputs'])
        self.u = np.tile(u_eq, (runs, 1))
        self.u_stamp_ns = -1
        self.u_sent: np.ndarray | None = None  # the controller's latest command, if the caller passes them
        self.u_sent_stamp_ns = -1
        self.filter: HinfKalmanFilter | None = None
        self.filter_stamp_ns: int | None = None  # the step of the filter's current estimate
        self.last_measurement_stamp_ns: int | None = None
        self.last_measurement_clock_ns: int | None = None  # when it arrived, on the caller's clock
        self.last_status: FilterStatus | None = None
        self.predicted_without_measurement = 0
        self.gap_steps = 0
        self.restarts = 0
        self.warmup_left = 0  # measurements before a (re)started filter's estimates go out
        self._pending: tuple[np.ndarray | Sample, int] | None = None
        self._posterior: tuple[np.ndarray, np.ndarray] | None = None
        # the next step's prior, predicted when its input came: (the posterior and the input it is from, x-, P-)
        self._ahead: tuple | None = None
        self.fusion: MultiRateFilter | None = None  # the multi-rate path's filter (self.filter is its own)
        self.refused_samples = 0  # multi-rate: samples older than the history
        self.samples_before_position = 0  # multi-rate: samples skipped while no position started the filter

    @property
    def withheld(self) -> bool:
        """True when the prediction limit is reached: no estimate is worth publishing."""
        return self.predicted_without_measurement >= self.values['max_prediction_steps']

    @property
    def wind_force_estimate_n(self) -> np.ndarray | None:
        """The filter's estimate of the world force on the UAV it is not told of, (Fy, Fz) in N ((R, 2) for
        R runs); None without those states (wind_force_noise_n2_s 0) or before the first measurement."""
        if self.filter is None or not self.filter.uav_force_states:
            return None
        return self.filter.x[..., self.filter.force_slice]

    @property
    def waiting(self) -> bool:
        """True while a measurement waits for the command of the step before it."""
        return self._pending is not None

    def configure(self, values: dict[str, Any]) -> None:
        """New noise levels and theta (validated values); ValueError on a bad combination, nothing changed."""
        probe = filter_from_parameters(values, np.zeros((1, N_MEASUREMENTS)))
        if self.filter is not None:
            self.filter.set_noise(probe.Q, probe.R)
            self.filter.set_theta(probe.theta, probe.W)
        if self.fusion is not None:
            self.fusion.set_noise_std(self._noise_std(values))
        self.values = values
        self._ahead = None

    def on_command(self, u, stamp_ns: int) -> list[Estimate]:
        """Each run's input (R, n_inputs) the plant applies from the step stamp_ns on; returns the
        estimates a waiting measurement releases."""
        self.u = self._input(u)
        self.u_stamp_ns = int(stamp_ns)
        if self._pending is not None and self.u_stamp_ns >= self.last_measurement_stamp_ns:
            (y, t_ns), self._pending = self._pending, None
            if self.multirate:
                return self._process_sample(y, self.last_measurement_clock_ns)
            return self._process(y, t_ns, self.last_measurement_clock_ns)
        self._predict_ahead()
        return []

    def _predict_ahead(self) -> None:
        """The next step's prior, predicted now that its input is here (the input of the step after the last
        measurement): its measurement then only updates, which shortens the measurement-to-estimate path.
        Kept with the posterior and the input it is from; _process uses it only if both are still those."""
        if self.multirate or self.filter is None or self.u_stamp_ns != self.last_measurement_stamp_ns:
            return
        posterior = self._posterior
        self.filter.x, self.filter.P = posterior  # not a prediction tick() made through a gap
        self.filter.predict(self.u)
        self._ahead = (posterior, self.u, self.filter.x_prior, self.filter.P_prior)
        self.filter.x, self.filter.P = posterior  # until the measurement, the estimate is the posterior

    def on_command_sent(self, u, stamp_ns: int) -> None:
        """The controller's command (R, n_inputs) answering the step stamp_ns, where on_command() gets the
        input the plant applied. A prediction through missing measurements uses it when it is newer than
        the applied input: the plant, if it is alive, flies it, and the prediction is then the closed loop
        the controller acts on. Without it, the last applied input is held open-loop while the controller
        answers the drifting prediction (a 0.5 s stall of the plant ran a roll torque up to its limit)."""
        self.u_sent = self._input(u)
        self.u_sent_stamp_ns = int(stamp_ns)

    def _input(self, u) -> np.ndarray:
        u = np.array(u, dtype=float)
        if u.shape != (self.runs, self.n_inputs) or not np.isfinite(u).all():
            msg = f'u must be finite with shape ({self.runs}, {self.n_inputs}), got shape {u.shape}'
            raise ValueError(msg)
        return u

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""
        self.runs = len(index)
        self.u = self.u[index]
        if self.u_sent is not None:
            self.u_sent = self.u_sent[index]
        if self.filter is not None:
            self.filter.keep(index)
            self._posterior = (self._posterior[0][index], self._posterior[1][index])

    def on_measurement(self, y, stamp_ns: int, clock_ns: int | None = None) -> list[Estimate]:
        """Each run's measurement (R, 4) of the step stamp_ns, received at clock_ns (the caller's clock, for
        tick()); returns the estimates to publish. StampError if it is older than the last one; ValueError
        (from the filter's update) if y is not (R, 4) finite numbers."""
        stamp_ns = int(stamp_ns)
        if (self.wait_for_command and self.filter is not None and self.last_measurement_stamp_ns is not None
                and self.u_stamp_ns < self.last_measurement_stamp_ns and stamp_ns > self.last_measurement_stamp_ns):
            self._pending = (y, stamp_ns)  # the last step's command may reach us after this measurement
            return []
        return self._process(y, stamp_ns, clock_ns)

    def on_sample(self, channels, values, stamp_ns: int, clock_ns: int | None = None) -> list[Estimate]:
        """A sample of any channels (uav_payload_core.sensing.CHANNELS), values (k,), taken at the step
        stamp_ns and received at clock_ns: the multi-rate path. A sample of a new step (its channels may be
        none: the step's tick) predicts to it, fuses and gives that step's estimate; a late one is fused
        at its own step, and the estimate carried to the current step goes out from the next. StampError
        if it is older than the filter's history; ChannelError or SampleError (ValueErrors) if it is
        malformed."""
        if not self.multirate:
            msg = "on_sample is the multi-rate path; the paper's suite is on_measurement"
            raise ValueError(msg)
        sample = Sample(int(stamp_ns), tuple(channels), np.asarray(values, dtype=float))
        if sample.values.shape != (len(sample.channels),) or not np.isfinite(sample.values).all():
            msg = f'a sample of {list(sample.channels)} needs {len(sample.channels)} finite values'
            raise SampleError(msg)
        new_step = self.fusion is None or sample.stamp_ns > self.fusion.stamp_ns
        if (new_step and self.wait_for_command and self.fusion is not None
                and self.u_stamp_ns < self.last_measurement_stamp_ns and sample.stamp_ns > self.last_measurement_stamp_ns):
            self._pending = (sample, sample.stamp_ns)  # as on_measurement: the last step's command first
            return []
        return self._process_sample(sample, clock_ns)

    def _process_sample(self, sample: Sample, clock_ns: int | None) -> list[Estimate]:
        fusion, t_ns = self.fusion, sample.stamp_ns
        if fusion is not None and t_ns > fusion.stamp_ns:
            if int(round((t_ns - self.last_measurement_stamp_ns) / self.Ts_ns)) > self.values['max_prediction_steps']:
                fusion = None  # too long without measurements: start again from this one
                self.restarts += 1
            else:
                steps = int(round((t_ns - fusion.stamp_ns) / self.Ts_ns))
                self.gap_steps += steps - 1
                for _ in range(steps):
                    fusion.predict(self.u)
        if fusion is None:
            if not reads_position(sample.channels):
                # a filter started here would take the position as zero and lurch to the first fix (a
                # vehicle at 1 m read its first GNSS sample as a 10 m/s climb): wait for one
                self.fusion = self.filter = None
                self.samples_before_position += 1
                return []
            fusion = self.fusion = self._start_fusion(sample)
            self.warmup_left = 0 if self.wait_for_command else self.values['warmup_steps']
        repeated = t_ns == self.last_measurement_stamp_ns  # a lockstep re-send of the step: the same answer
        if sample.channels:
            try:
                self.last_status = fusion.fuse(sample) or self.last_status
            except SampleError as exc:
                self.refused_samples += 1
                raise StampError(str(exc)) from None
        if self.last_measurement_stamp_ns is None or t_ns > self.last_measurement_stamp_ns:
            self.last_measurement_stamp_ns, self.last_measurement_clock_ns = t_ns, clock_ns
        self.predicted_without_measurement = int(round((fusion.stamp_ns - self.last_measurement_stamp_ns)
                                                       / self.Ts_ns))
        if t_ns < fusion.stamp_ns or (self.filter_stamp_ns is not None and t_ns <= self.filter_stamp_ns
                                      and not repeated):
            # late, or of a step tick() has published: estimates never go back; the next one has it
            return []
        self.filter_stamp_ns = t_ns
        if self.warmup_left > 0:
            self.warmup_left -= 1
            return []
        return [self._current()]

    def _noise_std(self, values: dict[str, Any]) -> dict[str, float]:
        """Each channel's noise std: the suite's (sensor_suites.noise_std), DEFAULT_NOISE_STD for the rest."""
        given = noise_std(values['sensor_suite'], values['measurement_noise_std'])
        state = dict(zip(JOINT_NAMES, values['measurement_noise_std']))
        return {c: given.get(c, state.get(c, std)) for c, std in DEFAULT_NOISE_STD.items()}

    def _start_fusion(self, sample: Sample) -> MultiRateFilter:
        """A multi-rate filter started at a sample that places the vehicle (reads_position): the positions
        it reads (y, z from the payload's if only those), zero for the angles it does not, of the prior
        std unsensed_initial_std (the filter is not sure of what it has not seen)."""
        read = dict(zip(sample.channels, sample.values.tolist()))
        theta = read.get('theta', 0.0)
        l = physical_params(self.values).l  # noqa: E741 - the paper's name
        y = read['y'] if 'y' in read else read['payload_y'] - l * np.sin(theta) if 'payload_y' in read else 0.0
        z = read['z'] if 'z' in read else read['payload_z'] + l * np.cos(theta) if 'payload_z' in read else 0.0
        start = [y, z, theta, read.get('phi', 0.0)]
        sensed = ('y' in read or 'payload_y' in read, 'z' in read or 'payload_z' in read, 'theta' in read,
                  'phi' in read)
        self.filter = filter_from_parameters(self.values, [start], self.u, sensed=sensed)
        self.filter_stamp_ns = None
        return MultiRateFilter(self.filter, self._noise_std(self.values),
                               history_steps(self.values['sensor_suite'], self.values['Ts']) + HISTORY_MARGIN_STEPS,
                               sample.stamp_ns, self.u[0])

    def _process(self, y: np.ndarray, t_ns: int, clock_ns: int | None) -> list[Estimate]:
        if t_ns == self.last_measurement_stamp_ns:
            return [self._current()]  # a repeated step (lockstep re-send): the same answer again
        if self.last_measurement_stamp_ns is not None and t_ns < self.last_measurement_stamp_ns:
            msg = 'stamp went backwards'
            raise StampError(msg)
        steps = 0
        if self.filter is not None:
            steps = int(round((t_ns - self.last_measurement_stamp_ns) / self.Ts_ns))
            if steps > self.values['max_prediction_steps']:
                self.filter = None  # too long without measurements: start again from this one
                self.restarts += 1
        self.last_measurement_stamp_ns = t_ns
        self.last_measurement_clock_ns = clock_ns
        if self.filter is None:
            self.filter = filter_from_parameters(self.values, y, self.u)
            self.filter_stamp_ns = None
            # in real time a fresh filter's first estimates (velocities from their prior) are not flown on:
            # the controller waits, and the vehicle holds on its own. Simulated time has no gaps to restart
            # from, and the sim waits for each step's command, so there it publishes at once.
            self.warmup_left = 0 if self.wait_for_command else self.values['warmup_steps']
        else:
            # redo any prediction tick() made from the last update, now that the gap is known
            self.filter.x, self.filter.P = self._posterior
            self.gap_steps += max(0, steps - 1)
            ahead, self._ahead = self._ahead, None
            if steps == 1 and ahead is not None and ahead[0] is self._posterior and ahead[1] is self.u:
                # predicted when the input came: the same arithmetic, done before the measurement
                self.filter.x_prior, self.filter.P_prior = ahead[2], ahead[3]
            else:
                for _ in range(max(1, steps)):
                    self.filter.predict(self.u)
        self.last_status = self.filter.update(y)
        self._posterior = (self.filter.x, self.filter.P)  # the filter replaces them, never changes them
        if self.filter_stamp_ns is None or t_ns > self.filter_stamp_ns:
            self.filter_stamp_ns = t_ns
            self.predicted_without_measurement = 0
            if self.warmup_left > 0:
                self.warmup_left -= 1
                return []
            return [self._current()]
        # a late measurement: estimates up to filter_stamp_ns are out already and time never goes back,
        # so carry the corrected estimate forward to it and publish from the next step on
        ahead = int(round((self.filter_stamp_ns - t_ns) / self.Ts_ns))
        for _ in range(ahead):
            self.filter.predict(self.u)
        self.predicted_without_measurement = ahead
        return []

    def tick(self, clock_ns: int, on_time: bool = True) -> Estimate | None:
        """Called every Ts on the caller's clock: in real time, predict one step through a missing
        measurement (up to max_prediction_steps). on_time False: the caller itself was stalled, so the
        silence says nothing about the measurements."""
        if self.filter is None or self.wait_for_command or self.last_measurement_clock_ns is None or self.warmup_left:
            return None
        if not on_time:
            self.last_measurement_clock_ns = clock_ns
            return None
        behind_ns = clock_ns - self.last_measurement_clock_ns
        # the first prediction 1.5 Ts after the last measurement, then one every Ts: estimates keep time
        if behind_ns < self.Ts_ns * (self.predicted_without_measurement + 1.5) or self.withheld:
            return None
        u = self.u
        if self.u_sent is not None and self.u_sent_stamp_ns > self.u_stamp_ns:
            u = self.u_sent
        if self.fusion is not None:
            self.fusion.predict(u)  # into its history: the step's sample, if it comes, is fused there
        else:
            self.filter.predict(u)
        self.predicted_without_measurement += 1
        self.filter_stamp_ns += self.Ts_ns
        return self._current()

    def resync(self, x, stamp_ns: int) -> None:
        """Continue from each run's estimate x (R, 8) of the step stamp_ns, keeping the covariance: the
        replay of a bag follows the recorded estimates, so that one differing step does not carry on."""
        if self.filter is None or self.multirate:
            msg = "resync needs a running filter (after the first measurement) of the paper's suite"
            raise ValueError(msg)
        x = np.array(x, dtype=float)
        if x.shape != (self.runs, N_STATES) or not np.isfinite(x).all():
            msg = f'x must be finite with shape ({self.runs}, {N_STATES}), got shape {x.shape}'
            raise ValueError(msg)
        x = np.concatenate([x, self.filter.x[:, N_STATES:]], axis=1)  # and the force and motors' estimates
        self.filter.x = x
        self._posterior = (x, self._posterior[1])
        self.filter_stamp_ns = self.last_measurement_stamp_ns = int(stamp_ns)

    def _current(self) -> Estimate:
        f = self.filter
        return Estimate(self.filter_stamp_ns, f.x[:, :N_STATES],
                        None if f.motor_time_constants_s is None else f.x[:, f.motor_slice],
                        self._payload() if f.payload_states else None,
                        f.x[:, f.force_slice] if f.uav_force_states else None)

    def _payload(self) -> PayloadEstimate:
        f = self.filter
        value = f.x[:, f.payload_slice]
        diagonal = np.arange(f.payload_slice.start, f.payload_slice.stop)
        std = np.sqrt(f.P[:, diagonal, diagonal])
        felt = self.u if f.motor_time_constants_s is None else f.x[:, f.motor_slice]
        taut = np.array([tension_n(x[:N_STATES], u, f.payload_params(x), self.values['inputs'])
                         for x, u in zip(f.x, felt)]) > SLACK_TENSION_SHARE * value[:, 0] * f.params.g
        observed = (std < self.values['payload_observable_fraction'] * np.asarray(self.values['payload_initial_std'])) \
            & taut[:, None]
        return PayloadEstimate(value, std, observed)
