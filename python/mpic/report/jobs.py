"""The report's sections run their simulations in worker processes: one helper for all of them."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def pooled(fn: Callable[[Any], Any], jobs: list, stage: str, label: Callable[[Any], str],
           workers: int | None = None, progress=None) -> Iterator[Any]:
    """fn of each job in `workers` processes (default: every core), the results in the jobs' order; after each,
    progress(stage, label(result), done, len(jobs)) when a progress callback is given."""
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        for i, result in enumerate(pool.map(fn, jobs)):
            if progress is not None:
                progress(stage, label(result), i + 1, len(jobs))
            yield result
