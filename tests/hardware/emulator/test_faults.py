"""Fault SPEC parsing: every key, and a clear error for anything else."""

from __future__ import annotations

import pytest

from hardware.emulator import FaultSpec, FaultSpecError


def test_full_spec():
    text = "corrupt=0.01, drop=0.05,delay_ms=5,disconnect_after=100,stuck=j2,seed=3"
    spec = FaultSpec.parse(text)
    assert spec == FaultSpec(
        corrupt=0.01, drop=0.05, delay_ms=5.0, disconnect_after=100, stuck=frozenset({1}), seed=3
    )


def test_empty_spec_is_no_fault():
    assert FaultSpec.parse("") == FaultSpec()


def test_several_stuck_joints_by_short_or_full_name():
    assert FaultSpec.parse("stuck=j1+j4_arc").stuck == frozenset({0, 3})


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("bogus=1", "unknown fault key 'bogus'"),
        ("corrupt", "expected key=value"),
        ("drop=lots", "drop='lots': not a number"),
        ("corrupt=1.5", "corrupt=1.5"),
        ("disconnect_after=0", "disconnect_after=0"),
        ("delay_ms=-1", "delay_ms=-1"),
        ("stuck=j5", "stuck='j5': not a joint"),
        ("drop=0.1,drop=0.2", "given twice"),
    ],
)
def test_bad_specs_name_the_key(spec, match):
    with pytest.raises(FaultSpecError, match=match):
        FaultSpec.parse(spec)
