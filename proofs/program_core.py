"""The program P's decision core: when it triggers a manoeuvre and when it holds the ego.

The program (`hprl.agents.program`) asks these functions, and only these, whether to
trigger a junction manoeuvre or a lane change; it runs this file as it was proved
(`hprl.agents.program.core.load_core` refuses it without a passing certificate). The
proof is over the spec's generated contracts (`generated/driving_contracts.py`): the
observation is the spec's, the monitor state is the shield's, and "admissible" is the
spec's own `obliged_<p>` for every property, so a change to the spec or its contracts
breaks the proof rather than the claim.

Proved for every observation, monitor state and proposed control:
- a junction manoeuvre is triggered only at the stop line, with the ego's light not red,
  no rival at the junction going first, and the agent's control admissible (no
  obligation of a property the run can still keep constrains it);
- held at the line, the ego stays held while its light is red or a rival goes first (it
  stays stopped at red until green);
- once triggered, the manoeuvre is not taken back;
- a lane change is triggered only when the route plans it or the lead has blocked for
  T_EPS policy steps, with the target lane's clearance C_eps, and admissible.
"""

from nagini_contracts.contracts import Ensures, Implies, Pure, Requires, Result

from generated.driving_contracts import (
    Control,
    Observation,
    State,
    atom_0,
    atom_3,
    atom_6,
    atom_10,
    obliged_junction_priority,
    obliged_lane_clearance,
    obliged_lat_distance,
    obliged_lon_distance,
    obliged_red_light,
    winning_junction_priority,
    winning_lane_clearance,
    winning_lat_distance,
    winning_lon_distance,
    winning_red_light,
)

#: The ego's mode at a junction (the four-way intersection of Section 4.1, Fig. 1b).
APPROACH = 0  # driving towards the stop line (drive_straight)
WAIT = 1  # held at the stop line by the program (the emergency stop)
CROSS = 2  # the junction's manoeuvre triggered: a turn or straight through

#: Policy steps (5 Hz) a lead must block the ego before the program changes lanes around
#: it (t_eps of Section 4.1; ours: 2 s).
T_EPS = 10


@Pure
def in_range(st: State) -> bool:
    """Every monitor state is one of its automaton's three states."""
    return (0 <= st.red_light and st.red_light < 3
            and 0 <= st.lon_distance and st.lon_distance < 3
            and 0 <= st.lat_distance and st.lat_distance < 3
            and 0 <= st.junction_priority and st.junction_priority < 3
            and 0 <= st.lane_clearance and st.lane_clearance < 3)


@Pure
def admissible(st: State, o: Observation, c: Control) -> bool:
    """Sending `c` now keeps every property whose monitor is still in its winning region
    there: no obligation of the spec constrains `c`, so the shield would pass it
    unchanged. A property already lost (an unshielded run that violated it) constrains
    nothing: no control can win it back, and the program must still drive."""
    Requires(in_range(st))
    return ((not winning_red_light(st.red_light)
             or obliged_red_light(st.red_light, o, c))
            and (not winning_lon_distance(st.lon_distance)
                 or obliged_lon_distance(st.lon_distance, o, c))
            and (not winning_lat_distance(st.lat_distance)
                 or obliged_lat_distance(st.lat_distance, o, c))
            and (not winning_junction_priority(st.junction_priority)
                 or obliged_junction_priority(st.junction_priority, o, c))
            and (not winning_lane_clearance(st.lane_clearance)
                 or obliged_lane_clearance(st.lane_clearance, o, c)))


@Pure
def junction_clear(o: Observation) -> bool:
    """The ego's light is not red and no rival at its junction goes first (J_ev with
    priority_other > priority_ego is property 4's hold). A yellow at the line is a go:
    drive_straight hands the ego back for a yellow it can still stop for, before the
    line."""
    return not atom_6(o) and not (atom_3(o) and atom_10(o))


def junction_step(mode: int, at_line: bool, st: State, o: Observation, c: Control) -> int:
    """The next junction mode: at the line the program triggers the manoeuvre when the
    junction is clear and the agent's control `c` admissible, else it holds the ego."""
    Requires(mode == APPROACH or mode == WAIT or mode == CROSS)
    Requires(in_range(st))
    Ensures(Result() == APPROACH or Result() == WAIT or Result() == CROSS)
    Ensures(Implies(mode == CROSS, Result() == CROSS))
    Ensures(Implies(Result() == CROSS and mode != CROSS,
                    at_line and not atom_6(o) and not (atom_3(o) and atom_10(o))
                    and admissible(st, o, c)))
    Ensures(Implies(mode == WAIT and not junction_clear(o), Result() == WAIT))
    Ensures(Implies(mode == WAIT and atom_6(o), Result() == WAIT))
    Ensures(Implies(mode == APPROACH and not at_line, Result() == APPROACH))
    if mode == CROSS or not at_line:
        return mode
    if junction_clear(o) and admissible(st, o, c):
        return CROSS
    return WAIT


def holds(mode: int) -> bool:
    """Whether the program sends the emergency stop instead of the agent's control."""
    Requires(mode == APPROACH or mode == WAIT or mode == CROSS)
    Ensures(Result() == (mode == WAIT))
    return mode == WAIT


def may_change_lane(planned: bool, blocked: int, st: State, o: Observation,
                    c: Control) -> bool:
    """Trigger a lane change: planned by the route, or around a lead that has blocked
    the ego for T_EPS steps; only with the target lane's clearance (`o.target_gap`, C_eps)
    and the agent's control admissible."""
    Requires(blocked >= 0)
    Requires(in_range(st))
    Ensures(Implies(Result(), planned or blocked >= T_EPS))
    Ensures(Implies(Result(), atom_0(o)))
    Ensures(Implies(Result(), admissible(st, o, c)))
    return (planned or blocked >= T_EPS) and atom_0(o) and admissible(st, o, c)
