"""The latency histogram against numpy's percentiles."""

import math

import numpy as np

from uav_payload_core.latency import LatencyHistogram


def test_percentiles_agree_with_numpy_to_a_bin():
    rng = np.random.default_rng(5)
    samples = rng.gamma(4.0, 0.5, 20000)
    h = LatencyHistogram(bin_ms=0.05, max_ms=100.0)
    for v in samples:
        h.add(float(v))
    for q in (1, 50, 90, 99, 99.9):
        assert abs(h.percentile(q) - np.percentile(samples, q)) <= 0.05 + 1e-9
    assert h.count == len(samples) and h.max_ms == samples.max()


def test_outliers_negatives_and_nonfinite_values():
    h = LatencyHistogram(bin_ms=1.0, max_ms=10.0)
    assert math.isnan(h.percentile(50))
    for v in (0.5, 2.5, 250.0, -0.2, math.nan, math.inf):
        h.add(v)
    assert h.count == 4 and h.negative == 1 and h.max_ms == 250.0
    assert h.percentile(100) == 250.0  # the last bin holds what is beyond max_ms; max is exact
    assert h.percentile(25) == 1.0
    h.reset()
    assert h.count == 0 and math.isnan(h.percentile(99))
