"""The campaign file: what a robustness campaign flies, validated with one-line errors naming the key.

    params_file: uav_payload.yaml   # the base parameters (relative to this file; default: the project's)
    scenarios_file: scenarios.yaml  # default: the project's
    scenarios: [2]                  # scenario numbers, or inline definitions as in scenarios.yaml
    samples: 1000
    seed: 7
    sampler: sobol                  # random, sobol or lhs (scipy.stats.qmc)
    batch_size: 200                 # runs one task flies side by side (fewer: more per-step overhead a run)
    variants:                       # name -> controller parameters, and optionally inputs, samples, sensor_suite,
                                    # link, estimator (a mapping of estimator parameters), compensate_delay,
                                    # model_motors (the filter models each run's motors), design_motors
                                    # (the law's design model and the filter both do)
      hinf: {controller_type: hinf}
      hinf compensated: {controller_type: hinf, compensate_delay: true}  # delay_compensation_s: each run's mean delay
      hinf+integral: {controller_type: hinf, integral_action: true}
      nmpc: {controller_type: nmpc, samples: 20}   # the first 20 samples only
    uncertain:                      # quantity -> distribution: {uniform: [lo, hi]}, {normal: [mean, std]},
      payload_mass_ratio: {uniform: [0.5, 1.5]}   # {loguniform: [lo, hi]} or a number
      wind_y_n: {uniform: [0.0, 1.0]}
      command_delay_s: {grid: [0.0, 0.002, 0.004]}  # a sweep: each value as often
    success: {max_steady_error_m: 0.05, max_final_swing_rad: 0.05, max_final_saturated_fraction: 1.0}
    limits: {y_range_m: [-50, 50], z_range_m: [-50, 50], max_theta_rad: 1.5708, solver_failure_storm: 25}

Each sample is one seeded run of the offline closed loop per variant and scenario, so every variant
sees the same draws. The ratios scale the plant's value of the base file; the controller and the
filter keep the base file's model.
"""

from __future__ import annotations

import copy
import hashlib
import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from uav_payload_core.cable import LINKS
from uav_payload_core.config import DEFAULT_PARAMS_FILE, DEFAULT_SCENARIOS_FILE, ConfigError, SuiteParameters, \
    load_suite_parameters, load_yaml
from uav_payload_core.layout import INPUT_CONVENTIONS, PHI, THETA
from uav_payload_core.parameters import CONTROLLER_PARAMETERS, ESTIMATOR_PARAMETERS, SHARED_PARAMETERS, \
    SIM_PARAMETERS, ParameterError, spec_table
from uav_payload_core.scenarios import Scenario, load_scenarios, parse_scenario
from uav_payload_core.sensor_suites import SUITES

from .closed_loop import FailureLimits

SAMPLERS = ('random', 'sobol', 'lhs')
DISTRIBUTIONS = ('uniform', 'normal', 'loguniform', 'grid')


def _ratio(key):
    return lambda sim, base, value: sim.__setitem__(key, base[key] * value)


def _component(key, index):
    def apply(sim, base, value):
        sim[key] = list(sim[key])
        sim[key][index] = value
    return apply


def _scaled_vector(key):
    return lambda sim, base, value: sim.__setitem__(key, [value * v for v in base[key]])


def _both(key):
    return lambda sim, base, value: sim.__setitem__(key, [value, value])


#: quantity -> (what it sets on the plant's values (sim, the base's sim values, value), unit, meaning):
#: the named ones. Any other sim parameter is a quantity by its own name (a number), or by name[i] (a
#: component of a list): quantity() derives those from the parameter's spec.
#: initial_theta_rad and initial_phi_rad set the scenario's initial state instead.
QUANTITIES: dict[str, tuple[Any, str, str]] = {
    'payload_mass_ratio': (_ratio('m'), '', "plant payload mass over the model's"),
    'link_length_ratio': (_ratio('l'), '', "plant link length over the model's"),
    'uav_mass_ratio': (_ratio('M'), '', "plant UAV mass over the model's"),
    'inertia_ratio': (_ratio('J'), '', "plant roll inertia over the model's"),
    'wind_y_n': (_component('wind_force_n', 0), 'N', 'constant wind force on the UAV, y'),
    'wind_z_n': (_component('wind_force_n', 1), 'N', 'constant wind force on the UAV, z'),
    'gust_amplitude_y_n': (_component('gust_amplitude_n', 0), 'N', 'sinusoidal gust amplitude, y'),
    'gust_amplitude_z_n': (_component('gust_amplitude_n', 1), 'N', 'sinusoidal gust amplitude, z'),
    'gust_period_s': (lambda sim, base, v: sim.__setitem__('gust_period_s', v), 's', 'gust period'),
    'force_noise_std_n': (_both('force_noise_std_n'), 'N', 'white-noise force on the UAV, y and z'),
    'sensor_noise_ratio': (_scaled_vector('sensor_noise_std'), '', "sensor noise over the base file's"),
    'sensor_bias_y_m': (_component('sensor_bias', 0), 'm', 'bias of the measured y'),
    'sensor_bias_z_m': (_component('sensor_bias', 1), 'm', 'bias of the measured z'),
    'sensor_bias_theta_rad': (_component('sensor_bias', 2), 'rad', 'bias of the measured theta'),
    'sensor_bias_phi_rad': (_component('sensor_bias', 3), 'rad', 'bias of the measured phi'),
    'payload_drag_n_s2_m2': (lambda sim, base, v: sim.__setitem__('payload_drag_n_s2_m2', v), 'N s^2/m^2',
                             'quadratic drag on the payload'),
    'motor_time_constant_s': (lambda sim, base, v: sim.update(lift_time_constant_s=v, torque_time_constant_s=v), 's',
                              "the motors' lag, lift and torque alike"),
    'initial_theta_rad': (None, 'rad', 'initial payload swing'),
    'initial_phi_rad': (None, 'rad', 'initial roll'),
}
INITIAL_STATE_QUANTITIES = {'initial_theta_rad': THETA, 'initial_phi_rad': PHI}
TOP_KEYS = {'params_file', 'scenarios_file', 'scenarios', 'samples', 'seed', 'sampler', 'batch_size', 'variants',
            'uncertain', 'success', 'limits'}


class CampaignError(ValueError):
    """The campaign file is missing, malformed or has a bad value; the message names the key."""


@dataclass(frozen=True)
class SuccessBounds:
    """A run succeeds when it flies to the end, every setpoint settles (require_settled), and over the
    last second its mean distance to the setpoint (steady error, m), its largest swing (rad) and the
    share of its steps with an input at a limit stay within these (1: no bound on the saturation; a
    loop that has lost its margin limit-cycles on the limits, which the position hardly shows)."""

    max_steady_error_m: float = 0.05
    max_final_swing_rad: float = 0.05
    max_final_saturated_fraction: float = 1.0
    #: False: a run need not settle within the settling band (a margin study of laws without integral
    #: action, which end off the setpoint in a wind and so never settle by that definition)
    require_settled: bool = True

    def describe(self) -> str:
        text = ('every setpoint settles, ' if self.require_settled else '') + \
            (f'the steady error stays within {self.max_steady_error_m:g} m and the final swing within '
             f'{self.max_final_swing_rad:g} rad')
        if self.max_final_saturated_fraction < 1.0:
            text += f', and at most {self.max_final_saturated_fraction:.0%} of the last second saturates an input'
        return text


#: read-only sim parameters that are still a campaign quantity: a run sets them before it starts
PLANT_READ_ONLY = frozenset({'payload_mass_step_kg', 'payload_mass_step_time_s', 'lift_time_constant_s',
                             'torque_time_constant_s', 'lift_rate_limit_n_s', 'torque_rate_limit_nm_s',
                             'command_delay_s', 'command_delay_jitter_s'})


def quantity(name: str) -> tuple[Any, str, str] | None:
    """(apply, unit, meaning) of a named quantity or of a sim parameter's value (name) or component
    (name[i]); None if there is none of that name."""
    if name in QUANTITIES:
        return QUANTITIES[name]
    key, _, index = name.partition('[')
    spec = spec_table(SIM_PARAMETERS).get(key)
    if spec is None or spec.read_only and key not in PLANT_READ_ONLY:
        return None
    if not index and spec.kind == 'float':
        return (lambda sim, base, v: sim.__setitem__(key, v)), spec.unit, spec.description
    if index.endswith(']') and index[:-1].isdigit() and spec.kind == 'float_array' and int(index[:-1]) < spec.length:
        i = int(index[:-1])
        units = [u.strip() for u in spec.unit.split(',')]
        return _component(key, i), units[i] if len(units) == spec.length else spec.unit, f'{spec.description}, [{i}]'
    return None



def quantity_names() -> list[str]:
    """The named quantities, then the sim parameters that are quantities (lists as name[i])."""
    derived = []
    for spec in SIM_PARAMETERS:
        if spec.kind == 'float' and quantity(spec.name):
            derived.append(spec.name)
        elif spec.kind == 'float_array' and quantity(f'{spec.name}[0]'):
            derived.append(f'{spec.name}[i]')
    return [*QUANTITIES, *(n for n in derived if n not in QUANTITIES)]


@dataclass(frozen=True)
class Distribution:
    """kind: uniform, normal, loguniform, grid or constant; a, b: (lo, hi), (mean, std), (first, last) or
    (value, value); values: a grid's values, each drawn as often (a sweep)."""

    kind: str
    a: float
    b: float
    values: tuple[float, ...] = ()

    def describe(self) -> str:
        if self.kind == 'grid':
            return f'grid of {len(self.values)} values {self.a:g}-{self.b:g}'
        return f'{self.kind}({self.a:g}, {self.b:g})'

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The values at the quantiles u in (0, 1)."""
        if self.kind == 'constant':
            return np.full(len(u), self.a)
        if self.kind == 'grid':
            grid = np.array(self.values)
            return grid[np.minimum((u * len(grid)).astype(int), len(grid) - 1)]
        if self.kind == 'uniform':
            return self.a + (self.b - self.a) * u
        if self.kind == 'loguniform':
            return np.exp(math.log(self.a) + (math.log(self.b) - math.log(self.a)) * u)
        return scipy.stats.norm.ppf(np.clip(u, 1e-12, 1 - 1e-12), loc=self.a, scale=self.b)


@dataclass(frozen=True)
class Variant:
    """A law to compare: its controller parameters, its input convention and how many samples it flies."""

    name: str
    controller: dict[str, Any]
    inputs: str | None
    samples: int
    sensor_suite: str | None = None  # what the vehicle senses (None: the params file's)
    link: str | None = None  # the plant's payload link, rigid or cable (None: the params file's)
    estimator: dict[str, Any] = field(default_factory=dict)  # the filter's settings (a tuned law's weights)
    #: the law compensates each run's command delay: its delay_compensation_s is the run's mean delay,
    #: command_delay_s + command_delay_jitter_s / 2 (the delay is known, each command's jitter is not; a
    #: prediction over the shortest delay leaves the rest of the last step's command out, which a stiff
    #: roll loop feeds back as a difference of commands: the LQR failed at 2 ms of jitter on a 50 ms link)
    compensate_delay: bool = False
    #: the filter models each run's motors (its filter_*_time_constant_s are the run's *_time_constant_s)
    model_motors: bool = False
    #: the law's design model has each run's motors too (its design_*_time_constant_s are the run's), and
    #: the filter models them (model_motors)
    design_motors: bool = False


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file."""

    path: Path
    text: str
    base: SuiteParameters
    base_document: dict
    params_file: Path
    scenarios: tuple[Scenario, ...]
    samples: int
    seed: int
    sampler: str
    batch_size: int
    variants: tuple[Variant, ...]
    uncertain: dict[str, Distribution]
    success: SuccessBounds
    limits: FailureLimits

    @property
    def digest(self) -> str:
        """A fingerprint of the file: a results folder belongs to one campaign."""
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]

    def draws(self) -> np.ndarray:
        """(samples, quantities) values of every uncertain quantity, in the order of `uncertain`."""
        d = len(self.uncertain)
        if d == 0:
            return np.empty((self.samples, 0))
        if self.sampler == 'random':
            u = np.random.default_rng(self.seed).random((self.samples, d))
        elif self.sampler == 'sobol':
            with warnings.catch_warnings():  # balance needs a power of 2; any count is still a valid design
                warnings.simplefilter('ignore', UserWarning)
                u = scipy.stats.qmc.Sobol(d, scramble=True, seed=self.seed).random(self.samples)
        else:
            u = scipy.stats.qmc.LatinHypercube(d, seed=self.seed).random(self.samples)
        return np.column_stack([dist.ppf(u[:, k]) for k, dist in enumerate(self.uncertain.values())])

    def sample_seed(self, sample: int) -> int:
        """The sim's seed of a sample: independent of the other samples and of the variant."""
        return int(np.random.SeedSequence([self.seed, sample]).generate_state(1)[0] % (2**31 - 1))

    def run(self, variant: Variant, scenario: Scenario, sample: int, values: dict[str, float]) -> tuple[SuiteParameters, Scenario]:
        """The (suite, scenario) of one run; CampaignError if a drawn value does not fit its parameter."""
        inputs = variant.inputs or self.base.sim['inputs']
        sim = self.base.sim.as_dict()  # a fresh copy to set the draws in
        sim['seed'] = self.sample_seed(sample)
        x0 = list(scenario.initial_state)
        for name, value in values.items():
            apply, _, _ = quantity(name)
            if name in INITIAL_STATE_QUANTITIES:
                x0[INITIAL_STATE_QUANTITIES[name]] = float(value)
            else:
                apply(sim, self.base.sim, float(value))
        specs = spec_table(SIM_PARAMETERS) | spec_table(SHARED_PARAMETERS)
        for key in (key for key in sim if key in specs and sim[key] != self.base.sim[key]):
            try:
                sim[key] = specs[key].validate(sim[key])
            except ParameterError as exc:
                msg = f'{self.path}: sample {sample} ({values}) gives a bad plant: {exc}'
                raise CampaignError(msg) from None
        estimator = dict(self.base.estimator, **variant.estimator)
        controller = dict(self.base.controller, **variant.controller)
        for v in (sim, estimator, controller):
            v['inputs'] = inputs
            if variant.sensor_suite is not None:
                v['sensor_suite'] = variant.sensor_suite
        if variant.link is not None:
            sim['link'] = variant.link
        if variant.model_motors or variant.design_motors:
            estimator['filter_lift_time_constant_s'] = sim['lift_time_constant_s']
            estimator['filter_torque_time_constant_s'] = sim['torque_time_constant_s']
        if variant.design_motors:
            controller['design_lift_time_constant_s'] = sim['lift_time_constant_s']
            controller['design_torque_time_constant_s'] = sim['torque_time_constant_s']
        if variant.compensate_delay:
            controller['delay_compensation_s'] = _compensation(
                self.path, sample, sim['command_delay_s'] + 0.5 * sim['command_delay_jitter_s'])
        return SuiteParameters(sim, estimator, controller), replace(scenario, initial_state=tuple(x0))



def _compensation(path: Path, sample: int, delay_s: float) -> float:
    """The controller's delay_compensation_s for a run's command delay, validated by its spec."""
    try:
        return spec_table(CONTROLLER_PARAMETERS)['delay_compensation_s'].validate(float(delay_s))
    except ParameterError as exc:
        msg = f'{path}: sample {sample}: a command delay of {delay_s} s cannot be compensated: {exc}'
        raise CampaignError(msg) from None


def _flag(path: Path, where: str, settings: dict, key: str) -> bool:
    """A variant's true/false key, taken out of settings (False if absent)."""
    value = settings.pop(key, False)
    if not isinstance(value, bool):
        msg = f'{_where(path, where)}.{key} must be true or false, got {value!r}'
        raise CampaignError(msg)
    return value


def _where(path: Path, key: str) -> str:
    return f'{path}: {key}'


def _number(path, key, value, *, integer=False, low=None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or \
            (integer and int(value) != value):
        kind = 'a whole number' if integer else 'a finite number'
        msg = f'{_where(path, key)} must be {kind}, got {value!r}'
        raise CampaignError(msg)
    if low is not None and value < low:
        msg = f'{_where(path, key)} must be >= {low}, got {value!r}'
        raise CampaignError(msg)
    return int(value) if integer else float(value)


def _distribution(path, key, spec) -> Distribution:
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        value = _number(path, key, spec)
        return Distribution('constant', value, value)
    if not isinstance(spec, dict) or len(spec) != 1:
        msg = f'{_where(path, key)} must be a number or one of {{{", ".join(DISTRIBUTIONS)}: [a, b]}}'
        raise CampaignError(msg)
    (kind, args), = spec.items()
    if kind not in DISTRIBUTIONS:
        msg = f'{_where(path, key)}: unknown distribution {kind!r}; expected one of {", ".join(DISTRIBUTIONS)}'
        raise CampaignError(msg)
    if kind == 'grid':
        if not isinstance(args, list) or len(args) < 2:
            msg = f'{_where(path, key)}.grid must be a list of at least two numbers'
            raise CampaignError(msg)
        values = tuple(_number(path, f'{key}.grid', v) for v in args)
        if any(b <= a for a, b in zip(values, values[1:])):
            msg = f'{_where(path, key)}.grid must increase'
            raise CampaignError(msg)
        return Distribution('grid', values[0], values[-1], values)
    if not isinstance(args, list) or len(args) != 2:
        msg = f'{_where(path, key)}.{kind} must be a list of two numbers'
        raise CampaignError(msg)
    a, b = (_number(path, f'{key}.{kind}', v) for v in args)
    if kind in ('uniform', 'loguniform') and not a < b:
        msg = f'{_where(path, key)}.{kind} needs low < high, got [{a:g}, {b:g}]'
        raise CampaignError(msg)
    if kind == 'loguniform' and a <= 0.0:
        msg = f'{_where(path, key)}.loguniform needs low > 0, got {a:g}'
        raise CampaignError(msg)
    if kind == 'normal' and b <= 0.0:
        msg = f'{_where(path, key)}.normal needs a standard deviation > 0, got {b:g}'
        raise CampaignError(msg)
    return Distribution(kind, a, b)


def load_campaign(path: str | Path) -> Campaign:
    """The campaign of a file; CampaignError with a one-line message naming the key on any problem."""
    path = Path(path)
    try:
        doc = load_yaml(path)
        text = path.read_text()
    except ConfigError as exc:
        raise CampaignError(str(exc)) from None
    if not isinstance(doc, dict):
        msg = f'{path}: a campaign file is a mapping of {", ".join(sorted(TOP_KEYS))}'
        raise CampaignError(msg)
    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        msg = f'{path}: unknown key(s) {", ".join(unknown)}; expected {", ".join(sorted(TOP_KEYS))}'
        raise CampaignError(msg)
    here = path.resolve().parent
    params_file = here / doc['params_file'] if 'params_file' in doc else DEFAULT_PARAMS_FILE
    scenarios_file = here / doc['scenarios_file'] if 'scenarios_file' in doc else DEFAULT_SCENARIOS_FILE
    try:
        base_document = load_yaml(params_file)
        base = load_suite_parameters(params_file, document=base_document)
    except ConfigError as exc:
        msg = f'{_where(path, "params_file")}: {exc}'
        raise CampaignError(msg) from None
    scenarios = _scenarios(path, doc.get('scenarios'), scenarios_file)
    samples = _number(path, 'samples', doc.get('samples', 100), integer=True, low=1)
    seed = _number(path, 'seed', doc.get('seed', 1), integer=True, low=0)
    sampler = doc.get('sampler', 'random')
    if sampler not in SAMPLERS:
        msg = f'{_where(path, "sampler")} must be one of {", ".join(SAMPLERS)}, got {sampler!r}'
        raise CampaignError(msg)
    batch_size = _number(path, 'batch_size', doc.get('batch_size', 200), integer=True, low=1)
    variants = _variants(path, doc.get('variants'), samples)
    uncertain = _uncertain(path, doc.get('uncertain') or {})
    bounds, limits = _success_and_limits(path, doc.get('success') or {}, doc.get('limits') or {})
    campaign = Campaign(path, text, base, base_document, params_file, scenarios, samples, seed, sampler, batch_size,
                        variants, uncertain, bounds, limits)
    # every draw must make a valid plant: find out now, not in a worker
    draws = campaign.draws()
    names = list(uncertain)
    for sample in range(samples):
        campaign.run(variants[0], scenarios[0], sample, dict(zip(names, draws[sample])))
    return campaign


def _uncertain(path: Path, uncertain_doc) -> dict:
    """The file's `uncertain` section: quantity -> its distribution."""
    if not isinstance(uncertain_doc, dict):
        msg = f'{_where(path, "uncertain")} must map quantities to distributions'
        raise CampaignError(msg)
    uncertain = {}
    for name, spec in uncertain_doc.items():
        if quantity(name) is None:
            msg = (f'{_where(path, "uncertain")}: unknown quantity {name!r}; expected one of '
                   f'{", ".join(quantity_names())}')
            raise CampaignError(msg)
        uncertain[name] = _distribution(path, f'uncertain.{name}', spec)
    return uncertain


def _success_and_limits(path: Path, success, limits_doc) -> tuple[SuccessBounds, FailureLimits]:
    """The file's `success` and `limits` sections, checked."""
    for key, section, known in (('success', success, set(SuccessBounds.__dataclass_fields__)),
                                ('limits', limits_doc, {'y_range_m', 'z_range_m', 'max_theta_rad',
                                                        'solver_failure_storm'})):
        if not isinstance(section, dict) or set(section) - known:
            msg = f'{_where(path, key)} takes {", ".join(sorted(known))}'
            raise CampaignError(msg)
    limits = FailureLimits(
        y_range_m=_range(path, 'limits.y_range_m', limits_doc.get('y_range_m', FailureLimits.y_range_m)),
        z_range_m=_range(path, 'limits.z_range_m', limits_doc.get('z_range_m', FailureLimits.z_range_m)),
        max_theta_rad=_number(path, 'limits.max_theta_rad', limits_doc.get('max_theta_rad', math.pi / 2), low=0.0),
        solver_failure_storm=_number(path, 'limits.solver_failure_storm',
                                     limits_doc.get('solver_failure_storm', 25), integer=True, low=1))
    settled = success.get('require_settled', True)
    if not isinstance(settled, bool):
        msg = f'{_where(path, "success.require_settled")} must be true or false, got {settled!r}'
        raise CampaignError(msg)
    bounds = SuccessBounds(**{name: _number(path, f'success.{name}', success.get(name, default.default), low=0.0)
                              for name, default in SuccessBounds.__dataclass_fields__.items()
                              if name != 'require_settled'}, require_settled=settled)
    return bounds, limits


def _range(path, key, value) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        msg = f'{_where(path, key)} must be [low, high]'
        raise CampaignError(msg)
    lo, hi = (_number(path, key, v) for v in value)
    if not lo < hi:
        msg = f'{_where(path, key)} needs low < high'
        raise CampaignError(msg)
    return lo, hi


def _scenarios(path, entries, scenarios_file) -> tuple[Scenario, ...]:
    if entries is None:
        entries = [1]
    if not isinstance(entries, list) or not entries:
        msg = f'{_where(path, "scenarios")} must be a non-empty list of scenario numbers or definitions'
        raise CampaignError(msg)
    known = None
    out = []
    for index, entry in enumerate(entries):
        where = f'scenarios[{index}]'
        if isinstance(entry, dict):
            try:
                out.append(parse_scenario(entry, f'{path}: {where}'))
            except ConfigError as exc:
                raise CampaignError(str(exc)) from None
            continue
        if known is None:
            try:
                known = load_scenarios(scenarios_file)
            except ConfigError as exc:
                msg = f'{_where(path, "scenarios_file")}: {exc}'
                raise CampaignError(msg) from None
        if isinstance(entry, bool) or not isinstance(entry, int) or entry not in known:
            msg = f'{_where(path, where)}: no scenario {entry!r} in {scenarios_file}; have {sorted(known)}'
            raise CampaignError(msg)
        out.append(known[entry])
    numbers = [s.number for s in out]
    if len(set(numbers)) != len(numbers):
        msg = f'{_where(path, "scenarios")}: scenario numbers must be distinct, got {numbers}'
        raise CampaignError(msg)
    return tuple(out)


def _node_settings(path, where: str, doc, specs: dict, node: str) -> dict[str, Any]:
    """A variant's settings of one node (its controller's, or the `estimator:` mapping), validated
    against that node's parameters."""
    if not isinstance(doc, dict):
        msg = f'{_where(path, where)} must map {node} parameters to values'
        raise CampaignError(msg)
    out = {}
    for key, value in doc.items():
        if key not in specs:
            msg = f'{_where(path, where)}: unknown {node} parameter {key!r}'
            raise CampaignError(msg)
        try:
            out[key] = specs[key].validate(value)
        except ParameterError as exc:
            msg = f'{_where(path, where)}: {exc}'
            raise CampaignError(msg) from None
    return out


def _choice(path, key: str, value, choices) -> Any:
    """value if it is None or one of choices; CampaignError naming the key otherwise."""
    if value is not None and value not in choices:
        msg = f'{_where(path, key)} must be one of {", ".join(choices)}, got {value!r}'
        raise CampaignError(msg)
    return value


def _variants(path, doc, samples) -> tuple[Variant, ...]:
    if not isinstance(doc, dict) or not doc:
        msg = f'{_where(path, "variants")} must map names to controller parameters, e.g. hinf: {{controller_type: hinf}}'
        raise CampaignError(msg)
    out = []
    for name, settings in doc.items():
        where = f'variants.{name}'
        settings = dict(settings or {})
        inputs = _choice(path, f'{where}.inputs', settings.pop('inputs', None), INPUT_CONVENTIONS)
        count = _number(path, f'{where}.samples', settings.pop('samples', samples), integer=True, low=1)
        sensors = _choice(path, f'{where}.sensor_suite', settings.pop('sensor_suite', None), tuple(SUITES))
        link = _choice(path, f'{where}.link', settings.pop('link', None), LINKS)
        compensate, motors, design = (_flag(path, where, settings, key)
                                      for key in ('compensate_delay', 'model_motors', 'design_motors'))
        if compensate and 'delay_compensation_s' in settings:
            msg = (f'{_where(path, where)}: compensate_delay sets delay_compensation_s to each run\'s command delay; '
                   'give one or the other')
            raise CampaignError(msg)
        estimator = _node_settings(path, f'{where}.estimator', settings.pop('estimator', None) or {},
                                   spec_table(ESTIMATOR_PARAMETERS), 'estimator')
        if (motors or design) and {'filter_lift_time_constant_s', 'filter_torque_time_constant_s'} & set(estimator):
            msg = (f"{_where(path, where)}: {'design_motors' if design else 'model_motors'} sets the filter's motors "
                   "to each run's; give one or the other")
            raise CampaignError(msg)
        controller = _node_settings(path, where, settings, spec_table(CONTROLLER_PARAMETERS), 'controller')
        if design and {'design_lift_time_constant_s', 'design_torque_time_constant_s'} & set(controller):
            msg = f"{_where(path, where)}: design_motors sets the law's design motors to each run's; give one or the other"
            raise CampaignError(msg)
        out.append(Variant(str(name), controller, inputs, min(count, samples), sensors, link, estimator, compensate,
                           motors, design))
    return tuple(out)
