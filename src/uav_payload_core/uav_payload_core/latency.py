"""A latency histogram cheap enough to fill at 100 Hz from a node's callback (an index and an add)
and to read percentiles from once a second (a scan of the bins). Bins of bin_ms up to max_ms; later
values count in the last bin and in the exact maximum."""

from __future__ import annotations

import bisect
import itertools
import math

from .checks import positive_scalar


class LatencyHistogram:
    """Latencies in ms. count, max_ms: exact; percentile(): to within one bin (bin_ms)."""

    def __init__(self, bin_ms: float = 0.05, max_ms: float = 100.0) -> None:
        self.bin_ms = positive_scalar('bin_ms', bin_ms)
        self.bins = [0] * (int(math.ceil(positive_scalar('max_ms', max_ms) / bin_ms)) + 1)
        self.count = 0
        self.max_ms = 0.0
        self.negative = 0  # clocks of two hosts disagree: counted, not binned

    def add(self, ms: float) -> None:
        """One latency (ms); non-finite values are ignored."""
        if not math.isfinite(ms):
            return
        if ms < 0.0:
            self.negative += 1
            ms = 0.0
        self.bins[min(int(ms / self.bin_ms), len(self.bins) - 1)] += 1
        self.count += 1
        if ms > self.max_ms:
            self.max_ms = ms

    def percentile(self, q: float) -> float:
        """The q-th percentile (0-100) in ms, the upper edge of its bin; nan when empty."""
        if self.count == 0:
            return math.nan
        rank = q / 100.0 * self.count
        cumulative = list(itertools.accumulate(self.bins))  # C loops: tens of us, not a step's worth
        k = bisect.bisect_left(cumulative, max(rank, 1e-12))
        if k >= len(self.bins) - 1:
            return self.max_ms  # the overflow bin
        return min((k + 1) * self.bin_ms, self.max_ms)

    def reset(self) -> None:
        """Empty it (for a window)."""
        self.bins = [0] * len(self.bins)
        self.count = 0
        self.max_ms = 0.0
        self.negative = 0
