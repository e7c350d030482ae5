"""What disturbs the simulated plant: each disturbance is a term that reads its sim parameters and adds
the loads it causes over a step (model.Loads). A term is written once over the core's element-wise
operations (ops.py), so the same code serves one run on floats (the sim node) and R runs as (R,)
columns (a campaign batch).

A new disturbance is a term class here, its entry in TERMS, and its parameters in SIM_PARAMETERS;
the sim node, the offline runner, the params file's validation and the campaign take it from there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from uav_payload_core.model import NO_LOADS, Loads
from uav_payload_core.ops import ARRAY, SCALAR, Ops
from uav_payload_core.parameters import SIM_PARAMETERS, validate_all

# Loads' fields, as the accumulator's indices
UAV_Y, UAV_Z, PAYLOAD_Y, PAYLOAD_Z, PAYLOAD_DRAG = range(len(Loads._fields))


def _acting(values: dict[str, Any], key: str) -> tuple[float, float] | None:
    """The (y, z) pair of a sim parameter if either is non-zero, else None (the term is off)."""
    y, z = values[key]
    return (y, z) if y or z else None


@dataclass(frozen=True)
class Wind:
    """A constant force on the UAV, world frame (N): sim parameter wind_force_n."""

    y_n: Any = 0.0
    z_n: Any = 0.0
    draws: ClassVar[int] = 0

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> Wind | None:
        pair = _acting(values, 'wind_force_n')
        return None if pair is None else cls(*pair)

    def add(self, acc: list, t: float, noise, ops: Ops) -> None:
        acc[UAV_Y] += self.y_n
        acc[UAV_Z] += self.z_n


@dataclass(frozen=True)
class Gust:
    """A sinusoidal force on the UAV, amplitude (N) times sin(2 pi t / period_s): gust_amplitude_n,
    gust_period_s."""

    amplitude_y_n: Any = 0.0
    amplitude_z_n: Any = 0.0
    period_s: Any = 4.0
    draws: ClassVar[int] = 0

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> Gust | None:
        pair = _acting(values, 'gust_amplitude_n')
        return None if pair is None else cls(*pair, values['gust_period_s'])

    def add(self, acc: list, t: float, noise, ops: Ops) -> None:
        phase = ops.sin(2.0 * math.pi * t / self.period_s)
        acc[UAV_Y] += self.amplitude_y_n * phase
        acc[UAV_Z] += self.amplitude_z_n * phase


@dataclass(frozen=True)
class ForceNoise:
    """A white-noise force on the UAV, drawn once a step (N): force_noise_std_n. Its two unit normal
    draws come after the sensors' from the run's generator."""

    std_y_n: Any = 0.0
    std_z_n: Any = 0.0
    draws: ClassVar[int] = 2

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> ForceNoise | None:
        y, z = values['force_noise_std_n']
        return cls(y, z) if y > 0.0 or z > 0.0 else None

    def add(self, acc: list, t: float, noise, ops: Ops) -> None:
        acc[UAV_Y] += self.std_y_n * noise[0]
        acc[UAV_Z] += self.std_z_n * noise[1]


@dataclass(frozen=True)
class PayloadDrag:
    """Quadratic air drag on the payload, F = -k |v| v in still air (k in N s^2/m^2): payload_drag_n_s2_m2."""

    k_n_s2_m2: Any = 0.0
    draws: ClassVar[int] = 0

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> PayloadDrag | None:
        k = values['payload_drag_n_s2_m2']
        return cls(k) if k > 0.0 else None

    def add(self, acc: list, t: float, noise, ops: Ops) -> None:
        acc[PAYLOAD_DRAG] += self.k_n_s2_m2


#: Every disturbance, in the order its loads are summed and its noise drawn.
TERMS = (Wind, Gust, ForceNoise, PayloadDrag)


@dataclass(frozen=True)
class Disturbance:
    """What disturbs one run: its active terms, in TERMS order (none: the paper's plant)."""

    terms: tuple = ()

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> Disturbance:
        """From validated sim parameter values."""
        return cls(tuple(term for term in (kind.from_parameters(values) for kind in TERMS) if term is not None))

    @classmethod
    def of(cls, **values: Any) -> Disturbance:
        """From sim parameters given by name (validated), the others at their defaults:
        Disturbance.of(wind_force_n=[0.5, 0.0])."""
        return cls.from_parameters(validate_all(SIM_PARAMETERS, values))

    @property
    def draws(self) -> int:
        """Unit normal draws a step, after the sensors'."""
        return sum(term.draws for term in self.terms)

    def loads(self, t: float, noise) -> Loads:
        """The loads over the step from t (s), of floats; noise: the step's draws (self.draws floats)."""
        if not self.terms:
            return NO_LOADS
        acc, start = [0.0] * len(Loads._fields), 0
        for term in self.terms:
            term.add(acc, t, noise[start:start + term.draws], SCALAR)
            start += term.draws
        return Loads(*acc)


def _draws_before(disturbance: Disturbance, kind: type) -> int:
    """Where a term kind's draws start in the run's row (after the terms before it; all of them if the
    run has none of that kind)."""
    count = 0
    for term in disturbance.terms:
        if isinstance(term, kind):
            break
        count += term.draws
    return count


class Disturbances:
    """The Disturbance of each of R runs, each term kind as one term of (R,) columns (0: the run has
    none), and the one definition of their loads."""

    def __init__(self, disturbances: list[Disturbance]) -> None:
        self.each = list(disturbances)
        self._columns = []  # (term of columns, (R,) start of its draws in each run's row)
        for kind in TERMS:
            present = [next((t for t in d.terms if isinstance(t, kind)), None) for d in self.each]
            if all(t is None for t in present):
                continue
            idle = kind()
            term = kind(*(np.array([getattr(t if t is not None else idle, f.name) for t in present], dtype=float)
                          for f in fields(kind)))
            start = np.array([_draws_before(d, kind) for d in self.each], dtype=int)
            self._columns.append((term, start))
        self.draws = np.array([d.draws for d in self.each], dtype=int)

    def loads(self, t: float, noise: np.ndarray) -> Loads:
        """The loads of every run over the step from t (s), of (R,) columns; noise (R, >= max draws): each
        run's draws of the step."""
        runs = len(self.each)
        acc = [np.zeros(runs) for _ in Loads._fields]
        rows = np.arange(runs)[:, None]
        for term, start in self._columns:
            # a run without the term reads any of its columns: its coefficients are 0
            columns = np.minimum(start[:, None] + np.arange(term.draws), noise.shape[1] - 1)
            draws = noise[rows, columns].T if term.draws else ()
            term.add(acc, t, draws, ARRAY)
        return Loads(*acc)

    def keep(self, index: np.ndarray) -> Disturbances:
        return Disturbances([self.each[i] for i in index])
