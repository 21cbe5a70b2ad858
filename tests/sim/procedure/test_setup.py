"""The set-ups a process keeps: at most a few of each, the least recently used dropped."""

from __future__ import annotations

from sim.procedure import setup
from sim.procedure.setup import Kept


def test_kept_values_are_bounded_and_the_least_recently_used_goes_first():
    kept: Kept[int] = Kept(2)
    computed = []

    def value(key):
        def compute():
            computed.append(key)
            return key * 10

        return compute

    assert kept.get("a", value(1)) == 10 and kept.get("b", value(2)) == 20
    assert kept.get("a", value(99)) == 10  # kept: not computed again
    kept.get("c", value(3))  # past the bound: "b", the least recently used, goes
    assert len(kept) == 2
    assert kept.get("a", value(99)) == 10
    assert kept.get("b", value(4)) == 40
    assert computed == [1, 2, 3, 4]  # "b" computed again after it was dropped


def test_the_process_keeps_a_bounded_number_of_set_ups():
    assert setup._CALIBRATIONS.maxsize == setup._REGISTRATIONS.maxsize == setup.KEPT
