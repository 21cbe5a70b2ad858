"""One list of methods and one adapter from a method's name to its recoverer."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from models.catalogue import load_part
from navigation.guidance import METHODS as NAVIGATION_METHODS
from sim.cases import make_cases
from sim.procedure.methods import METHODS, ORACLE, as_shot, recoverer_for

SIM = Path(__file__).resolve().parents[3] / "sim"
NAIL = load_part("nails", "t2_femoral_11")


def test_the_methods_are_navigations_and_the_oracle():
    assert (*NAVIGATION_METHODS, ORACLE) == METHODS


def test_an_unknown_method_and_an_oracle_without_twin_are_refused():
    with pytest.raises(ValueError, match="unknown recovery method 'guess'"):
        recoverer_for("guess", make_cases(1)[0].K, NAIL)
    with pytest.raises(ValueError, match="needs the twin"):
        recoverer_for(ORACLE, make_cases(1)[0].K, NAIL)


def test_a_case_is_recovered_from_its_own_K():
    case = make_cases(1, seed=2)[0]
    result = recoverer_for("model", case.K, NAIL)(as_shot(case.image))
    assert result.method == "model" and (result.ok or result.reason)


def test_no_other_sim_module_calls_the_recovery_functions():
    names = "recover_model|recover_frontoparallel|recover_toolcurve|make_recoverer"
    calls = re.compile(rf"\b({names})\(")
    found = [
        str(path.relative_to(SIM))
        for path in SIM.rglob("*.py")
        if path.name != "methods.py" and calls.search(path.read_text())
    ]
    assert found == []
