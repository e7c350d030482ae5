"""The offline closed loop for many runs side by side: a campaign batch.

The runs of a batch fly the same scenario with the same law, filter and gains (one variant); their
plants differ (payload mass, link length, wind, noise, ...). Step for step it is run_closed_loop
for each run (tested against it): the plant, the filter and the gain arithmetic are vectorised
across the runs (uav_payload_sim.plant.BatchPlant, uav_payload_estimation.batch,
uav_payload_control.batch), and the Riccati equations are solved by Newton's method from each run's
last solution, which costs about half the Schur solve. A run that fails (FailureLimits) leaves the
batch; the others fly on.
"""

from __future__ import annotations

import numpy as np

from uav_payload_control.batch import BatchHinf, BatchLqr
from uav_payload_control.factory import controller_from_parameters, reference_from_parameters
from uav_payload_control.hinf import HinfController
from uav_payload_control.lqr import LqrController
from uav_payload_core.config import SuiteParameters, physical_params
from uav_payload_core.layout import N_MEASUREMENTS, N_STATES, PHYSICAL, Y, Z, n_inputs
from uav_payload_core.scenarios import Scenario
from uav_payload_estimation.batch import BatchHinfFilter
from uav_payload_estimation.factory import filter_from_parameters
from uav_payload_sim.plant import BatchPlant

from .closed_loop import FailureLimits, RunResult

#: The laws that fly batched; the others (NMPC) fly run by run through run_closed_loop.
BATCH_LAWS = {HinfController: BatchHinf, LqrController: BatchLqr}


def batchable(suite: SuiteParameters) -> bool:
    """True if this suite's law flies batched."""
    return suite.controller['controller_type'] in ('hinf', 'lqr')


def fly_batch(runs: list[tuple[SuiteParameters, Scenario]], limits: FailureLimits, *,
              newton: bool = True) -> list[RunResult]:
    """Fly every (suite, scenario) at once, as run_closed_loop(suite, scenario, limits) would one by
    one; the results are in the order of runs.

    The suites share the estimator's and the controller's values (one variant) and differ in the
    sim's; the scenarios share their setpoints and duration and may differ in their initial state.
    newton False: the Schur solve for every run and step (for comparison).
    """
    first, scenario = runs[0]
    if any(s.estimator != first.estimator or s.controller != first.controller for s, _ in runs):
        msg = 'the runs of a batch share the estimator and the controller values (one variant)'
        raise ValueError(msg)
    if any(sc.setpoints != scenario.setpoints or sc.duration_s != scenario.duration_s for _, sc in runs):
        msg = 'the runs of a batch fly the same setpoints for the same time'
        raise ValueError(msg)
    n_runs = len(runs)
    inputs, Ts = first.sim['inputs'], first.sim['Ts']
    n_steps = int(round(scenario.duration_s / Ts)) + 1
    m = n_inputs(inputs)
    x0 = np.array([sc.initial_state for _, sc in runs], dtype=float)
    plant = BatchPlant([s.sim for s, _ in runs], x0, n_steps)
    controller = controller_from_parameters(first.controller)
    options = {'newton': newton} if type(controller) is HinfController else {}
    law = BATCH_LAWS[type(controller)](controller, n_runs, **options)
    template = filter_from_parameters(first.estimator, np.zeros(N_MEASUREMENTS))
    estimator_hover = physical_params(first.estimator).hover_force_n
    controller_hover = controller.params.hover_force_n

    state = np.full((n_steps, n_runs, N_STATES), np.nan)
    measurement = np.full((n_steps, n_runs, N_MEASUREMENTS), np.nan)
    estimate = np.full((n_steps, n_runs, N_STATES), np.nan)
    command = np.full((n_steps, n_runs, m), np.nan)
    saturated_steps = np.zeros(n_runs, dtype=int)
    failures = np.zeros(n_runs, dtype=int)
    violations = np.zeros(n_runs, dtype=int)
    flown = np.full(n_runs, n_steps)
    reasons = [''] * n_runs
    active = np.arange(n_runs)  # the runs still flying, as indices into runs
    filt = None
    u_filter = None
    sp = None
    trajectories = list(scenario.trajectories)
    references = [reference_from_parameters(first.controller) for _ in runs]
    reference = np.full((n_steps, n_runs, N_STATES), np.nan)
    Ts_ns = int(round(Ts * 1e9))
    compute_s = 0.0
    setpoints = np.empty((n_steps, 2))
    for k in range(n_steps):
        t_ns = k * Ts_ns
        setpoint = scenario.setpoint_at(k * Ts)
        setpoints[k] = setpoint
        state[k, active] = plant.x.T
        y = plant.measure()
        measurement[k, active] = y
        if filt is None:
            filt = BatchHinfFilter(template, y)
        else:
            filt.predict(u_filter)
        filt.update(y)
        estimate[k, active] = filt.x
        # each run's reference, as its own controller would make it (from its first estimate on)
        if k == 0:
            for i, r in enumerate(active):
                references[r].start((filt.x[i, Y], filt.x[i, Z]), t_ns)
        if setpoint != sp:
            sp = setpoint
            for r in active:
                references[r].set_setpoint(setpoint, t_ns)
        while trajectories and trajectories[0].t_s <= k * Ts + 1e-9:
            change = trajectories.pop(0)
            for r in active:
                references[r].set_trajectory(change.times_s, change.points, t_ns)
        x_d, u_d = (np.array(v) for v in zip(*(references[r].sample(t_ns) for r in active)))
        reference[k, active] = x_d
        u, saturated, seconds = law.compute(filt.x, x_d, u_d)
        compute_s += seconds
        command[k, active] = u
        saturated_steps[active] += saturated
        # the command's way to the plant and to the filter: input -> WrenchStamped -> each one's input
        if inputs == PHYSICAL:
            u_plant = u_filter = u
        else:
            force_z = u[:, 1] + controller_hover
            u_plant = np.column_stack([u[:, 0], force_z - plant.params.hover_force_n, u[:, 2]])
            u_filter = np.column_stack([u[:, 0], force_z - estimator_hover, u[:, 2]])
        plant.advance(u_plant)
        why = limits.reasons(plant.x.T, law.consecutive_failures)
        ground = plant.touchdowns()
        why = np.where(why == '', ground, why)
        ended = np.flatnonzero(why != '')
        if len(ended):
            gone = active[ended]
            for i, r in zip(ended, gone):
                reasons[r] = why[i]
            flown[gone] = k + 1
            failures[gone], violations[gone] = law.failures[ended], filt.violations[ended]
            keep = np.flatnonzero(why == '')
            active = active[keep]
            for part in (plant, filt, law):
                part.keep(keep)
            u_filter = u_filter[keep]
            if len(active) == 0:
                break
    if len(active):
        failures[active], violations[active] = law.failures, filt.violations
    per_run_step = compute_s / max(1, int(flown.sum()))
    t = np.arange(n_steps) * Ts
    return [RunResult(sc, inputs, Ts, t[:flown[r]], state=state[:flown[r], r],
                      measurement=measurement[:flown[r], r], estimate=estimate[:flown[r], r],
                      command=command[:flown[r], r], wrench=[], setpoint=setpoints[:flown[r]],
                      riccati_failures=int(failures[r]), filter_violations=int(violations[r]),
                      saturated_steps=int(saturated_steps[r]), seconds={'controller': per_run_step * flown[r]},
                      solve_time_s=np.full(flown[r], per_run_step), failure_reason=reasons[r],
                      reference=reference[:flown[r], r])
            for r, (_, sc) in enumerate(runs)]
