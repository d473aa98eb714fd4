import pytest

from tests.planning.planning_lab import case_4_1, case_4_1_replanned, case_4_2


@pytest.fixture
def world_4_1():
    return case_4_1()


@pytest.fixture
def world_4_1_replanned():
    return case_4_1_replanned()


@pytest.fixture
def world_4_2():
    return case_4_2()
