"""Which pairs `Road.step`'s collision pass must test, found with numpy for the whole frame.

highway-env tests every vehicle against every later vehicle and every object
(`RoadObject.handle_collisions`): a bounding-circle check, then, for pairs it passes, a
separating-axis test of the two rectangles, ~130 µs of Python each (cars side by side on
neighbouring lanes pass the circle check every frame). Both tests are side-effect free
when they find no contact, so a pair may be skipped where it provably finds none: here
both are run on all pairs at once with SLACK m to spare, against the rounding of
highway-env's own arithmetic, and only the rest is handed to `handle_collisions`, in the
road's order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

#: m a pair must be apart beyond highway-env's thresholds to be skipped (its positions
#: are ~1e3 m at most, so its rounding is ~1e-13 m)
SLACK = 1e-6


def _axes(heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(along, across) unit vectors of each heading, shape (n, 2)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c, s], axis=1), np.stack([-s, c], axis=1)


def collision_pairs(vehicles: Sequence[Vehicle], objects: Sequence[RoadObject], dt: float
                    ) -> list[tuple[Vehicle, RoadObject]]:
    """(vehicle, other) for every later vehicle and every object, in `Road.step`'s order,
    except pairs that highway-env's circle check (`_is_colliding`: centres farther than
    half the two diagonals plus the vehicle's travel in `dt`) or its separating-axis test
    (on one of the four rectangle axes the two are apart by more than their relative
    travel) would find apart by more than SLACK."""
    n = len(vehicles)
    items: list[RoadObject] = [*vehicles, *objects]
    if n == 0 or len(items) < 2:
        return []
    pos = np.array([o.position for o in items], dtype=float)
    heading = np.array([o.heading for o in items], dtype=float)
    speed = np.array([o.speed for o in items], dtype=float)
    diagonal = np.array([o.diagonal for o in items], dtype=float)
    half = np.array([(o.LENGTH / 2, o.WIDTH / 2) for o in items], dtype=float)
    later = np.arange(len(items))[None, :] > np.arange(n)[:, None]
    dx, dy = pos[None, :, 0] - pos[:n, None, 0], pos[None, :, 1] - pos[:n, None, 1]
    reach = (diagonal[:n, None] + diagonal[None, :]) / 2 + speed[:n, None] * dt + SLACK
    # squared, against the square of a reach that is not negative (no square root)
    i, j = np.nonzero(later & (reach >= 0) & (dx * dx + dy * dy <= reach * reach))
    if len(i) == 0:
        return []
    along, across = _axes(heading)
    centre = pos[j] - pos[i]
    travel = (speed[i, None] * along[i] - speed[j, None] * along[j]) * dt
    apart = np.zeros(len(i), dtype=bool)
    for axis in (along[i], across[i], along[j], across[j]):
        extent = (half[i, 0] * np.abs(np.sum(along[i] * axis, axis=1))
                  + half[i, 1] * np.abs(np.sum(across[i] * axis, axis=1))
                  + half[j, 0] * np.abs(np.sum(along[j] * axis, axis=1))
                  + half[j, 1] * np.abs(np.sum(across[j] * axis, axis=1)))
        apart |= (np.abs(np.sum(centre * axis, axis=1)) - extent
                  - np.abs(np.sum(travel * axis, axis=1))) > SLACK
    return [(vehicles[a], items[b]) for a, b in zip(i[~apart].tolist(), j[~apart].tolist(),
                                                    strict=True)]
