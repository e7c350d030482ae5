"""The offline closed loop: plant, H-infinity Kalman filter (through EstimatorLoop) and controller
without middleware.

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
from uav_payload_control.factory import controller_from_parameters, reference_from_parameters
from uav_payload_core.bag import DIAGNOSTIC_ERROR, DIAGNOSTIC_OK, SuiteBagWriter
from uav_payload_core.commands import input_from_wrench, wrench_from_input
from uav_payload_core.config import SuiteParameters, physical_params
from uav_payload_core.contract import ACCEPTED_SETPOINT, APPLIED_COMMAND, ESTIMATE, MEASUREMENT, REFERENCE, \
    SIM_NODE, STATE, diagnostic_name
from uav_payload_core.ground import Touchdown
from uav_payload_core.layout import N_MEASUREMENTS, N_STATES, POSITION_INDEX, THETA, VELOCITY_INDEX, Y, Z, n_inputs
from uav_payload_core.scenarios import Scenario
from uav_payload_estimation.loop import EstimatorLoop
from uav_payload_sim.plant import plant_from_parameters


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
    wrench: list[tuple[str, float, float, float]]  # (frame, force_y, force_z, torque_x) per step
    setpoint: np.ndarray  # (N, 2)
    riccati_failures: int
    filter_violations: int
    saturated_steps: int
    seconds: dict[str, float] = field(default_factory=dict)  # wall time per component
    solve_time_s: np.ndarray | None = None  # (N,) the controller's own step time (linearise + solve + gain)
    failure_reason: str = ''  # why the run ended early ('' if it flew the whole scenario; see FailureLimits)
    reference: np.ndarray | None = None  # (N, 8) the reference state x_d the controller tracked
    touchdown: Touchdown | None = None  # the plant touched the ground (landed or crashed): it stays there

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
    """Fly one scenario; the plant starts at the scenario's initial state. limits: end the run early
    (failure_reason set, the arrays up to the last step flown) when it fails; None: fly it all (a
    non-finite state raises FloatingPointError)."""
    inputs = suite.sim['inputs']
    Ts = suite.sim['Ts']
    Ts_ns = int(round(Ts * 1e9))
    n_steps = int(round(scenario.duration_s / Ts)) + 1
    plant = plant_from_parameters(suite.sim, physical_params(suite.sim), x0=scenario.initial_state)
    controller = controller_from_parameters(suite.controller)
    reference = reference_from_parameters(suite.controller)
    est_params = physical_params(suite.estimator)
    # offline every measurement follows the command of the step before, as in lockstep
    estimator = EstimatorLoop(suite.estimator, wait_for_command=True)
    arrays = {
        'state': np.empty((n_steps, N_STATES)), 'measurement': np.empty((n_steps, N_MEASUREMENTS)),
        'estimate': np.empty((n_steps, N_STATES)), 'command': np.empty((n_steps, n_inputs(inputs))),
        'setpoint': np.empty((n_steps, 2)), 'reference': np.empty((n_steps, N_STATES)),
    }
    wrenches = []
    solve_times = np.empty(n_steps)
    seconds = dict.fromkeys(('plant', 'filter', 'controller'), 0.0)
    saturated = 0
    clock = time.perf_counter
    sp = None
    trajectories = list(scenario.trajectories)
    failure_reason, consecutive_failures, flown = '', 0, n_steps
    for k in range(n_steps):
        t = k * Ts
        t0 = clock()
        arrays['state'][k] = plant.x
        y = plant.measure()
        t1 = clock()
        (estimate,) = estimator.on_measurement(y, k * Ts_ns)
        t2 = clock()
        t_ns = k * Ts_ns
        if k == 0:
            reference.start((estimate.x[Y], estimate.x[Z]), t_ns)
        setpoint = scenario.setpoint_at(t)
        if setpoint != sp:
            sp = setpoint
            reference.set_setpoint(setpoint, t_ns)
        while trajectories and trajectories[0].t_s <= t + 1e-9:
            change = trajectories.pop(0)
            reference.set_trajectory(change.times_s, change.points, t_ns)
        x_d, u_d = reference.sample(t_ns)
        u, status = controller.compute(estimate.x, x_d, u_d, preview=lambda offsets: reference.preview(t_ns, offsets))
        saturated += status.saturated
        solve_times[k] = status.solve_time_s
        wrench = wrench_from_input(u, inputs, controller.params)
        estimator.on_command(input_from_wrench(*wrench, inputs, est_params), k * Ts_ns)
        t3 = clock()
        try:
            plant.advance(input_from_wrench(*wrench, inputs, plant.params))
        except FloatingPointError:
            if limits is None:
                raise
            plant.x = [float('nan')] * N_STATES
        t4 = clock()
        seconds['plant'] += (t1 - t0) + (t4 - t3)
        seconds['filter'] += t2 - t1
        seconds['controller'] += t3 - t2
        arrays['measurement'][k] = y
        arrays['estimate'][k] = estimate.x
        arrays['command'][k] = u
        arrays['setpoint'][k] = sp
        arrays['reference'][k] = x_d
        wrenches.append(wrench)
        if limits is not None:
            consecutive_failures = 0 if status.riccati_ok else consecutive_failures + 1
            failure_reason = limits.reasons(np.array(plant.x), [consecutive_failures])[0]
            if not failure_reason and plant.touchdown is not None:
                failure_reason = plant.touchdown.describe()
            if failure_reason:
                flown = k + 1
                break
    arrays = {name: a[:flown] for name, a in arrays.items()}
    return RunResult(scenario, inputs, Ts, np.arange(flown) * Ts, wrench=wrenches,
                     riccati_failures=controller.failures, filter_violations=estimator.filter.violations,
                     saturated_steps=saturated, seconds=seconds, solve_time_s=solve_times[:flown],
                     failure_reason=failure_reason, touchdown=plant.touchdown, **arrays)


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
    with SuiteBagWriter(path, params_file_text=params_file_text) as bag:
        last_sp = None
        for k, t in enumerate(result.t):
            ns = int(round(t * 1e9))
            x = result.state[k]
            sp = tuple(result.setpoint[k])
            if sp != last_sp:
                bag.write_setpoint(ns, ns, *sp)
                bag.write_setpoint(ns, ns, *sp, topic=ACCEPTED_SETPOINT)  # the controller acts on it at once
                last_sp = sp
            while modes and modes[0][0] <= t + 1e-9:
                _write_sim_status(bag, ns, modes.pop(0), result.touchdown)
            bag.write_joint_state(STATE, ns, ns, x[position], x[velocity])
            bag.write_joint_state(MEASUREMENT, ns, ns, result.measurement[k])
            xh = result.estimate[k]
            bag.write_joint_state(ESTIMATE, ns, ns, xh[position], xh[velocity])
            bag.write_command(ns, ns, *result.wrench[k])
            bag.write_command(ns, ns, *result.wrench[k], topic=APPLIED_COMMAND)  # no link offline: as commanded
            if result.reference is not None:
                xd = result.reference[k]
                bag.write_joint_state(REFERENCE, ns, ns, xd[position], xd[velocity])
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
