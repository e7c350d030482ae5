"""Benchmark of the numerical core (make bench): controller step, offline loop speed, trajectory fit.

Prints figures; asserts nothing (timing targets live here, never in unit tests).
BENCH_QUICK=1 runs a tiny version (a smoke test that the benchmark works, not a measurement).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from uav_payload_control.base import Controller, hover_target
from uav_payload_control.factory import controller_from_parameters
from uav_payload_core.config import DEFAULT_PARAMS_FILE as PARAMS
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag


def controller_step_times(controller: Controller, states: np.ndarray, setpoints: np.ndarray) -> np.ndarray:
    """Linearise + solve + gain time (s) of each step, replaying an estimate trajectory."""
    controller.reset()
    times = np.empty(len(states))
    for k, (x, sp) in enumerate(zip(states, setpoints)):
        _, status = controller.compute([x], [hover_target(sp)])
        times[k] = status.solve_time_s[0]
    return times


def main() -> None:
    quick = os.environ.get('BENCH_QUICK') == '1'
    scenarios = load_scenarios()
    if quick:
        scenarios = {n: dataclasses.replace(scenarios[n], duration_s=1.0) for n in (1, 5)}
    print('== controller step (linearise + Riccati solve + gain), replaying scenario 5 estimates ==')
    for inputs in ('physical', 'virtual'):
        suite = load_suite_parameters(PARAMS, inputs)
        run = run_closed_loop(suite, scenarios[5])
        figures = {}
        # interleave the two solvers in rounds so that machine noise hits both alike
        rounds = {'schur': [], 'scipy': []}
        for _ in range(3):
            for solver in rounds:
                ctl = controller_from_parameters(suite.controller)
                ctl.solver = solver
                rounds[solver].append(controller_step_times(ctl, run.estimate, run.setpoint))
        for solver, parts in rounds.items():
            t = np.concatenate(parts) * 1e3
            figures[solver] = (np.median(t), np.percentile(t, 99))
            print(f'  {inputs:8s} {solver:6s}: median {figures[solver][0]:.3f} ms, p99 {figures[solver][1]:.3f} ms '
                  f'({len(t)} steps)')
        print(f'  {inputs:8s} speed-up of the Schur solver over scipy.solve_continuous_are: '
              f'{figures["scipy"][0] / figures["schur"][0]:.1f}x (medians, same run)')

    print('== offline closed loop (plant + filter + controller + bag writing), all six scenarios ==')
    for inputs in ('physical', 'virtual'):
        suite = load_suite_parameters(PARAMS, inputs)
        totals = dict.fromkeys(('plant', 'filter', 'controller', 'bag'), 0.0)
        sim_seconds = wall = 0.0
        with tempfile.TemporaryDirectory() as tmp:
            for number, scenario in scenarios.items():
                t0 = time.perf_counter()
                run = run_closed_loop(suite, scenario)
                totals['bag'] += write_run_bag(run, Path(tmp) / f'bag{number}')
                wall += time.perf_counter() - t0
                sim_seconds += scenario.duration_s
                for key, value in run.seconds.items():
                    totals[key] += value
        steps = sim_seconds / 0.01
        print(f'  {inputs:8s}: {sim_seconds:.0f} s simulated in {wall:.2f} s wall = {sim_seconds / wall:.1f}x real time')
        for key, value in totals.items():
            print(f'            {key:10s} {1e6 * value / steps:7.1f} us/step  ({100 * value / wall:4.1f} %)')
        other = wall - sum(totals.values())
        print(f'            {"loop other":10s} {1e6 * other / steps:7.1f} us/step  ({100 * other / wall:4.1f} %)')

    trajectory_fit_cost(quick)
    cable_step_cost(quick)
    filter_step_cost(quick)


def cable_step_cost(quick: bool) -> None:
    """The plant's step with a cable against the rigid link (target: at most 2x), one run (the sim node's)
    and a batch of 64 (the campaign's): taut at hover, and with every run slack (a drop with drag)."""
    from uav_payload_core.cable import Cable
    from uav_payload_core.model import Params, equilibrium_input
    from uav_payload_sim.disturbances import Disturbance, PayloadDrag
    from uav_payload_sim.plant import Plant

    print('== the plant step: cable against rigid link (target <= 2x) ==')
    params = Params(1.0, 0.3, 0.8, 0.02)
    steps = 50 if quick else 2000
    hover = equilibrium_input(params)
    drag = Disturbance(terms=(PayloadDrag(0.05),))
    for runs in (1, 64):
        figures = {}
        for name, cable, u, disturbance in (('rigid', False, hover, None), ('cable, taut', True, hover, None),
                                            ('cable, slack', True, np.zeros(2), drag)):
            x0 = [0.0, 0.0, 1e4, 0.0, 0.1, 0.0, 0.0, 0.0]  # high: the drop stays in the air
            plant = Plant(params, inputs='physical', x0=[x0] * runs, Ts=0.01,
                          rngs=[np.random.default_rng(r) for r in range(runs)], substeps=2,
                          cable=Cable(0.0, runs) if cable else None, disturbances=[disturbance or Disturbance()] * runs)
            command = np.tile(u, (runs, 1))
            t0 = time.perf_counter()
            for _ in range(steps):
                plant.advance(command)
            figures[name] = (time.perf_counter() - t0) / steps
        rigid = figures['rigid']
        print(f'  {runs:3d} run(s): ' + ', '.join(f'{name} {1e6 * value:.1f} us/step ({value / rigid:.2f}x)'
                                                for name, value in figures.items()))


def filter_step_cost(quick: bool) -> None:
    """The filter's step (predict + update) with the wind in its state against the paper's 8 states, one
    run (the estimator node's) and a batch of 64 (the campaign's)."""
    from uav_payload_core.model import equilibrium_input
    from uav_payload_estimation.factory import filter_from_parameters

    print("== the filter's step (predict + update): with the wind states against the paper's 8 ==")
    base = load_suite_parameters(PARAMS).estimator
    steps = 50 if quick else 2000
    rng = np.random.default_rng(0)
    for runs in (1, 64):
        figures = {}
        for name, noise in (('8 states', 0.0), ('wind states', 0.01)):
            values = dict(base, wind_force_noise_n2_s=noise)
            y = np.array([0.0, 1.0, 0.0, 0.0]) + 0.01 * rng.standard_normal((steps, runs, 4))
            flt = filter_from_parameters(values, y[0])
            command = np.tile(equilibrium_input(flt.params), (runs, 1))
            t0 = time.perf_counter()
            for k in range(steps):
                flt.predict(command)
                flt.update(y[k])
            figures[name] = (time.perf_counter() - t0) / steps
        plain = figures['8 states']
        print(f'  {runs:3d} run(s): ' + ', '.join(f'{name} {1e6 * value:.1f} us/step ({value / plain:.2f}x)'
                                                for name, value in figures.items()))


def trajectory_fit_cost(quick: bool) -> None:
    """What a trajectory costs the controller's worker thread against its number of points: the fit,
    the table (flat map) and the checks (ReferenceGenerator.set_trajectory), best of 5."""
    from uav_payload_control.reference import MoveLimits, ReferenceGenerator
    from uav_payload_core.model import Params
    from uav_payload_core.scenarios import lemniscate

    print('== a trajectory: fit + table + checks against its points (the lemniscate of the issue, 23 s) ==')
    params = Params(1.0, 0.3, 0.8, 0.02)
    for spacing in ((0.2,) if quick else (2.0, 1.0, 0.2, 0.1, 0.023, 0.02, 0.01, 0.0023)):
        times, points = lemniscate(2.0, 1.0, 10.0, 2, (0.0, 1.0), 3.0, spacing_s=spacing)
        best = math.inf
        for _ in range(1 if quick else 5):
            g = ReferenceGenerator(params, 'physical', 0.01, MoveLimits(1.0, 1.0, 12.0), target='payload')
            g.start((0.0, 1.8), 0)
            t0 = time.perf_counter()
            g.set_trajectory(times, points, 0)
            best = min(best, time.perf_counter() - t0)
        print(f'  {len(times):6d} points ({spacing:g} s apart): {1e3 * best:6.1f} ms')


if __name__ == '__main__':
    main()
