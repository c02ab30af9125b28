"""The town's lanes memoise `local_coordinates`: every answer, first or repeated, is the
one highway-env's own lane class computes for the position as it is now, bit for bit."""

from __future__ import annotations

import copy
import pickle

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, StraightLane

from hprl.agents.town.lanes import CACHE_SIZE, TownCircularLane, TownStraightLane
from hprl.agents.town.map import build_town

TOWN = build_town()


def _lanes() -> list[AbstractLane]:
    return [lane for ends in TOWN.network.graph.values() for lanes in ends.values()
            for lane in lanes]


def _stock(lane: AbstractLane, position: np.ndarray) -> tuple[float, float]:
    base = StraightLane if isinstance(lane, StraightLane) else CircularLane
    return base.local_coordinates(lane, position)  # type: ignore[no-any-return]


def _bits(coords: tuple[float, float]) -> bytes:
    return np.array(coords, dtype=np.float64).tobytes()


def test_every_town_lane_memoises_highway_envs_coordinates() -> None:
    lanes = _lanes()
    assert {type(lane) for lane in lanes} == {TownStraightLane, TownCircularLane}
    rng = np.random.default_rng(0)
    for lane in lanes:
        points = [np.asarray(lane.position(s, lat), dtype=np.float64)
                  for s, lat in zip(rng.uniform(-10, lane.length + 10, 50),
                                    rng.uniform(-6, 6, 50), strict=True)]
        points += [point + np.array([0.0, 1.0]) for point in points]  # same x, another y
        points += [np.array([0.0, -0.0]), np.array([-0.0, 0.0])]  # signed zeros differ
        for point in points + points:  # the second pass is answered from the memo
            assert _bits(lane.local_coordinates(point)) == _bits(_stock(lane, point))


def test_a_position_moved_in_place_is_looked_up_afresh() -> None:
    """Vehicles move by `position += v * dt`: the memo goes by the position's value."""
    lane = _lanes()[0]
    position = np.asarray(lane.position(3.0, 0.5), dtype=np.float64)
    before = lane.local_coordinates(position)
    position += np.array([2.0, -1.0])
    assert _bits(lane.local_coordinates(position)) == _bits(_stock(lane, position))
    assert _bits(lane.local_coordinates(position)) != _bits(before)


def test_the_memo_stays_bounded_and_other_inputs_pass_through() -> None:
    lane = _lanes()[1]
    for k in range(CACHE_SIZE + 10):
        lane.local_coordinates(np.array([float(k), 1.0]))
    assert len(lane.__dict__["_memo"]) <= CACHE_SIZE
    for point in ([1.0, 2.0], (1.0, 2.0), np.array([1, 2]), np.array([1.0, 2.0], np.float32)):
        assert _bits(lane.local_coordinates(point)) == _bits(_stock(lane, np.asarray(point)))


def test_pickles_and_copies_leave_the_memo_behind() -> None:
    lane = _lanes()[2]
    point = np.asarray(lane.position(4.0, 0.3), dtype=np.float64)
    lane.local_coordinates(point)
    for clone in (pickle.loads(pickle.dumps(lane)), copy.deepcopy(lane)):
        assert "_memo" not in vars(clone)
        assert _bits(clone.local_coordinates(point)) == _bits(_stock(lane, point))
