"""The robot index: published states and vectorised proximity queries."""

import math

from sim.bodies import RobotIndex


def index():
    ix = RobotIndex()
    ix.add("a", (0.0, 0.0, 0.0), 0.3)
    ix.add("b", (2.0, 0.0, math.pi / 2), 0.3, v=1.0)
    return ix


def test_touching_respects_radii_order_and_exclusion():
    ix = index()
    assert ix.touching(0.5, 0.0, 0.3) == "a"
    assert ix.touching(0.7, 0.0, 0.3) is None
    assert ix.touching(0.5, 0.0, 0.3, exclude="a") is None
    ix.moved(1, 0.2, 0.0, 0.0, 0.0)
    assert ix.touching(0.5, 0.0, 0.3) == "a"  # both overlap: the first registered wins


def test_any_near_and_discs_near_see_where_moving_robots_will_be():
    ix = index()
    assert not ix.any_near(2.0, 1.5, 0.5)
    assert ix.any_near(2.0, 1.5, 0.5, predict=1.0)
    discs = ix.discs_near(1.5, 0.8, 2.5, 1.2, predict=1.0)
    assert [d[3] for d in discs] == ["b", "b", "b"]
    assert discs[2][:2] == (2.0 + math.cos(math.pi / 2), 1.0)
    assert ix.discs_near(1.5, 0.8, 2.5, 1.2, predict=1.0, stationary_only=True) == []
    assert ix.all_discs(exclude="b") == [(0.0, 0.0, 0.3)]
