"""The bounded memo behind the per-process caches (parameter sets, track models, the
kernel's track layouts)."""

import pytest

from railseat._memo import remember


def test_a_value_is_made_once_per_key_and_the_cache_is_bounded():
    made = []

    def make(k):
        made.append(k)
        return [k]

    cache = {}
    first = remember(cache, "a", lambda: make("a"), kept=2)
    assert remember(cache, "a", lambda: make("a"), kept=2) is first
    remember(cache, "b", lambda: make("b"), kept=2)
    assert made == ["a", "b"] and len(cache) == 2
    remember(cache, "c", lambda: make("c"), kept=2)  # full: emptied, then "c" kept
    assert list(cache) == ["c"]
    remember(cache, "a", lambda: make("a"), kept=2)  # "a" was dropped: made again
    assert made == ["a", "b", "c", "a"]


def test_what_fails_is_not_kept():
    cache = {}

    def fail():
        raise ValueError("bad input")

    with pytest.raises(ValueError, match="bad input"):
        remember(cache, "k", fail, kept=4)
    assert cache == {}
    assert remember(cache, "k", lambda: 1, kept=4) == 1
