"""The arithmetic the core's equations are written in, for one run (floats, the math module) or for R
runs side by side (arrays (R,), numpy): a formula written once over SCALAR or ARRAY serves both, the
single run at float speed (the 100 Hz nodes) and the batch at numpy speed, as the model passes sin and
cos (model.py)."""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np


class Ops(NamedTuple):
    """Element-wise operations: minimum, maximum, where(condition, a, b), hypot, sin, cos, abs, and
    any (is any element true)."""

    minimum: Callable[[Any, Any], Any]
    maximum: Callable[[Any, Any], Any]
    where: Callable[[Any, Any, Any], Any]
    hypot: Callable[[Any, Any], Any]
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    abs: Callable[[Any], Any]
    any: Callable[[Any], bool]


def _pick(condition, a, b):
    return a if condition else b


SCALAR = Ops(min, max, _pick, math.hypot, math.sin, math.cos, abs, bool)
ARRAY = Ops(np.minimum, np.maximum, np.where, np.hypot, np.sin, np.cos, np.abs, np.any)
