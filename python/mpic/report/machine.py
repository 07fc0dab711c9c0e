"""How much of the machine's time is not the process': the interruptions a real-time figure on it includes."""

from __future__ import annotations

import time

import numpy as np


def interruptions(seconds: float = 1.0, threshold_us: float = 3.0) -> np.ndarray:
    """Gaps over threshold_us [µs] in a loop that only reads the clock for `seconds`: the machine's interruptions
    (a shared VM's, its host's, the kernel's), each a stretch no code of the process ran in."""
    clock, threshold = time.perf_counter_ns, int(threshold_us * 1000)
    end = clock() + int(seconds * 1e9)
    gaps, last = [], clock()
    while last < end:
        now = clock()
        if now - last > threshold:
            gaps.append(now - last)
        last = now
    return np.array(gaps, dtype=float) / 1000.0


def describe(gaps: np.ndarray, seconds: float = 1.0) -> dict:
    """Rate [1/s], median and p90 length [µs] and share of the time [%] of the gaps `interruptions` measured."""
    if gaps.size == 0:
        return {"per_second": 0.0, "median_us": 0.0, "p90_us": 0.0, "share_percent": 0.0}
    return {"per_second": gaps.size / seconds, "median_us": float(np.median(gaps)),
            "p90_us": float(np.percentile(gaps, 90)), "share_percent": float(gaps.sum() / (seconds * 1e4))}
