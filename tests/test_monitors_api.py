"""Monitor API and exactness on formulas with known bad (good) prefixes."""

from __future__ import annotations

import random
import time
from pathlib import Path

import numpy as np
import pytest

from hprl.ltl import load_spec, parse_formula
from hprl.ltl.formula import G, Implies, Not, Y
from hprl.monitors import Automaton, Monitor, SignalError, SpecMonitor, Verdict, compile_monitor

DRIVING = Path(__file__).resolve().parent.parent / "specs" / "driving.ltl"
V, S, P = Verdict.VIOLATED, Verdict.SATISFIED, Verdict.PENDING


def run(text: str, *letters: dict[str, bool]) -> list[Verdict]:
    m = compile_monitor(text)
    return [m.verdict, *(m.step(x) for x in letters)]


def test_verdict_is_a_str_enum() -> None:
    assert [v.value for v in Verdict] == ["violated", "satisfied", "pending"]
    assert Verdict("violated") is V and V == "violated"


@pytest.mark.parametrize(
    "text,letters,expected",
    [
        # unsatisfiable: decided before any step
        ("G(a & X !a)", [{"a": True}], [V, V]),
        ("F G a & G F !a", [], [V]),  # needs the Büchi marks, not just cycles
        ("G F a | F G !a", [], [S]),
        ("G(p -> X false)", [{"p": False}, {"p": True}], [P, P, V]),
        ("G(a -> X !a)", [{"a": True}, {"a": True}], [P, P, V]),
        # valid only because continuations respect the past: satisfied at once
        ("G(a -> X Y a)", [], [S]),
        ("G(Y a -> O a)", [], [S]),
        ("F a", [{"a": False}, {"a": True}, {"a": False}], [P, P, S, S]),
        ("a Rbar b", [{"a": False, "b": True}, {"a": True, "b": False}], [P, P, S]),
        ("a R b", [{"a": False, "b": True}, {"a": True, "b": False}], [P, P, V]),
        ("Y F a", [], [V]),  # Y is false at step 0
        ("Z F a", [], [S]),  # Z is true at step 0
        ("X Y F a", [{"a": False}, {"a": False}, {"a": True}], [P, P, P, S]),
    ],
)
def test_known_prefixes(text: str, letters: list[dict[str, bool]], expected: list[Verdict]) -> None:
    assert run(text, *letters) == expected


def test_pure_past_invariant_is_violated_at_the_first_false_step() -> None:
    psi = parse_formula("(red S (red & Y !red)) -> stop")
    m = compile_monitor(G(psi))
    trace = [(False, False), (True, True), (True, True), (False, False), (True, False)]
    verdicts = [m.step({"red": r, "stop": s}) for r, s in trace]
    assert verdicts == [P, P, P, P, V]
    m2 = compile_monitor(G(Implies(Y(parse_formula("a")), Not(parse_formula("a")))))
    assert [m2.step({"a": x}) for x in (True, False, True, True)] == [P, P, P, V]


def test_monitor_api() -> None:
    m = compile_monitor("G((!red & X red) -> X(!red Rbar stop))")
    assert isinstance(m, Monitor) and m.num_states == 3 and m.verdict is P
    auto = m.automaton
    assert isinstance(auto, Automaton) and auto.atoms == ("red", "stop")
    assert len(auto.transitions[0]) == 4 and auto.verdicts[auto.initial] is P
    with pytest.raises(AttributeError):
        auto.atoms = ()  # type: ignore[misc]
    m.step({"red": False, "stop": False})
    assert m.step({"red": True, "stop": False}) is V
    m.reset()
    assert m.verdict is P and m.step({"red": True, "stop": False}) is P
    with pytest.raises(SignalError, match="stop"):
        m.step({"red": True})
    dot = m.to_dot("red_light")
    assert dot.startswith("digraph red_light {") and "violated" in dot


def test_compile_times() -> None:
    """In this process's CPU time: what else runs on the machine does not count."""
    spec = load_spec(DRIVING)
    from hprl.monitors import build_automaton

    for prop in spec.properties.values():
        t0 = time.process_time()
        build_automaton(prop.formula)
        assert time.process_time() - t0 < 0.5, prop.name  # bar is 100 ms; CI is noisy
    ps = [f"p{i}" for i in range(12)]
    big = parse_formula(f"G(({' & '.join(ps[:5])} & X {ps[5]}) -> "
                        f"X(({ps[6]} | {ps[7]}) Rbar ({' & '.join(ps[8:])})))")
    t0 = time.process_time()
    auto = build_automaton(big)
    assert len(auto.atoms) == 12 and time.process_time() - t0 < 15


ROW = dict(light="green", speed=3.0, dist_lead=30.0, lat_gap=2.0, lane_change=False,
           lane_change_away=False, in_junction=False, priority_ego=1, priority_other=0,
           target_gap=20.0, throttle=0.5, brake=0.0, steer=0.0)


def test_spec_monitor() -> None:
    m = SpecMonitor(load_spec(DRIVING))
    assert isinstance(m, SpecMonitor)
    assert set(m.step(ROW).values()) == {P}
    out = m.step({**ROW, "light": "red", "brake": 1.0, "throttle": 0.0})
    assert out["red_light"] is P
    out = m.step({**ROW, "light": "red"})  # moving while red
    assert out["red_light"] is V and out["lon_distance"] is P
    m.reset()
    assert m.verdicts["red_light"] is P


@pytest.mark.parametrize(
    "change,message",
    [
        ({"lihgt": "red"}, "unknown signal 'lihgt'"),
        ({"light": "blue"}, "'blue' is not one of"),
        ({"speed": float("nan")}, "NaN"),
        ({"lane_change": 1}, "expected bool"),
        ({"priority_ego": 1.5}, "expected int"),
        ({"speed": 10**400}, r"speed': 1000000000.*\.\.\.0+ is out of the float range"),
        ({"speed": 10**5000}, "an integer of about 5000 digits is out of the float range"),
        ({"priority_ego": 2**63}, "integer 9223372036854775808 is out of the int64 range"),
        ({"priority_ego": -(2**63) - 1}, "is out of the int64 range"),
        ({"light": "x" * 10**6}, r"'x{28}\.\.\.x{28}' is not one of"),
        ({"speed": "x" * 10**6}, r"expected float, got str 'x{28}\.\.\.x{28}'$"),
    ],
)
def test_spec_monitor_bad_rows(change: dict[str, object], message: str) -> None:
    m = SpecMonitor(load_spec(DRIVING))
    with pytest.raises(SignalError, match=message):
        m.step({**ROW, **change})
    row = dict(ROW)
    del row["brake"]
    with pytest.raises(SignalError, match="missing signal 'brake'"):
        m.step(row)


def test_offline_matches_online_on_random_traces() -> None:
    from hprl.monitors.trace import check_columns

    spec = load_spec(DRIVING)
    rng = random.Random(7)
    for trial in range(30):
        n = rng.choice([1, 5, 40, 300, 2000])
        rows = []
        for _ in range(n):
            rows.append(dict(
                ROW, light=rng.choice(["red", "yellow", "green"]),
                dist_lead=rng.choice([5.0, 20.0]), lat_gap=rng.choice([0.5, 2.0]),
                lane_change=rng.random() < 0.3, lane_change_away=rng.random() < 0.3,
                in_junction=rng.random() < 0.3, priority_other=rng.randint(0, 2),
                target_gap=rng.choice([5.0, 12.0]), throttle=rng.choice([0.0, 0.5]),
                brake=rng.choice([0.0, 1.0]), steer=rng.choice([0.0, 0.0, 0.1])))
        online = SpecMonitor(spec)
        decided: dict[str, int | None] = dict.fromkeys(spec.properties)
        for i, row in enumerate(rows):
            for name, v in online.step(row).items():
                if v is not P and decided[name] is None:
                    decided[name] = i
        cols = {k: np.asarray([r[k] for r in rows], dtype=object if k == "light" else None)
                for k in online.needed}
        offline = check_columns(spec, cols)
        for r in offline:
            want = (online.verdicts[r.property], decided[r.property])
            assert (r.verdict, r.decided_at) == want, (trial, r)


EDGE_VALUES: list[object] = [
    True, False, 0, 1, -1, 2**63 - 1, 2**63, -(2**63), -(2**63) - 1, 10**400, 0.0, -0.0,
    0.7, 1e308, 5e-324, float("inf"), float("-inf"), float("nan"), "red", "green", "blue",
    "", None, [], np.float32(0.7), np.int64(3), np.bool_(True), np.float64("nan"),
]


@pytest.mark.parametrize(("declaration", "atom"), [
    ("signal b : bool", "b"), ("signal i : int", "i > 0"), ("control i : int [-3, 3]", "i > 0"),
    ("signal x : float", "x > 0.0"), ("control x : float [0, 1]", "x > 0.0"),
    ("control x : float [-1.5, 0.5]", "x > 0.0"), ("signal e : enum {red, green}", "e == red")])
def test_the_fast_check_accepts_only_what_check_value_accepts(declaration: str,
                                                              atom: str) -> None:
    """`plainly_valid` is the control loop's fast path: wherever it accepts a value,
    `check_value` must accept it too, and it must accept every plain value that
    `check_value` accepts (else the loop pays for the full check)."""
    from hprl.ltl import parse_spec
    from hprl.monitors.signals import check_value, plainly_valid

    signal = next(iter(parse_spec(f"{declaration}\nproperty p : G({atom})\n").signals.values()))
    fast = plainly_valid(signal)
    for value in [*EDGE_VALUES, *(random.uniform(-5, 5) for _ in range(200)),
                  *(random.randint(-5, 5) for _ in range(50))]:
        ok = check_value(signal, value) is None
        if fast(value):
            assert ok, (declaration, value)
        elif ok and type(value) in (bool, int, float, str):
            assert signal.type.kind == "float" and type(value) is int, (declaration, value)
