import pytest

from suspopt import load_problem
from suspopt.corners.hardpoints import flat_m
from suspopt.model.engine import engine_for


@pytest.fixture(scope="session")
def problem():
    return load_problem()


@pytest.fixture(scope="session")
def evaluated_car():
    """(problem, its evaluate result) of problems/thesis_vehicle.toml, the whole thesis car."""
    import suspopt

    car = load_problem("problems/thesis_vehicle.toml")
    return car, suspopt.evaluate(car)


@pytest.fixture(scope="session")
def engine(problem):
    return engine_for(problem)


@pytest.fixture(scope="session")
def graph(engine):
    return engine.graph


@pytest.fixture(scope="session")
def hp(problem):
    return flat_m(problem.hardpoints_mm)


def column(x):
    """A CasADi result as a flat float array."""
    from suspopt.core.maths import to_numpy

    return to_numpy(x).ravel()


@pytest.fixture(scope="session")
def col():
    return column
