"""The library's one way to time a block of work: wall seconds, optionally summed by name."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def stopwatch(totals: dict[str, float] | None = None,
              name: str | None = None) -> Iterator[Callable[[], float]]:
    """Times the ``with`` block.

    Args:
        totals: a dict of seconds by name (a trainer's ``timings``, logged as ``time/*``):
            the block's wall time is added to ``totals[name]`` when it ends, also when it
            raises. None: nothing is summed.
        name: the entry of ``totals``.

    Yields:
        ``elapsed()``: the seconds since the block began (e.g. for a metric logged inside
        it).

    Examples:
        >>> timings = {}
        >>> with stopwatch(timings, "eval") as elapsed:
        ...     seconds = elapsed()
        >>> sorted(timings), seconds >= 0
        (['eval'], True)
    """
    start = time.perf_counter()

    def elapsed() -> float:
        return time.perf_counter() - start

    try:
        yield elapsed
    finally:
        if totals is not None:
            totals[name] = totals.get(name, 0.0) + elapsed()
