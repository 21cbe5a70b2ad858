"""One list of methods and one adapter from a method's name to its recoverer."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from models.catalogue import load_part
from navigation.recovery import METHODS as NAVIGATION_METHODS
from navigation.recovery import PairRecoverer, Recoverer
from sim.cases import make_cases
from sim.procedure.methods import METHODS, ORACLE, case_imaging, recoverer_for

SIM = Path(__file__).resolve().parents[3] / "sim"
NAIL = load_part("nails", "t2_femoral_11")


def test_the_methods_are_navigations_and_the_oracle():
    assert (*NAVIGATION_METHODS, ORACLE) == METHODS


def test_an_unknown_method_and_an_oracle_without_twin_are_refused():
    with pytest.raises(ValueError, match="unknown recovery method 'guess'"):
        recoverer_for("guess", NAIL)
    with pytest.raises(ValueError, match="needs the twin"):
        recoverer_for(ORACLE, NAIL)


def test_a_case_is_recovered_with_its_own_K_and_a_blur():
    case = make_cases(1, seed=2)[0]
    recoverer = recoverer_for("model", NAIL)
    assert isinstance(recoverer, Recoverer) and not isinstance(recoverer, PairRecoverer)
    result = recoverer.recover(case.image, case_imaging(case.K, 1.0))
    assert result.method == "model" and (result.ok or result.reason)
    assert isinstance(recoverer_for("model", NAIL, shots=2), PairRecoverer)


def test_no_other_sim_module_builds_a_navigation_recoverer():
    names = "make_recoverer|ModelRecoverer|FrontoparallelRecoverer|ToolcurveRecoverer"
    calls = re.compile(rf"\b({names})\(")
    found = [
        str(path.relative_to(SIM))
        for path in SIM.rglob("*.py")
        if path.name != "methods.py" and calls.search(path.read_text())
    ]
    assert found == []
