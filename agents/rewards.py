"""The paper's reward terms (eqs 3–5) as functions of a manoeuvre's features, shared by the
scene envs (`envs.py`) and the town's option envs (`town/manoeuvres.py`).

The paper names the constants without values; the values are ours. The only
choice left to the caller is the following-gap term r_lon: the scene envs saturate it at
D_SAFE = 20 m as shipped; the town saturates it just above the spec's SAFE_GAP_LON and makes
it negative below, so ordinary driving is not rewarded for gaps the shield treats as unsafe.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from importlib.resources import files

from hprl.ltl.spec import load_spec

C1 = 100.0  # collision / leaving-the-road penalty (ours): outweighs any per-step terms
C2 = 1.0  # per-step "not yet in the desired lane" penalty (ours)
C3 = 2.0  # weight of still steering once in the desired lane (ours)
R_SUB_GOAL = 50.0  # sub-goal bonus (ours)
V_TARGET = 10.0  # m/s, straight-driving target speed (ours; urban 36 km/h)
D_SAFE = 20.0  # m, lead gap beyond which the scene envs' r_lon saturates (ours)
D_NEAR = 20.0  # m, nearest-object distance beyond which r_n saturates (ours)


def saturating_gap(gap: float) -> float:
    """r_lon of the scene envs: min(gap, D_SAFE) / D_SAFE."""
    return min(gap, D_SAFE) / D_SAFE


#: m, above SAFE_GAP_LON where the town's r_lon saturates (ours)
GAP_MARGIN = 5.0


@cache
def spec_const(name: str) -> float:
    """A const of the shipped spec (specs/driving.ltl): one source for the safety gaps."""
    spec = load_spec(str(files("hprl.specs").joinpath("driving.ltl")))
    return float(spec.consts[name].value)


def safe_gap(gap: float) -> float:
    """r_lon of the town: 0 at SAFE_GAP_LON, −1 at GAP_MARGIN below it or closer, +1 from
    GAP_MARGIN above it."""
    return max(-1.0, min((gap - spec_const("SAFE_GAP_LON")) / GAP_MARGIN, 1.0))


def straight_terms(lat: float, speed: float, gap: float, dx_t: float, start_distance: float,
                   failed: bool, success: bool,
                   gap_term: Callable[[float], float] = saturating_gap,
                   v_target: float = V_TARGET) -> dict[str, float]:
    """Eq 3: collision, lane keeping, speed tracking (β = −1 below `v_target`, +1 above),
    following gap, progress to the way-point, sub-goal."""
    beta = -1.0 if speed <= v_target else 1.0
    return {
        "r_c": -C1 if failed else 0.0,
        "r_l": -abs(lat),
        "r_v": beta * (v_target - speed) / v_target,
        "r_lon": gap_term(gap),
        "r_t": -dx_t / start_distance,
        "r_sub_goal": R_SUB_GOAL if success else 0.0,
    }


def turn_terms(lat: float, dx_t: float, dx_n: float, d_angle: float, start_distance: float,
               failed: bool, success: bool) -> dict[str, float]:
    """Eq 4: collision, lane keeping, distance to the nearest object, heading, progress,
    sub-goal."""
    return {
        "r_c": -C1 if failed else 0.0,
        "r_l": -abs(lat),
        "r_n": min(dx_n, D_NEAR) / D_NEAR,
        "r_a": -abs(d_angle),
        "r_t": -dx_t / start_distance,
        "r_sub_goal": R_SUB_GOAL if success else 0.0,
    }


def lane_change_terms(in_lane: bool, steer: float, d_yaw: float, failed: bool,
                      success: bool) -> dict[str, float]:
    """Eq 5: collision, not yet in the target lane, steering once in it, yaw, sub-goal."""
    return {
        "r_c": -C1 if failed else 0.0,
        "r_ch": 0.0 if in_lane else -C2,
        "r_st": -C3 * abs(steer) if in_lane else 0.0,
        "r_yaw": -abs(d_yaw),
        "r_sub_goal": R_SUB_GOAL if success else 0.0,
    }
