"""The town's lanes: highway-env's straight and circular lanes with `local_coordinates`
memoised by position.

Every car asks its lane for its own (s, lateral) a dozen times a frame (IDM's gap, the
steering controller, the stop line, the route tracker, the leader search, priority), each
time ~5 µs of numpy on a 2-vector. The answer is a pure function of the position's bits
and the lane's fixed geometry, so it is kept per lane under those bits: a repeat is a
dict lookup and returns the very same values, bit for bit.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, StraightLane

#: entries a lane keeps before it forgets them all (a frame adds about one per car near
#: the lane, so a few hundred frames fit)
CACHE_SIZE = 4096
_FLOAT64 = np.dtype(np.float64)


class _MemoLane(AbstractLane):
    """`local_coordinates` of the lane class after it in the MRO, memoised for float64
    vectors (other inputs are passed through uncached)."""

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        if type(position) is not np.ndarray or position.dtype is not _FLOAT64 \
                or position.ndim != 1:
            return cast(tuple[float, float], super().local_coordinates(position))
        key = position.tobytes()
        memo: dict[bytes, tuple[float, float]] | None = self.__dict__.get("_memo")
        if memo is None:
            memo = self.__dict__["_memo"] = {}
        found = memo.get(key)
        if found is None:
            if len(memo) >= CACHE_SIZE:
                memo.clear()
            found = memo[key] = super().local_coordinates(position)
        return found

    def __getstate__(self) -> dict[str, Any]:
        """The lane without its memo: pickles and deep copies stay highway-env's size."""
        state = dict(self.__dict__)
        state.pop("_memo", None)
        return state


class TownStraightLane(_MemoLane, StraightLane):
    """`StraightLane` with memoised `local_coordinates`."""


class TownCircularLane(_MemoLane, CircularLane):
    """`CircularLane` with memoised `local_coordinates`."""
