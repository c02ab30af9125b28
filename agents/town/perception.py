"""The spec's signals (specs/driving.ltl) for the ego on a town road.

Same conventions as `hprl.agents.perception` (bumper gaps capped at CAP = 200 m, lanes read
in the ego lane's frame), with the town's rules: lanes come from route tracking, `light` is
the ego's own approach light until it crosses the stop line, `dist_lead` looks ahead along
the route, and junction priority is `priority.junction_signals` once the ego is near its
junction (`near_junction`).
"""

from __future__ import annotations

from highway_env.road.road import LaneIndex
from highway_env.vehicle.objects import RoadObject

from hprl.agents.control import MAX_BRAKE_DECEL
from hprl.agents.perception import CAP, Signals, moving_away, returning, side_neighbour, target_gap
from hprl.agents.town.passing import on_lane, oncoming_clearance
from hprl.agents.town.priority import junction_signals, own_light
from hprl.agents.town.tracking import lanes_after
from hprl.agents.town.world import TownEgo, TownRoad, merges_first


def lanes_ahead(ego: TownEgo) -> list[LaneIndex]:
    """The ego's lane, then the route's lanes on the following road segments."""
    return [ego.lane_index, *lanes_after(ego.route_plan, ego.leg)]


def facing(road: TownRoad, ego: TownEgo) -> tuple[LaneIndex, ...]:
    """The oncoming lanes whose vehicles are in the ego's way: all of them on the
    passing lane, and where the ego's body reaches into the oncoming lane
    (`in_oncoming_lane`)."""
    if ego.lane_index in road.town.passing:
        return road.town.oncoming[road.town.passing[ego.lane_index]]
    return road.town.oncoming[ego.lane_index] if in_oncoming_lane(road, ego) else ()


def clearance(road: TownRoad, ego: TownEgo, lane: LaneIndex, after: float = 0.0) -> float:
    """`target_gap` of a lane change into `lane`, `after` s from now with the ego at rest
    meanwhile: its free length around the ego, or on a passing lane the length the
    oncoming traffic leaves free for the whole pass (`passing.oncoming_clearance`)."""
    if lane in road.town.passing:
        return oncoming_clearance(road, ego, lane, after)
    return target_gap(ego, road.network.get_lane(lane),
                      [v for v in road.vehicles if v is not ego], after)


def in_oncoming_lane(road: TownRoad, ego: TownEgo) -> bool:
    """Whether the ego's body reaches into the oncoming lane beside its own (passing on the
    two-way segment): its left side is past the centre line."""
    if ego.lane_index not in road.town.oncoming:
        return False
    lane = road.network.get_lane(ego.lane_index)
    lat = float(lane.local_coordinates(ego.position)[1])  # + is to the right
    return bool(lat - ego.WIDTH / 2 < -float(lane.width) / 2)


def route_lead(road: TownRoad, ego: TownEgo) -> tuple[float, float]:
    """(bumper gap [m], speed [m/s]) of the nearest vehicle or obstacle ahead along the
    route (stop lines excluded), (CAP, 0) if none within CAP: vehicles count on the lane
    they track, obstacles where they lie (at rest). In a taper a vehicle on the other
    lane that goes before the ego there (`merges_first`, the zipper) counts too, ahead
    of the ego or not, but only from where the lanes meet (`Merge.conflict_s`): the ego
    stops short of the merge for it; one that waits for the ego is no lead. Passing on
    the two-way segment (`facing`), oncoming vehicles ahead count too: they are in the
    lane the ego's body is in."""
    nearest, offset = (CAP, 0.0), 0.0
    s_ego = road.network.get_lane(ego.lane_index).local_coordinates(ego.position)[0]
    for index in lanes_ahead(ego):
        lane = road.network.get_lane(index)
        merge = road.town.merges.get(index)  # the other lane of a taper
        present = on_lane(road, index, ego)
        # (vehicle or obstacle, least gap it is read at, None: counted only when ahead)
        ahead: list[tuple[RoadObject, float | None]] = [(other, None) for other in present]
        if index == ego.lane_index and (lanes := facing(road, ego)):
            ahead += [(v, None) for v in road.vehicles if v.lane_index in lanes]
        if merge is not None:  # in the ego's way from where the lanes meet on
            meet = float(offset + merge.conflict_s - s_ego - ego.LENGTH / 2)
            ahead += [(v, meet) for v in road.vehicles
                      if v.lane_index == merge.partner and merges_first(road, v, ego)]
        for other, least in ahead:
            s = offset + lane.local_coordinates(other.position)[0]
            gap = float(s - s_ego - (ego.LENGTH + other.LENGTH) / 2)
            if least is not None:
                gap = max(gap, least)
            elif s <= s_ego:
                continue
            if gap < nearest[0]:
                nearest = gap, float(other.speed)
        offset += float(lane.length)
        if offset - s_ego > CAP:
            break
    return nearest


def route_lead_gap(road: TownRoad, ego: TownEgo) -> float:
    """Bumper gap to the nearest vehicle or obstacle ahead along the route (`route_lead`)."""
    return route_lead(road, ego)[0]


#: m inside the arrival zone a hold at the junction must end (ours)
ARRIVAL_MARGIN = 2.0
#: s between two policy decisions (5 Hz): a hold starts at most this late
POLICY_STEP = 0.2


def near_junction(ego: TownEgo) -> bool:
    """Whether the ego is where junction priority binds it (`in_junction`, property 4):
    in the box, or on its approach close enough that a hold begun now (a policy step
    late, at the emergency stop's deceleration) stops it inside the arrival zone
    (`RouteFollowing.ARRIVAL`, less ARRIVAL_MARGIN) and short of the line. Farther out a
    rival's priority does not hold it: held short of the arrival zone, the ego would
    never arrive, and every later arrival would go first."""
    to_line = ego.to_stop_line()  # inf on a connector, negative past the line
    if to_line == float("inf"):
        return ego.lane_index in ego.road.town.by_connector
    speed = float(ego.speed)
    reach = speed**2 / (2 * MAX_BRAKE_DECEL) + speed * POLICY_STEP
    return bool(to_line <= ego.ARRIVAL - ARRIVAL_MARGIN + reach)


class TownPerception:
    """Reads the ego's signals from a town road, one dict per call."""

    def __init__(self, road: TownRoad, ego: TownEgo) -> None:
        self.road, self.ego = road, ego

    def __call__(self, target_lane: LaneIndex | None = None, after: float = 0.0) -> Signals:
        """`target_lane`: the lane of the lane change in progress (None when none is);
        `after`: s ahead `target_gap` is read for (`clearance`), the rest is read now."""
        road, ego = self.road, self.ego
        others = [v for v in road.vehicles if v is not ego]
        lane = road.network.get_lane(ego.lane_index)
        neighbour = side_neighbour(ego, lane, others)
        lane_change = target_lane is not None
        in_junction, priority_ego, priority_other = (
            junction_signals(road, ego) if near_junction(ego) else (False, 0, 0))
        return {
            "light": own_light(road, ego),
            "speed": float(ego.speed),
            "dist_lead": route_lead_gap(road, ego),
            "lat_gap": CAP if neighbour is None else neighbour[0],
            "lane_change": lane_change,
            "lane_change_away": returning(float(lane.local_coordinates(ego.position)[1]),
                                          neighbour) if target_lane is None else moving_away(
                road.town.side(ego.lane_index, target_lane), neighbour),
            "in_junction": in_junction,
            "priority_ego": priority_ego,
            "priority_other": priority_other,
            "target_gap": (CAP if target_lane is None
                           else clearance(road, ego, target_lane, after)),
            "throttle": float(ego.control.throttle),
            "brake": float(ego.control.brake),
            "steer": float(ego.control.steer),
        }
