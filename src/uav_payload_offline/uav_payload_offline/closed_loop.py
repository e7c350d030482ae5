"""The offline closed loop: plant, H-infinity Kalman filter (through EstimatorLoop) and controller
without middleware, for one run or a campaign batch of runs side by side (fly_runs).

The same core classes as the nodes, the same parameters file, the same command conversion
(input vector -> WrenchStamped fields -> plant input), the same estimator sequencing and the same
bag topics, stamped with simulated time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uav_payload_analysis import metrics
from uav_payload_control.adaptation import PayloadAdaptation
from uav_payload_control.factory import controller_from_parameters, reference_from_parameters
from uav_payload_control.force_compensation import ForcePrediction, check_law, law_inputs
from uav_payload_control.prediction import DelayCompensation
from uav_payload_control.reference import ReferenceTables
from uav_payload_core.bag import DIAGNOSTIC_ERROR, DIAGNOSTIC_OK, SuiteBagWriter
from uav_payload_core.commands import COMMAND_FRAME, input_columns, wrench_columns
from uav_payload_core.config import SuiteParameters, physical_params
from uav_payload_core.contract import ACCEPTED_SETPOINT, APPLIED_COMMAND, ESTIMATE, ESTIMATOR_NODE, FORCE_ESTIMATE, \
    MEASUREMENT, REFERENCE, SIM_NODE, STATE, WORLD_FRAME, diagnostic_name
from uav_payload_core.ground import Touchdown
from uav_payload_core.layout import JOINT_NAMES, N_MEASUREMENTS, N_STATES, POSITION_INDEX, THETA, VELOCITY_INDEX, Y, \
    Z, n_inputs
from uav_payload_core.scenarios import Scenario
from uav_payload_estimation.loop import EstimatorLoop, payload_diagnostics
from uav_payload_sim.link import RunLinks, step_mean
from uav_payload_sim.plant import Plant


#: an offline bag's estimator diagnostics come every this many s, as the live nodes' do
DIAGNOSTICS_PERIOD_S = 1.0


@dataclass(frozen=True)
class FailureLimits:
    """When a run has failed and ends early: the UAV out of y_range_m or z_range_m (m), the payload
    beyond max_theta_rad, a non-finite state, or solver_failure_storm failed solves in a row; and
    any touch-down on the plant's ground (a crash, or a landing the scenario did not ask for)."""

    y_range_m: tuple[float, float] = (-100.0, 100.0)
    z_range_m: tuple[float, float] = (-100.0, 100.0)
    max_theta_rad: float = np.pi / 2
    solver_failure_storm: int = 25

    def reasons(self, x: np.ndarray, consecutive_failures) -> np.ndarray:
        """The reason each run of x (R, 8) has failed ('' where it has not), from its state and its
        failed solves in a row (R,)."""
        x = np.atleast_2d(x)
        why = np.full(len(x), '', dtype=object)
        storm = np.asarray(consecutive_failures) >= self.solver_failure_storm
        why[storm] = f'solver failure storm ({self.solver_failure_storm} failed solves in a row)'
        theta = np.abs(x[:, THETA]) > self.max_theta_rad
        why[theta] = f'payload beyond {self.max_theta_rad:.3g} rad'
        out = (x[:, Y] < self.y_range_m[0]) | (x[:, Y] > self.y_range_m[1]) | (x[:, Z] < self.z_range_m[0]) | \
            (x[:, Z] > self.z_range_m[1])
        why[out] = 'left the flight envelope'
        why[~np.isfinite(x).all(axis=1)] = 'non-finite state'
        return why


@dataclass
class RunResult:
    """A closed-loop run sampled every Ts: arrays have one row per step k (t = k Ts)."""

    scenario: Scenario
    inputs: str
    Ts: float
    t: np.ndarray  # (N,) s
    state: np.ndarray  # (N, 8) true state
    measurement: np.ndarray  # (N, 4)
    estimate: np.ndarray  # (N, 8)
    command: np.ndarray  # (N, n_inputs) in the controller's convention
    wrench: np.ndarray  # (N, 3) the command's fields force_y, force_z, torque_x (frame: commands.COMMAND_FRAME)
    # (N, 3) the same fields of what the plant applied over each step (uav_payload/applied_command): behind a
    # late link the command that had arrived by then (a step's mean where one arrives within it)
    applied_wrench: np.ndarray
    setpoint: np.ndarray  # (N, 2)
    riccati_failures: int
    filter_violations: int
    saturated_steps: int
    seconds: dict[str, float] = field(default_factory=dict)  # wall time per component
    solve_time_s: np.ndarray | None = None  # (N,) the controller's own step time (linearise + solve + gain)
    failure_reason: str = ''  # why the run ended early ('' if it flew the whole scenario; see FailureLimits)
    reference: np.ndarray | None = None  # (N, 8) the reference state x_d the controller tracked
    touchdown: Touchdown | None = None  # the plant touched the ground (landed or crashed): it stays there
    # a sensor suite other than the paper's: every sample as it arrived, (arrival step, step taken,
    # channels, values (k,)), in the order the estimator got them; measurement is then what of y, z,
    # theta, phi was taken at each step and there on time (NaN where not)
    samples: list[tuple[int, int, tuple[str, ...], np.ndarray]] | None = None
    # the link's tension at each step's state (N; Plant.link_tension_n: the rigid link's may be
    # negative, where it would push), and with a cable (link: cable) whether it was slack then (0 tension)
    tension_n: np.ndarray | None = None
    slack: np.ndarray | None = None
    retightenings: int = 0
    # with the estimator's payload_estimation: (N, 2) the payload mass (kg) and link length (m) it learnt,
    # (N, 2) their standard deviations, and (N, 2) whether the measurements pinned each down then
    # (EstimatorLoop's PayloadEstimate)
    payload_estimate: np.ndarray | None = None
    payload_std: np.ndarray | None = None
    payload_observed: np.ndarray | None = None
    # with the estimator's wind states (wind_force_noise_n2_s > 0): (N, 2) the world force on the UAV beyond
    # its model it estimated (N, y and z), as published on uav_payload/force_estimate
    force_estimate: np.ndarray | None = None

    def segment_metrics(self) -> list[tuple[metrics.Segment, np.ndarray, dict]]:
        """metrics.segment_metrics of the run's true state against its scenario's setpoints."""
        changes = self.scenario.setpoints
        x = self.state
        return metrics.segment_metrics(self.t, x[:, Y], x[:, Z], x[:, THETA], np.array([c.t_s for c in changes]),
                                       np.array([(c.y_m, c.z_m) for c in changes]), self.Ts,
                                       (x[0, Y], x[0, Z]) if len(x) else None)

    def plant_modes(self) -> list[tuple[float, str, str]]:
        """(t s, mode, why) of each change of the plant's mode, as the live sim reports them: offline the
        plant flies the commands ('external') until it touches the ground ('landed' or 'crashed')."""
        modes = [(0.0, 'external', 'first command')]
        if self.touchdown is not None:
            modes.append((self.touchdown.t_s, 'crashed' if self.touchdown.crashed else 'landed',
                          self.touchdown.describe()))
        return modes


def run_closed_loop(suite: SuiteParameters, scenario: Scenario, limits: FailureLimits | None = None) -> RunResult:
    """Fly one scenario (fly_runs of one run); the plant starts at the scenario's initial state. limits:
    end the run early (failure_reason set, the arrays up to the last step flown) when it fails; None:
    fly it all (a non-finite state raises FloatingPointError)."""
    return fly_runs([(suite, scenario)], limits)[0]


def fly_batch(runs: list[tuple[SuiteParameters, Scenario]], limits: FailureLimits, *,
              newton: bool = True) -> list[RunResult]:
    """fly_runs of a campaign batch (the name the campaign and the benchmarks use)."""
    return fly_runs(runs, limits, newton=newton)


class _Runs:
    """The per-step records of R runs, (steps, R, ...) arrays, cut to each run's own length at the end."""

    def __init__(self, n_steps: int, runs: int, m: int) -> None:
        widths = {'state': N_STATES, 'measurement': N_MEASUREMENTS, 'estimate': N_STATES, 'command': m,
                  'wrench': 3, 'applied_wrench': 3, 'reference': N_STATES, 'tension_n': 1, 'slack': 1,
                  'payload_estimate': 2, 'payload_std': 2, 'payload_observed': 2, 'force_estimate': 2}
        # one wide row per step and run (one store a step), split into the named arrays at the end
        self.names = tuple(widths)
        self.edges = np.cumsum([0, *widths.values()])
        self.rows = np.full((n_steps, runs, self.edges[-1]), np.nan)
        self.solve_time_s = np.zeros((n_steps, runs))
        self.setpoint = np.empty((n_steps, 2))
        self.saturated = np.zeros((n_steps, runs), dtype=bool)
        # each step's wall time (plant, filter, controller) for all the runs flying, and their number
        self.step_seconds = np.zeros((n_steps, 3))
        self.flying = np.ones(n_steps)
        # how each run ended: steps flown, why it ended early, its touch-down, failed solves, violations
        self.flown = np.full(runs, n_steps)
        self.reasons = [''] * runs
        self.touchdowns: list[Touchdown | None] = [None] * runs
        self.failures, self.violations = np.zeros(runs, dtype=int), np.zeros(runs, dtype=int)
        self.retightenings = np.zeros(runs, dtype=int)

    def record(self, k: int, active, *values) -> None:
        """Step k of the active runs: state, measurement, estimate, command, wrench, applied wrench,
        reference, tension, slack, payload estimate, its std and observed, force estimate ((R, .) each)."""
        self.rows[k, active] = np.concatenate(values, axis=1)

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        return {name: self.rows[:, :, lo:hi] for name, lo, hi in zip(self.names, self.edges[:-1], self.edges[1:])}

    def end(self, r: int, steps: int, reason: str, touchdown: Touchdown | None, failures: int, violations: int,
            retightenings: int = 0) -> None:
        """Run r ended after steps (reason '': it flew the whole scenario)."""
        self.flown[r], self.reasons[r], self.touchdowns[r] = steps, reason, touchdown
        self.failures[r], self.violations[r], self.retightenings[r] = failures, violations, retightenings

    def seconds(self, steps: int) -> dict[str, float]:
        """A run's share of the wall time over its first steps."""
        shares = self.step_seconds[:steps].T @ (1.0 / self.flying[:steps])
        return dict(zip(('plant', 'filter', 'controller'), map(float, shares)))

    def results(self, runs: list[tuple[SuiteParameters, Scenario]], inputs: str, Ts: float) -> list[RunResult]:
        t = np.arange(len(self.setpoint)) * Ts
        arrays, saturated = self.arrays, self.saturated.sum(axis=0)
        out = []
        for r, ((_, sc), n) in enumerate(zip(runs, self.flown)):
            columns = {name: a[:n, r].copy() for name, a in arrays.items()}
            tension, slack = columns.pop('tension_n')[:, 0], columns.pop('slack')[:, 0]
            for name in ('payload_estimate', 'payload_std', 'payload_observed', 'force_estimate'):
                if np.isnan(columns[name]).all():
                    columns[name] = None
            if columns['payload_observed'] is not None:
                columns['payload_observed'] = columns['payload_observed'] > 0.5
            out.append(RunResult(sc, inputs, Ts, t[:n], setpoint=self.setpoint[:n],
                                 riccati_failures=int(self.failures[r]), filter_violations=int(self.violations[r]),
                                 saturated_steps=int(saturated[r]), seconds=self.seconds(n),
                                 solve_time_s=self.solve_time_s[:n, r], failure_reason=self.reasons[r],
                                 touchdown=self.touchdowns[r], tension_n=tension,
                                 slack=None if np.isnan(slack).all() else slack > 0.5,
                                 retightenings=int(self.retightenings[r]), **columns))
        return out


def _check_batch(runs: list[tuple[SuiteParameters, Scenario]]) -> None:
    first, scenario = runs[0]
    if any(s.estimator != first.estimator or s.controller != first.controller for s, _ in runs):
        msg = 'the runs of a batch share the estimator and the controller values (one variant)'
        raise ValueError(msg)
    if any(sc.setpoints != scenario.setpoints or sc.duration_s != scenario.duration_s for _, sc in runs):
        msg = 'the runs of a batch fly the same setpoints for the same time'
        raise ValueError(msg)


def fly_runs(runs: list[tuple[SuiteParameters, Scenario]], limits: FailureLimits | None, *,
             newton: bool = True) -> list[RunResult]:
    """Fly every (suite, scenario) side by side: the one offline closed loop. Results in the order of runs.

    The suites share the estimator's and the controller's values (one variant) and differ in the sim's;
    the scenarios share their setpoints and duration and may differ in their initial state. Each step:
    the plant's measurement goes to the estimator (EstimatorLoop, as the node sequences it in simulated
    time), each run's reference is sampled as its own controller would make it, the law's input goes
    through the command's fields (commands.wrench_columns, input_columns) to the plant's and the filter's
    models, and a
    run that fails (limits, or a touch-down) leaves the others flying. The plant and the filter are the
    nodes' classes for R runs (one run: their float path, the nodes' own); the law is its runs form,
    whose H-infinity Riccati equations are solved by chord and Newton steps from each run's last
    solution (newton False: the Schur solve every step), or the node's controller for one run.
    limits None: fly it all (a non-finite state raises FloatingPointError).
    A sensor suite other than the paper's flies run by run (the multi-rate filter is one run's): its
    samples go to the estimator as they arrive (EstimatorLoop.on_sample), late ones first.
    """
    _check_batch(runs)
    first, _ = runs[0]
    suites = {s.sim['sensor_suite'] for s, _ in runs} | {first.estimator['sensor_suite']}
    if len(suites) > 1:
        msg = f"the sim and the estimator of a batch sense one suite, got {sorted(suites)}"
        raise ValueError(msg)
    if (first.estimator['sensor_suite'] != 'paper' or first.controller['adaptive_payload']) and len(runs) > 1:
        return [fly_runs([run], limits, newton=newton)[0] for run in runs]
    flight = _Flight(runs, newton)
    for k in range(flight.n_steps):
        broken = flight.step(k)
        if limits is None:
            if broken.any():
                msg = f'plant state became non-finite at t = {k * flight.Ts:.2f} s'
                raise FloatingPointError(msg)
            continue
        if not flight.retire(k, limits, broken):
            break
    return flight.results()


class _Flight:
    """fly_runs' runs in flight: the parts (plant, estimator, law, references, link, compensation), the
    record, and which runs still fly. step(k) is one sampling period of all of them."""

    def __init__(self, runs: list[tuple[SuiteParameters, Scenario]], newton: bool):
        first, scenario = runs[0]
        self.runs, self.scenario = runs, scenario
        self.inputs, self.Ts = first.sim['inputs'], first.sim['Ts']
        self.Ts_ns = int(round(self.Ts * 1e9))
        self.n_steps = int(round(scenario.duration_s / self.Ts)) + 1
        self.plant = Plant.from_parameters([s.sim for s, _ in runs], [sc.initial_state for _, sc in runs])
        self.law = controller_from_parameters(first.controller, len(runs), newton=newton)
        self.estimator = EstimatorLoop(first.estimator, wait_for_command=True, runs=len(runs))
        self.estimator_hover = physical_params(first.estimator).hover_force_n
        self.references = [reference_from_parameters(first.controller) for _ in runs]
        self.tables = ReferenceTables(self.references)
        self.links = RunLinks.from_parameters([s.sim for s, _ in runs])  # None: the commands fly at their stamps
        self.compensation = DelayCompensation.from_parameters(first.controller, len(runs))  # None: off
        self.lead_ns = int(round(first.controller['delay_compensation_s'] * 1e9))
        # the adaptive option: the law's model follows the payload the filter learns (one run)
        self.adaptation = (PayloadAdaptation(self.law, physical_params(first.controller))
                           if first.controller['adaptive_payload'] else None)
        self.force_compensation = first.controller['force_compensation']
        if self.force_compensation:
            check_law(self.law)
        self.force_prediction = ForcePrediction.from_parameters(first.controller, len(runs))
        self.record = _Runs(self.n_steps, len(runs), n_inputs(self.inputs))
        self.samples = None if self.plant.sampler is None else []
        self.no_slack = np.full((len(runs), 1), np.nan)
        self.no_payload = np.full((len(runs), 2), np.nan)
        self.active = np.arange(len(runs))  # the runs still flying, as indices into runs
        self.rows = slice(None)  # active as an index into the records: all of them while none has ended
        self.trajectories = list(scenario.trajectories)
        self.last_setpoint = None
        self.zeros = np.zeros(len(runs))  # force_y of the physical inputs' commands

    def step(self, k: int) -> np.ndarray:
        """Sense, estimate, control, command and advance the plant by one step; which runs broke (R,)."""
        clock = time.perf_counter
        plant, record, active = self.plant, self.record, self.active
        t_ns = k * self.Ts_ns
        t0 = clock()
        x = plant.states  # a view: the step replaces the plant's array, it does not change it
        tension = plant.link_tension_n()[:, None]
        slack = self.no_slack[:len(active)] if plant.cable is None else plant.cable.slack[:, None].astype(float)
        if self.samples is None:
            y = plant.measure()
            t1 = clock()
            (estimate,) = self.estimator.on_measurement(y, t_ns)
        else:
            y, estimate = _sense(plant.arrivals(), self.estimator, k, self.Ts_ns, self.samples)
            t1 = clock()
        xhat = estimate.x
        if self.adaptation is not None and estimate.payload is not None:
            self.adaptation.update(*estimate.payload.value[0].tolist())
        t2 = clock()
        u, saturated, seconds, x_d = self._control(k, t_ns, xhat, self._actuators(estimate.actuators),
                                                   estimate.uav_force_n)
        wrench, told, flown, switch = self._command(t_ns, u)
        t3 = clock()
        u_plant = np.array(input_columns(*flown, self.inputs, plant.hover_forces_n)).T
        if switch is not None:
            switch = (switch[0], np.array(input_columns(*switch[1].T, self.inputs, plant.hover_forces_n)).T)
        broken = plant.advance(u_plant, switch)
        t4 = clock()
        record.step_seconds[k] = (t1 - t0) + (t4 - t3), t2 - t1, t3 - t2
        record.flying[k] = len(active)
        record.solve_time_s[k, self.rows] = seconds
        record.saturated[k, self.rows] = saturated
        payload = (self.no_payload[:len(active)],) * 3 if estimate.payload is None else estimate.payload
        force = self.no_payload[:len(active)] if estimate.uav_force_n is None else estimate.uav_force_n
        record.record(k, self.rows, x, y, xhat, u, wrench, np.array(told).T, x_d, tension, slack, *payload, force)
        return broken

    def _actuators(self, estimated: np.ndarray | None) -> np.ndarray | None:
        """The filter's motors' outputs (R, m) in the law's model (its hover, for the virtual inputs), as the
        estimate's effort carries them live; None without them."""
        if estimated is None or not self.law.shaping.n_motors:
            return None
        fields = wrench_columns(estimated.T, self.inputs, self.estimator_hover, self.zeros[:len(self.active)])
        return np.array(input_columns(*fields, self.inputs, self.law.params.hover_force_n)).T

    def _control(self, k: int, t_ns: int, xhat: np.ndarray, actuators: np.ndarray | None,
                 uav_force_n: np.ndarray | None):
        """The law's input for each active run: (u, saturated, solve seconds, x_d); uav_force_n: the
        filter's estimate of the force on the UAV beyond its model (R, 2) N, or None."""
        setpoint = self.scenario.setpoint_at(k * self.Ts)
        _steer(self.references, self.active, k, self.Ts, t_ns, xhat, setpoint, self.last_setpoint,
               self.trajectories)
        self.last_setpoint = self.record.setpoint[k] = setpoint
        # with delay compensation the law acts where the vehicle will be when this command arrives
        acts_ns = t_ns + self.lead_ns
        x_d, u_d = self.tables.sample(self.active, acts_ns)
        if self.adaptation is not None:
            u_d = self.adaptation.feedforward(u_d)
        compensating = self.force_compensation and uav_force_n is not None
        x_law, actuators, x_d, u_d = law_inputs(
            self.compensation, xhat, actuators, x_d, u_d, uav_force_n if compensating else None,
            self.force_prediction.update(uav_force_n, t_ns) if compensating else None, self.law.params, self.inputs)
        references, active = self.references, self.active
        u, status = self.law.compute(x_law, x_d, u_d, lambda i: _preview(references[active[i]], acts_ns), actuators)
        if self.compensation is not None:
            self.compensation.sent(u)
        return u, status.saturated, status.solve_time_s, x_d

    def _command(self, t_ns: int, u: np.ndarray):
        """The command's way to the filter and the plant: its fields, then each one's model of the input.
        Returns (the wrench's fields (R, 3), what the filter is told, what the plant flies, the link's
        switch within the step or None); the filter has been given its input."""
        # the law's model's hover (the learnt payload's, with the adaptive option), as the node's command
        fields = wrench_columns(u.T, self.inputs, self.law.params.hover_force_n, self.zeros[:len(self.active)])
        wrench = np.array(fields).T
        # what the link delivers (the command's fields): the filter gets the input the plant flies from
        # the step's start, as the sim node's applied_command tells it live
        flown, switch = (fields, None) if self.links is None else self.links.deliver(t_ns, wrench, self.Ts_ns)
        if self.links is not None:
            told = tuple(step_mean(flown, switch, self.Ts).T)  # a command that arrives within the step: the mean
            flown = tuple(flown.T)
        else:
            told = fields
        u_filter = np.array(input_columns(*told, self.inputs, self.estimator_hover)).T
        self.estimator.on_command(u_filter, t_ns)
        return wrench, told, flown, switch

    def retire(self, k: int, limits: FailureLimits, broken: np.ndarray) -> bool:
        """End the runs that failed at step k; False once none flies."""
        keep = _retire(self.record, k, self.active, limits, broken, self.plant, self.estimator, self.law)
        if keep is None:
            return True
        self.active = self.rows = self.active[keep]
        if len(self.active) == 0:
            return False
        for part in (self.plant, self.estimator, self.law, self.links, self.compensation, self.force_prediction):
            if part is not None:
                part.keep(keep)
        return True

    def results(self) -> list[RunResult]:
        record, plant = self.record, self.plant
        for i, r in enumerate(self.active):
            record.end(r, record.flown[r], '', plant.touchdown_of(i), self.law.failures[i],
                       self.estimator.filter.violations[i], _retightenings(plant, i))
        results = record.results(self.runs, self.inputs, self.Ts)
        if self.samples is not None:
            results[0].samples = [s for s in self.samples if s[0] < len(results[0].t)]
        return results


def _retightenings(plant, i: int) -> int:
    return 0 if plant.cable is None else int(plant.cable.retightenings[i])


def _sense(arrivals, estimator: EstimatorLoop, k: int, Ts_ns: int, samples: list) -> tuple[np.ndarray, object]:
    """Step k's samples of one run to the estimator, in their order (late first, the step's own last);
    returns the step's y, z, theta, phi on time ((1, 4), NaN where not sampled) and its estimate."""
    for arrival in arrivals:
        values = arrival.values[0]
        samples.append((k, arrival.taken, arrival.channels, values))
        estimates = estimator.on_sample(arrival.channels, values, arrival.taken * Ts_ns)
    read = dict(zip(arrivals[-1].channels, arrivals[-1].values[0]))
    return np.array([[read.get(c, np.nan) for c in JOINT_NAMES]]), estimates[0]


def _retire(record: _Runs, k: int, active: np.ndarray, limits: FailureLimits, broken: np.ndarray, plant, estimator,
            law) -> np.ndarray | None:
    """End the runs that failed at step k (limits, a non-finite state, a touch-down) in the record;
    returns the indices (into active) of the runs that fly on, or None if all do."""
    why = limits.reasons(np.where(broken[:, None], np.nan, plant.states), law.consecutive_failures)
    why = np.where(why == '', plant.touchdowns(), why)
    ended = np.flatnonzero(why != '')
    if not len(ended):
        return None
    for i in ended:
        record.end(active[i], k + 1, why[i], plant.touchdown_of(i), law.failures[i],
                   estimator.filter.violations[i], _retightenings(plant, i))
    return np.flatnonzero(why == '')


def _steer(references, active, k: int, Ts: float, t_ns: int, xhat: np.ndarray, setpoint, last_setpoint,
           trajectories: list) -> None:
    """Each run's reference, as its own controller makes it: started from its first estimate, then the
    scenario's setpoint changes and trajectories as they come (trajectories: those still to come)."""
    if k == 0:
        for i, r in enumerate(active):
            references[r].start((xhat[i, Y], xhat[i, Z]), t_ns)
    if setpoint != last_setpoint:
        for r in active:
            references[r].set_setpoint(setpoint, t_ns)
    while trajectories and trajectories[0].t_s <= k * Ts + 1e-9:
        change = trajectories.pop(0)
        for r in active:
            references[r].set_trajectory(change.times_s, change.points, t_ns)


def _preview(reference, t_ns: int):
    return lambda offsets: reference.preview(t_ns, offsets)


def _write_sim_status(bag: SuiteBagWriter, ns: int, change: tuple[float, str, str], touchdown) -> None:
    """The sim's diagnostics at a change of the plant's mode, with the keys the live sim publishes."""
    _, mode, why = change
    values = {'mode': mode, 'failsafe_entries': 0, 'time_mode': 'offline'}
    level = DIAGNOSTIC_OK
    if mode in ('landed', 'crashed'):
        values.update(touchdown_speed_m_s=touchdown.speed_m_s, touchdown_time_s=touchdown.t_s,
                      touchdown_body=touchdown.body)
        level = DIAGNOSTIC_ERROR if touchdown.crashed else DIAGNOSTIC_OK
    bag.write_diagnostics(ns, ns, diagnostic_name(SIM_NODE), level, why if mode != 'external' else 'stepping', values)


def write_run_bag(result: RunResult, path: str | Path, params_file_text: str | None = None) -> float:
    """Write a run as a bag (log time = stamp = simulated time); returns the seconds it took."""
    t0 = time.perf_counter()
    position, velocity = list(POSITION_INDEX), list(VELOCITY_INDEX)
    modes = result.plant_modes()
    frame = COMMAND_FRAME[result.inputs]
    samples = list(result.samples or ())
    with SuiteBagWriter(path, params_file_text=params_file_text) as bag:
        last_sp = None
        for k, t in enumerate(result.t):
            ns = int(round(t * 1e9))
            x = result.state[k]
            sp = tuple(result.setpoint[k])
            if sp != last_sp:
                # as the live recorder: what the controller accepted (at once), not the request
                bag.write_setpoint(ns, ns, *sp, topic=ACCEPTED_SETPOINT)
                last_sp = sp
            while modes and modes[0][0] <= t + 1e-9:
                _write_sim_status(bag, ns, modes.pop(0), result.touchdown)
            tension = () if result.tension_n is None else (0.0, 0.0, float(result.tension_n[k]), 0.0)
            bag.write_joint_state(STATE, ns, ns, x[position], x[velocity], effort=tension)
            if result.samples is None:
                bag.write_joint_state(MEASUREMENT, ns, ns, result.measurement[k])
            while samples and samples[0][0] == k:
                # as the sim publishes them: at their arrival, stamped when taken, named by their channels
                _, taken, channels, values = samples.pop(0)
                bag.write_joint_state(MEASUREMENT, ns, int(round(taken * result.Ts * 1e9)), values, names=channels)
            xh = result.estimate[k]
            bag.write_joint_state(ESTIMATE, ns, ns, xh[position], xh[velocity])
            bag.write_command(ns, ns, frame, *map(float, result.wrench[k]))
            bag.write_command(ns, ns, frame, *map(float, result.applied_wrench[k]), topic=APPLIED_COMMAND)
            if result.reference is not None:
                xd = result.reference[k]
                bag.write_joint_state(REFERENCE, ns, ns, xd[position], xd[velocity])
            if result.force_estimate is not None:
                bag.write_command(ns, ns, WORLD_FRAME, *map(float, result.force_estimate[k]), 0.0,
                                  topic=FORCE_ESTIMATE)
            if result.payload_estimate is not None:
                bag.write_payload_estimate(ns, ns, *result.payload_estimate[k])
                if k % max(1, int(round(DIAGNOSTICS_PERIOD_S / result.Ts))) == 0:
                    bag.write_diagnostics(ns, ns, diagnostic_name(ESTIMATOR_NODE), DIAGNOSTIC_OK, 'estimating',
                                          payload_diagnostics(result.payload_estimate[k], result.payload_std[k],
                                                              result.payload_observed[k]))
    return time.perf_counter() - t0


def segment_table(result: RunResult) -> list[dict[str, float]]:
    """metrics.step_metrics of each setpoint segment of the scenario (the report's metrics), from
    the true state, plus final_theta_rad: the peak |theta| over the segment's last second."""
    rows = []
    for _, mask, row in result.segment_metrics():
        t, x = result.t[mask], result.state[mask]
        row['final_theta_rad'] = float(np.abs(x[t >= t[-1] - 1.0, THETA]).max())
        rows.append(row)
    return rows
