"""Input coercion and checks shared by the numerical core (python-control style)."""

from __future__ import annotations

import math

import numpy as np


def as_vector(name: str, value, length: int) -> np.ndarray:
    """Coerce value to a finite float vector of the given length, or raise ValueError naming it."""
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value  # the control loop's case: no copy, no conversion
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            msg = f'{name} must be a numeric vector of length {length}, got {value!r}'
            raise ValueError(msg) from None
    if arr.shape != (length,):
        msg = f'{name} must have shape ({length},), got {arr.shape}'
        raise ValueError(msg)
    # a non-finite entry makes the sum non-finite; the sum is a third of isfinite().all() in the
    # control loop, and only its rare overflow of finite values needs the full test
    total = float(arr.sum())
    if not math.isfinite(total) and not np.isfinite(arr).all():
        msg = f'{name} must be finite, got {arr.tolist()}'
        raise ValueError(msg)
    return arr


def as_matrix(name: str, value, shape: tuple[int, int]) -> np.ndarray:
    """Coerce value to a finite float matrix of the given shape, or raise ValueError naming it."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        msg = f'{name} must be a numeric {shape[0]}x{shape[1]} matrix'
        raise ValueError(msg) from None
    if arr.shape != shape:
        msg = f'{name} must have shape {shape}, got {arr.shape}'
        raise ValueError(msg)
    if not np.isfinite(arr).all():
        msg = f'{name} must be finite'
        raise ValueError(msg)
    return arr


def as_square(name: str, value) -> np.ndarray:
    """Coerce value to a finite square float matrix."""
    arr = np.atleast_2d(np.asarray(value, dtype=float))
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        msg = f'{name} must be a square matrix, got shape {arr.shape}'
        raise ValueError(msg)
    return as_matrix(name, arr, arr.shape)


def positive_scalar(name: str, value) -> float:
    """A finite float > 0, or ValueError naming it."""
    return _bounded_scalar(name, value, allow_zero=False)


def nonnegative_scalar(name: str, value) -> float:
    """A finite float >= 0, or ValueError naming it."""
    return _bounded_scalar(name, value, allow_zero=True)


def _bounded_scalar(name: str, value, *, allow_zero: bool) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        msg = f'{name} must be a number, got {value!r}'
        raise ValueError(msg) from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        msg = f"{name} must be finite and {'>=' if allow_zero else '>'} 0, got {v}"
        raise ValueError(msg)
    return v


def symmetric_psd(name: str, value, n: int, *, definite: bool) -> np.ndarray:
    """An n x n symmetric positive (semi)definite matrix, or ValueError naming it."""
    arr = as_matrix(name, value, (n, n))
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12):
        msg = f'{name} must be symmetric'
        raise ValueError(msg)
    eig_min = float(np.linalg.eigvalsh(arr).min())
    scale = max(1.0, float(np.abs(arr).max()))
    if (definite and eig_min <= 0.0) or (not definite and eig_min < -1e-12 * scale):
        kind = 'definite' if definite else 'semidefinite'
        msg = f'{name} must be positive {kind} (smallest eigenvalue {eig_min:.3g})'
        raise ValueError(msg)
    return 0.5 * (arr + arr.T)
