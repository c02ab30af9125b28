"""The paper's reward terms (eqs 3–5) as functions of a manoeuvre's features (the option
envs in `town/option_envs/` pay them).

The paper names C1, C2, C3, β and r_sub_goal without values; the values are ours. r_c = −C1
is paid on a collision and also on leaving the road (ours: in CARLA the kerb is a collision;
without it the turn agents learn to end episodes by driving off). β is the paper's (−1 below
the target speed, +1 above, i.e. −|Δv|). The paper's unit weights are kept; distances and
speed errors are divided by a fixed scale (ours) so that no term dwarfs the others and
per-step rewards stay within a few units. The following-gap term r_lon saturates just above
the spec's SAFE_GAP_LON and is negative below it, so ordinary driving is not rewarded for
gaps the shield treats as unsafe.
"""

from __future__ import annotations

from functools import cache
from importlib.resources import files

from hprl.ltl.spec import load_spec

C1 = 100.0  # collision / leaving-the-road penalty (ours): outweighs any per-step terms
C2 = 1.0  # per-step "not yet in the desired lane" penalty (ours)
C3 = 2.0  # weight of still steering once in the desired lane (ours)
R_SUB_GOAL = 50.0  # sub-goal bonus (ours)
D_NEAR = 20.0  # m, nearest-object distance beyond which r_n saturates (ours)
#: m, above SAFE_GAP_LON where r_lon saturates (ours)
GAP_MARGIN = 5.0


@cache
def spec_const(name: str) -> float:
    """A const of the shipped spec (specs/driving.ltl): one source for the safety gaps."""
    spec = load_spec(str(files("hprl.specs").joinpath("driving.ltl")))
    return float(spec.consts[name].value)


def safe_gap(gap: float) -> float:
    """r_lon: 0 at SAFE_GAP_LON, −1 at GAP_MARGIN below it or closer, +1 from
    GAP_MARGIN above it."""
    return max(-1.0, min((gap - spec_const("SAFE_GAP_LON")) / GAP_MARGIN, 1.0))


def straight_terms(lat: float, speed: float, gap: float, dx_t: float, start_distance: float,
                   failed: bool, success: bool, v_target: float) -> dict[str, float]:
    """Eq 3: collision, lane keeping, speed tracking (β = −1 below `v_target`, +1 above),
    following gap, progress to the way-point, sub-goal."""
    beta = -1.0 if speed <= v_target else 1.0
    return {
        "r_c": -C1 if failed else 0.0,
        "r_l": -abs(lat),
        "r_v": beta * (v_target - speed) / v_target,
        "r_lon": safe_gap(gap),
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
