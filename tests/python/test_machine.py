"""The measure of the machine's interruptions that the reproduce report gives beside its update times."""

import numpy as np
import pytest
from mpic.report.machine import describe, interruptions


def test_interruptions_are_the_gaps_over_the_threshold():
    gaps = interruptions(0.05, threshold_us=3.0)
    assert gaps.ndim == 1 and np.all(gaps > 3.0)


def test_describe_gives_rate_lengths_and_share():
    d = describe(np.array([10.0, 20.0, 30.0, 40.0]), seconds=2.0)
    assert d["per_second"] == 2.0 and d["median_us"] == 25.0
    assert d["p90_us"] == pytest.approx(37.0)
    assert d["share_percent"] == pytest.approx(100e-6 / 2.0 * 100.0)  # 100 µs of 2 s
    assert describe(np.array([])) == {"per_second": 0.0, "median_us": 0.0, "p90_us": 0.0, "share_percent": 0.0}
