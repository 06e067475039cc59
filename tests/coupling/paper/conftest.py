"""Fixtures of the tests of coupling.paper."""

import dataclasses

import pytest

from coupling.design import preset
from coupling.paper.scenarios import Scenarios


@pytest.fixture(scope="module")
def scen():
    """The paper's scenarios of the physical and paper presets, without FEM (fast): the physical
    column uses the paper's FEM fit (linear_fit) as its membrane law."""
    phys = preset("physical")
    phys = dataclasses.replace(phys, system=dataclasses.replace(phys.system, membrane_law="linear_fit"))
    return Scenarios(phys, preset("paper"), None)
