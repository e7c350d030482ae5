"""Robust tuning: a law's weights searched over a campaign's distribution with Optuna.

    uav_payload_campaign tune CAMPAIGN.yaml --law VARIANT --trials N --out DIR [--samples S]
        [--held-out-seed SEED] [--workers N | --scheduler ADDRESS | --scheduler-file FILE]

VARIANT names one of the campaign's variants: its settings are the starting point, and the search
space of its controller_type (SEARCH_SPACES) is searched around them. Each trial is the campaign with
that variant alone, its samples the first S of the campaign's draws, flown on the Dask cluster into
DIR/trials/NNNN/ (a campaign results folder: `uav_payload_campaign report` reads it). The study is an
Optuna journal, DIR/study.log, which any process that sees the folder can share (several `tune`
commands on one folder fill one study). Ctrl-C, then the same command, resumes: finished trials are
kept, an interrupted one is flown again from its folder.

The objective (lower is better), lexicographic in effect: success first, then the swing, the steady
error and the torque chatter at rest, with the settling time bounded so that going slower is not the
answer (documented in docs/tuning.md):

    100 (1 - success rate) + p95 peak swing / 0.25 rad + p95 steady error / 0.05 m
        + median final torque std / 0.05 N m + 10 max(0, p95 settling / max_settling_s - 1)

(each term after the first capped at 50, so that a trial whose runs all fail ranks last, finitely)

At the end: DIR/best_params.yaml (the campaign's params file with the best trial's settings), and
the best and the starting settings flown on held-out samples, drawn with another seed
(DIR/held_out.json).
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from uav_payload_core.config import merge_node_overrides
from uav_payload_core.contract import CONTROLLER_NODE, ESTIMATOR_NODE
from uav_payload_core.layout import PHI, PHIDOT, THETA, THETADOT

from .campaign import run_campaign
from .campaign_spec import Campaign, CampaignError, Variant, load_campaign
from .campaign_table import read_table

STUDY_FILE = 'study.log'
STUDY_NAME = 'uav_payload_tuning'
TRIALS_DIR = 'trials'
BEST_PARAMS = 'best_params.yaml'
HELD_OUT = 'held_out.json'
#: trials in a row the campaign refuses before the study stops (the fault is then not the trials' values)
MAX_FAILED_IN_A_ROW = 5


@dataclass(frozen=True)
class Weight:
    """One searched setting, log-uniform in [low, high]; apply(controller, estimator, value) sets it."""

    name: str
    low: float
    high: float
    apply: Callable[[dict, dict, float], None]


def _q(*indices: int) -> Callable[[dict, dict, float], None]:
    def apply(controller: dict, estimator: dict, value: float) -> None:
        q = list(controller['Q_diag'])
        for i in indices:
            q[i] = value
        controller['Q_diag'] = q
    return apply


def _set(key: str, node: str = 'controller') -> Callable[[dict, dict, float], None]:
    """A setting of the controller's (or, node='estimator', of the filter's) put to the trial's value."""
    def apply(controller: dict, estimator: dict, value: float) -> None:
        (estimator if node == 'estimator' else controller)[key] = value
    return apply


def _integral(controller: dict, estimator: dict, value: float) -> None:
    controller['integral_weight_diag'] = [value, value]


def _process_noise(estimator_base: dict) -> Callable[[dict, dict, float], None]:
    def apply(controller: dict, estimator: dict, value: float) -> None:
        estimator['process_noise_diag'] = [value * v for v in estimator_base['process_noise_diag']]
    return apply


#: the swing's and the roll's states: the wind pushes the bodies along y and z, so the filter can trust
#: the model of these more than of the translation without following the wind more slowly
ROTATION_INDEX = (THETA, THETADOT, PHI, PHIDOT)
#: the filter's weights, factors on its process noise (1 in the variant's own settings)
NOISE_FACTORS = ('filter_process_noise_factor', 'filter_rotation_noise_factor')


def _rotation_noise(controller: dict, estimator: dict, value: float) -> None:
    """A factor on the swing's and the roll's process noise (after the factor on all of it)."""
    estimator['process_noise_diag'] = [v * value if i in ROTATION_INDEX else v
                                       for i, v in enumerate(estimator['process_noise_diag'])]


#: the filter's settings searched within a factor of their value where that is > 0 (0 is off)
FILTER_SETTINGS = ('wind_force_noise_n2_s',)


def search_space(kind: str, controller: dict, estimator: dict) -> list[Weight]:
    """The weights searched for a controller_type, each log-uniform within a factor of its value in the
    given settings (the variant's: the search is around the law as it is). hinf and lqr: the state
    weights of Q by pairs (position y and z, their rates, the swing, its rate, the roll, its rate) and r,
    within 30 times; for hinf rho, from its value to 20 times it (below, rho* fails the solve); with
    integral action its two weights (one value), within 10 times. The cascaded baselines: their loops'
    bandwidths and dampings within 3 times, the swing damper's gain within 5. Every law: the position
    error clamp within 10 times, when the law has one (it bounds a step's first acceleration, and so
    the swing, whatever the step's size); the filter's process noise, a factor 0.01-10 on
    process_noise_diag, and a second one, 0.01-10, on the swing's and the roll's part of it
    (ROTATION_INDEX); with a wind force in the filter's state, its noise within 30 times."""
    def around(name, value, factor, apply, low=None, high=None):
        value = float(value)
        return Weight(name, value / factor if low is None else low, value * factor if high is None else high, apply)

    every_law = [Weight(name, 0.01, 10.0, apply) for name, apply in zip(NOISE_FACTORS, (_process_noise(estimator),
                                                                                     _rotation_noise))]
    every_law += [around(key, estimator[key], 30.0, _set(key, node='estimator')) for key in FILTER_SETTINGS
                  if float(estimator.get(key, 0.0)) > 0.0]
    clamp = float(controller.get('position_error_clamp_m', 0.0))
    if clamp > 0.0:  # 0 is off: a law without the clamp keeps it off
        every_law.insert(0, around('position_error_clamp_m', clamp, 10.0, _set('position_error_clamp_m')))
    if kind in ('hinf', 'lqr'):
        q = controller['Q_diag']
        space = [around('q_position', q[0], 30.0, _q(0, 2)), around('q_velocity', q[1], 30.0, _q(1, 3)),
                 around('q_swing', q[4], 30.0, _q(4)), around('q_swing_rate', q[5], 30.0, _q(5)),
                 around('q_roll', q[6], 30.0, _q(6)), around('q_roll_rate', q[7], 30.0, _q(7)),
                 around('r', controller['r'], 30.0, _set('r'))]
        if kind == 'hinf':
            space.append(around('rho', controller['rho'], 20.0, _set('rho'), low=float(controller['rho'])))
        if controller.get('integral_action'):
            space.append(around('integral_weight', controller['integral_weight_diag'][0], 10.0, _integral))
        return space + every_law
    loops = {'geometric': ('position_bandwidth_rad_s', 'position_damping', 'link_bandwidth_rad_s', 'link_damping',
                           'attitude_bandwidth_rad_s'),
             'swing_damper': ('position_bandwidth_rad_s', 'position_damping', 'attitude_bandwidth_rad_s')}
    if kind in loops:
        space = [around(name, controller[name], 3.0, _set(name)) for name in loops[kind]]
        if kind == 'swing_damper':
            space.append(around('swing_damping_gain', max(controller['swing_damping_gain'], 0.05), 5.0,
                                _set('swing_damping_gain')))
        return space + every_law
    msg = f'no search space for controller_type {kind!r} (tunable: hinf, lqr, geometric, swing_damper)'
    raise CampaignError(msg)


@dataclass(frozen=True)
class Score:
    """A trial's figures and its objective (lower is better; the module docstring)."""

    objective: float
    success_rate: float
    p95_peak_swing_rad: float
    p95_steady_error_m: float
    median_final_torque_std_nm: float
    p95_settling_s: float


def score(rows: dict[str, list], max_settling_s: float) -> Score:
    """The objective of a trial's runs table (columns as lists)."""
    def p(name, q):
        values = np.array(rows[name], dtype=float)
        values = values[np.isfinite(values)]
        return float(np.percentile(values, q)) if len(values) else math.inf

    success = float(np.mean(rows['success']))
    settling = np.array(rows['settling_time_s'], dtype=float)
    # a run that never settles counts as three times the bound (its failure is in the success rate)
    p95_settling = float(np.percentile(np.where(np.isfinite(settling), settling, 3.0 * max_settling_s), 95))
    swing, steady, torque = p('peak_swing_rad', 95), p('steady_error_m', 95), p('final_torque_std_nm', 50)
    # each term capped at 50: a trial whose runs all fail (a rho below rho*, say) ranks last, finitely
    terms = (swing / 0.25, steady / 0.05, torque / 0.05, 10.0 * max(0.0, p95_settling / max_settling_s - 1.0))
    objective = 100.0 * (1.0 - success) + sum(min(term, 50.0) for term in terms)
    return Score(objective, success, swing, steady, torque, p95_settling)


def _variant_document(campaign: Campaign, name: str) -> dict:
    document = yaml.safe_load(campaign.text)
    variants = document.get('variants') or {}
    if name not in variants:
        msg = f"{campaign.path}: no variant {name!r} to tune; the variants are {', '.join(variants)}"
        raise CampaignError(msg)
    return dict(variants[name] or {})


def trial_campaign(campaign: Campaign, name: str, settings: dict, samples: int, seed: int, out: Path,
                   workers: int = 1) -> Campaign:
    """The campaign of one trial, written to out/trial_campaign.yaml: the variant `name` alone with these
    settings (its controller parameters, and `estimator:`), the first `samples` draws of `seed`, in tasks
    that give each of `workers` an equal share (the campaign's batch_size at most): trials run one after
    another, so a trial's runs in one task would leave the other workers idle."""
    document = yaml.safe_load(campaign.text)
    document.pop('scenarios_file', None)
    from uav_payload_core.scenarios import scenario_document

    document['params_file'] = str(campaign.params_file.resolve())
    document['scenarios'] = [scenario_document(sc) for sc in campaign.scenarios]
    document['samples'], document['seed'] = int(samples), int(seed)
    document['batch_size'] = max(1, min(campaign.batch_size, math.ceil(samples / max(1, workers))))
    document['variants'] = {name: settings}
    out.mkdir(parents=True, exist_ok=True)
    path = out / 'trial_campaign.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return load_campaign(path)


def _settings(base: dict, variant: Variant, campaign: Campaign, space: list[Weight], values: dict) -> dict:
    """The variant's settings with the trial's values of its weights applied."""
    controller = dict(campaign.base.controller, **variant.controller)
    estimator = dict(campaign.base.estimator, **variant.estimator)
    out_controller, out_estimator = {}, {}
    for weight in space:
        if weight.name in values:
            changed_c, changed_e = dict(controller), dict(estimator)
            weight.apply(changed_c, changed_e, float(values[weight.name]))
            out_controller.update({k: v for k, v in changed_c.items() if v != controller[k]})
            out_estimator.update({k: v for k, v in changed_e.items() if v != estimator[k]})
            controller, estimator = changed_c, changed_e
    settings = dict(base)
    settings.update(out_controller)
    if out_estimator or base.get('estimator'):
        settings['estimator'] = dict(base.get('estimator') or {}, **out_estimator)
    return settings


def tune(campaign_path: Path, name: str, trials: int, out: Path, client, *, samples: int | None = None,
         held_out_seed: int | None = None, max_settling_s: float = 6.4, progress=print) -> dict[str, Any]:
    """Run the study to `trials` finished trials (resuming DIR's), write the best params file and the
    held-out evaluation; returns the summary (also DIR/held_out.json)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    campaign = load_campaign(campaign_path)
    base = _variant_document(campaign, name)
    variant = next(v for v in campaign.variants if v.name == name)
    space = search_space(variant.controller.get('controller_type', campaign.base.controller['controller_type']),
                         dict(campaign.base.controller, **variant.controller),
                         dict(campaign.base.estimator, **variant.estimator))
    samples = samples or campaign.samples
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(out / STUDY_FILE)))
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, direction='minimize', load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=campaign.seed, n_startup_trials=5))
    if not study.trials:
        # the variant's own settings first: the study starts where the law is now
        probe_c = dict(campaign.base.controller, **variant.controller)
        probe_e = dict(campaign.base.estimator, **variant.estimator)
        study.enqueue_trial({w.name: min(max(_current(w, probe_c, probe_e), w.low), w.high) for w in space})

    def objective(trial) -> float:
        values = {w.name: trial.suggest_float(w.name, w.low, w.high, log=True) for w in space}
        settings = _settings(base, variant, campaign, space, values)
        folder = out / TRIALS_DIR / f'{trial.number:04d}'
        figures = _fly(campaign, name, settings, samples, campaign.seed, folder, client, max_settling_s)
        for key, value in figures.__dict__.items():
            trial.set_user_attr(key, value)
        trial.set_user_attr('settings', settings)
        progress(f'trial {trial.number}: objective {figures.objective:.3f} (success {100 * figures.success_rate:.1f} %, '
                 f'p95 swing {figures.p95_peak_swing_rad:.3f} rad, p95 steady {100 * figures.p95_steady_error_m:.2f} cm, '
                 f'torque std {figures.median_final_torque_std_nm:.3f} N m, p95 settling {figures.p95_settling_s:.1f} s)')
        return figures.objective

    finished = _optimize(study, objective, trials)
    best = study.best_trial
    best_settings = best.user_attrs['settings']
    _write_params(campaign, best_settings, out / BEST_PARAMS)
    summary: dict[str, Any] = {'law': name, 'trials': len(finished), 'best_trial': best.number,
                               'best_objective': best.value, 'best_settings': best_settings,
                               'tuning': {'seed': campaign.seed, 'samples': samples,
                                          **{k: best.user_attrs[k] for k in Score.__dataclass_fields__}}}
    seed = held_out_seed if held_out_seed is not None else campaign.seed + 1
    held = {}
    # the best trial's folder is named by its number: a resumed study with a new best flies it afresh
    for label, settings, folder in (('best', best_settings, f'held_out_best_{best.number:04d}'),
                                    ('start', base, 'held_out_start')):
        held[label] = _fly(campaign, name, settings, samples, seed, out / folder, client, max_settling_s).__dict__
    summary['held_out'] = {'seed': seed, 'samples': samples, **held}
    (out / HELD_OUT).write_text(json.dumps(summary, indent=2, default=float))
    return summary


def _optimize(study, objective, trials: int) -> list:
    """Trials one by one until `trials` have finished; the finished trials."""
    import optuna

    def complete():
        return [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]

    finished = complete()
    failed_in_a_row = 0
    while len(finished) < trials:
        # a trial left RUNNING by an interrupted command is abandoned (its folder resumes on the next ask)
        try:
            study.optimize(objective, n_trials=1)
            failed_in_a_row = 0
        except CampaignError as exc:  # a trial's values the campaign refuses: that trial fails, the study goes on
            failed_in_a_row += 1
            if failed_in_a_row >= MAX_FAILED_IN_A_ROW:
                # not the trials' values but the campaign itself (its params file, say): stop and say why
                msg = f'{failed_in_a_row} trials in a row failed; the last: {exc}'
                raise CampaignError(msg) from None
        finished = complete()
    return finished


def _current(weight: Weight, controller: dict, estimator: dict) -> float:
    """The value a weight has in the given settings (the study's first trial)."""
    if weight.name.startswith('q_'):
        probe = {'Q_diag': [float(i) for i in range(8)]}
        weight.apply(probe, {}, -1.0)
        index = probe['Q_diag'].index(-1.0)
        return float(controller['Q_diag'][index])
    if weight.name == 'integral_weight':
        return float(controller['integral_weight_diag'][0])
    if weight.name in NOISE_FACTORS:
        return 1.0
    if weight.name in FILTER_SETTINGS:
        return float(estimator[weight.name])
    return float(controller[weight.name])


def _fly(campaign: Campaign, name: str, settings: dict, samples: int, seed: int, folder: Path, client,
         max_settling_s: float) -> Score:
    trial = trial_campaign(campaign, name, settings, samples, seed, folder, _workers(client))
    run_campaign(trial, folder, client, progress_stream=io.StringIO())  # the trial's line is the progress
    table = read_table(folder)
    return score(table.to_pydict(), max_settling_s)


def _workers(client) -> int:
    """The worker threads of the Dask client's cluster (each flies one task at a time)."""
    return max(1, sum(client.nthreads().values()))


def _write_params(campaign: Campaign, settings: dict, path: Path) -> None:
    """The campaign's params file with the settings for the controller (and the estimator)."""
    settings = dict(settings)
    estimator = settings.pop('estimator', None) or {}
    for key in ('samples', 'inputs', 'sensor_suite', 'link'):
        settings.pop(key, None)
    overrides = {CONTROLLER_NODE: settings}
    if estimator:
        overrides[ESTIMATOR_NODE] = estimator
    document = merge_node_overrides(campaign.base_document, overrides)
    path.write_text(f'# {campaign.params_file} with the settings tuned by uav_payload_campaign tune\n'
                    + yaml.safe_dump(document, sort_keys=False))
