"""A bounded memo for what a process prepares once per key (parameter sets, track models,
the kernel's track layouts): the runs of a study share them.

Written out rather than :func:`functools.lru_cache` because the keys are built from
arguments that are not hashable themselves (a parameter set's JSON text, a model's
identity), and because a test may give a cache a fresh dict of its own."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TypeVar

T = TypeVar("T")


def remember(cache: dict, key: Hashable, make: Callable[[], T], kept: int) -> T:
    """``cache[key]``, made by ``make()`` the first time it is asked for.

    The cache is emptied before it would hold more than ``kept`` entries (a study uses a
    few keys over and over; a rarer key is simply made again). What ``make`` raises is
    raised and nothing is kept."""
    try:
        return cache[key]
    except KeyError:
        pass
    value = make()
    if len(cache) >= kept:
        cache.clear()
    cache[key] = value
    return value
