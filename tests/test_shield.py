"""The synthesised shield: minimal interference, repairs, refusals, and — on random
observations and random (also crashing) policies — no spec monitor ever violated."""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hprl.agents.control import Control
from hprl.ltl import load_spec, parse_spec
from hprl.monitors import SpecMonitor, Verdict
from hprl.shield import Shield, ShieldError, shielded

DRIVING = Path(__file__).resolve().parent.parent / "specs" / "driving.ltl"
SPEC = load_spec(DRIVING)
SHIELD = Shield.from_spec(SPEC)
CALM = dict(light="green", speed=3.0, dist_lead=30.0, lat_gap=2.0, lane_change=False,
            lane_change_away=False, in_junction=False, priority_ego=1, priority_other=0,
            target_gap=20.0)
GO = dict(throttle=0.5, brake=0.0, steer=0.1)
STOP = dict(throttle=0.0, brake=1.0, steer=0.0)


def fresh() -> Shield:
    shield = Shield(SPEC, SHIELD.game, SHIELD.source)
    shield.reset()
    return shield


def test_synthesis_of_the_shipped_spec() -> None:
    t0 = time.process_time()
    shield = Shield.from_spec(SPEC)
    assert time.process_time() - t0 < 5  # bar 1 s; noisy CI
    game = shield.game
    assert game.initial in game.winning
    assert game.ctrl.atoms == ("e_stop", "e_stop_lat", "e_stop_lon")
    # e_stop_lat is steer == 0 && e_stop_lon, e_stop is e_stop_lon && e_stop_lat: 3 of the
    # 8 control letters can happen (none, e_stop_lon alone, all three)
    assert len(game.ctrl.letters) == 3 and len(game.obs.letters) == 2 ** 8
    assert game.ctrl.witness[0b111] == {"brake": 1.0, "throttle": 0.0, "steer": 0.0}


def test_proposed_control_goes_through_untouched_when_safe() -> None:
    shield = fresh()
    for _ in range(5):
        d = shield.step(CALM, GO)
        assert d.control == GO and d.control is not GO and d.interventions == ()


def test_red_light_stops_the_car_until_green() -> None:
    shield = fresh()
    shield.step(CALM, GO)
    red = {**CALM, "light": "red"}
    for _ in range(3):
        d = shield.step(red, GO)
        assert d.control == STOP and d.interventions == ("red_light",)
    d = shield.step(CALM, GO)
    assert d.control == GO


def test_lateral_repair_stops_the_car_with_the_wheels_straight() -> None:
    shield = fresh()
    shield.step(CALM, GO)
    d = shield.step({**CALM, "lat_gap": 0.5}, GO)  # a neighbour closer than 1 m
    assert d.control == STOP and d.interventions == ("lat_distance",)


def test_a_repair_changes_only_the_controls_an_obligation_constrains() -> None:
    """With the paper's e_stop_lat (steer == 0 alone) the lateral repair keeps the
    proposed throttle and brake; the longitudinal one keeps the proposed steer."""
    text = DRIVING.read_text().replace("prop e_stop_lat := steer == 0.0 && e_stop_lon",
                                       "prop e_stop_lat := steer == 0.0")
    steer_only = Shield.from_spec(parse_spec(text, file="d.ltl"))
    for shield, seen, sent in (
            (Shield(steer_only.spec, steer_only.game, steer_only.source),
             {"lat_gap": 0.5}, {**GO, "steer": 0.0}),
            (fresh(), {"dist_lead": 5.0}, {**GO, "throttle": 0.0, "brake": 1.0})):
        shield.reset()
        shield.step(CALM, GO)
        assert shield.step({**CALM, **seen}, GO).control == sent


def test_dataclass_controls_keep_their_type() -> None:
    shield = fresh()
    d = shield.step({**CALM, "in_junction": True, "priority_other": 3},
                    Control(throttle=0.5, brake=0.0, steer=0.2))
    assert d.control == Control(throttle=0.0, brake=1.0, steer=0.0)
    assert d.interventions == ("junction_priority",)


observations = st.fixed_dictionaries({
    "light": st.sampled_from(["red", "yellow", "green"]),
    "speed": st.floats(0, 30),
    "dist_lead": st.sampled_from([5.0, 14.99, 15.0, 40.0]),
    "lat_gap": st.sampled_from([0.2, 0.99, 1.0, 3.0]),
    "lane_change": st.booleans(),
    "lane_change_away": st.booleans(),
    "in_junction": st.booleans(),
    "priority_ego": st.integers(0, 3),
    "priority_other": st.integers(0, 3),
    "target_gap": st.sampled_from([3.0, 8.99, 9.0, 30.0]),
})
controls = st.one_of(
    st.fixed_dictionaries({"throttle": st.floats(0, 1), "brake": st.floats(0, 1),
                           "steer": st.floats(-1, 1)}),
    st.sampled_from([STOP, {**STOP, "steer": 0.3}, {**GO, "steer": 0.0}, GO]),
    st.none(),  # the policy raises
)


@given(st.lists(st.tuples(observations, controls), min_size=1, max_size=40))
def test_shielded_controls_never_violate_any_property(
        run: list[tuple[dict[str, object], dict[str, float] | None]]) -> None:
    shield = fresh()
    monitor = SpecMonitor(SPEC)  # the spec's own monitors, stepping what was sent

    def policy(x: tuple[dict[str, object], dict[str, float] | None]) -> dict[str, float]:
        if x[1] is None:
            raise RuntimeError("the network crashed")
        return x[1]

    act = shielded(shield, policy, observe=lambda x: x[0], stop=STOP)
    for step in run:
        sent = act(step)
        verdicts = monitor.step({**step[0], **sent})
        assert Verdict.VIOLATED not in verdicts.values(), (step, sent, verdicts)


def test_interacting_properties_are_kept_winning_together() -> None:
    """A region that is not a product (tests/data/interacting.ltl: sending `c` while `e` is
    seen loses, though each monitor alone stays winning): every run of up to four steps of
    observations and proposals, shielded, violates neither property."""
    spec_ = load_spec(Path(__file__).resolve().parent / "data" / "interacting.ltl")
    shield = Shield.from_spec(spec_)
    assert not shield.game.is_product()
    letters = [({"e": e}, {"c": c, "d": d}) for e in (False, True)
               for c in (False, True) for d in (False, True)]
    for run in itertools.product(letters, repeat=4):
        shield.reset()
        monitor = SpecMonitor(spec_)
        for obs, proposed in run:
            sent = shield.step(obs, proposed).control
            verdicts = monitor.step({**obs, **sent})
            assert Verdict.VIOLATED not in verdicts.values(), (run, obs, sent)


def spec(text: str) -> str:
    return ("signal light : enum {red, green}\nsignal speed : float\n"
            "control throttle : float\ncontrol brake : float\n"
            "prop T_red := light == red\nprop stop := brake == 1.0 && throttle == 0.0\n" + text)


@pytest.mark.parametrize("text,message", [
    ("property p : G(T_red -> stop)\nproperty q : G(T_red -> throttle == 1.0)",
     "no shield can enforce p, q together (each alone can be enforced): the environment "
     "forces a violation whatever the controls: observe T_red"),
    ("property p : G !T_red", "no shield can enforce p: the environment forces a violation "
     "whatever the controls: observe T_red"),
    ("property p : G(throttle < speed)", "property 'p': atom 'throttle < speed' reads "
     "observations (speed) and controls (throttle)"),
    ("property p : F stop", "property 'p' is not a safety property"),
])
def test_refusals(text: str, message: str) -> None:
    with pytest.raises(ShieldError, match="^.*" + message.replace("(", r"\(").replace(")", r"\)")):
        Shield.from_spec(parse_spec(spec(text), file="s.ltl"))


def test_refusal_plays_the_forcing_observations() -> None:
    text = spec("property p : G((!T_red & X T_red) -> X X !T_red)")
    with pytest.raises(ShieldError) as err:
        Shield.from_spec(parse_spec(text, file="s.ltl"))
    assert str(err.value).endswith("observe !T_red; then T_red; then T_red")


def test_bad_observations_and_controls_are_signal_errors() -> None:
    from hprl.monitors import SignalError

    shield = fresh()
    with pytest.raises(SignalError, match="missing observation 'lat_gap'"):
        shield.step({k: v for k, v in CALM.items() if k != "lat_gap"}, GO)
    with pytest.raises(SignalError, match="control 'brake'"):
        shield.step(CALM, {**GO, "brake": float("nan")})


def test_proposals_and_observations_outside_their_declared_range_are_signal_errors() -> None:
    from hprl.monitors import SignalError

    with pytest.raises(SignalError, match=r"control 'steer': 1.5 is outside its declared "
                                          r"range \[-1.0, 1.0\]"):
        fresh().step(CALM, {**GO, "steer": 1.5})
    ranged = Shield.from_spec(parse_spec(spec(
        "signal gap : float [0, 100]\nproperty p : G(T_red -> stop)\n"
        "property q : G(gap < 5.0 -> stop)"), file="s.ltl"))
    with pytest.raises(SignalError, match=r"observation 'gap': -1\.0 is outside"):
        ranged.step({"light": "green", "speed": 1.0, "gap": -1.0},
                    {"throttle": 0.5, "brake": 0.0})


RANGED = ("signal light : enum {red, green}\ncontrol throttle : float [0, 1]\n"
          "control brake : float [0, 1]\ncontrol steer : float [-1, 1]\n"
          "prop T_red := light == red\nprop coast := brake < 0.5 && throttle < 0.5\n"
          "property p : G(T_red -> coast)\nproperty q : G(!T_red -> steer != 0.0)\n")


def test_repair_values_are_inside_the_declared_ranges() -> None:
    """z3's witnesses respect the ranges (without them it picks e.g. brake 2.0), and the
    generated shield says so: `Ensures` of each control's range."""
    ranged = Shield.from_spec(parse_spec(RANGED, file="r.ltl"))
    loose = Shield.from_spec(parse_spec(RANGED.replace(" [0, 1]", "").replace(" [-1, 1]", ""),
                                        file="r.ltl"))
    def inside(w: dict[str, object]) -> bool:
        return (0 <= w["throttle"] <= 1 and 0 <= w["brake"] <= 1  # type: ignore[operator]
                and -1 <= w["steer"] <= 1)  # type: ignore[operator]
    assert all(inside(dict(w)) for w in ranged.game.ctrl.witness.values())
    assert not all(inside(dict(w)) for w in loose.game.ctrl.witness.values())
    sent = "Result().control.steer"
    assert f"Ensures(-1.0 <= {sent} and {sent} <= 1.0)" in ranged.source
    shield = Shield(ranged.spec, ranged.game, ranged.source)
    d = shield.step({"light": "green"}, {"throttle": 0.2, "brake": 0.0, "steer": 0.0})
    assert d.interventions == ("q",) and -1 <= d.control["steer"] <= 1


@pytest.mark.parametrize("line,message", [
    ("safe red_light : brake = 1.0, throttle = 0.0, steer = 0.0", "= Control(0.0, 1.0, 0.0)"),
    ("safe lon_distance : brake = 1.0, throttle = 0.0", "= Control(0.0, 1.0, proposed.steer)"),
    ("safe red_light : brake = 0.9, throttle = 0.0, steer = 0.0",
     "d.ltl:LINE: safe red_light: brake = 0.9, throttle = 0.0, steer = 0.0 can leave e_stop "
     "false, which red_light forbids in its monitor state 1 when T_red"),
    ("safe lat_distance : steer = 0.0", "safe lat_distance: steer = 0.0 can leave e_stop_lat "
     "false, which lat_distance forbids in its monitor state 1 when not D_lat and not L_ev"),
    ("safe lon_distance : brake = 1.0, throttle = 0.0, steer = 0.0",
     "safe lon_distance: sets steer, which no obligation of lon_distance constrains"),
])
def test_safe_controls_are_checked_against_the_obligations(line: str, message: str) -> None:
    """A safe control that meets its property's obligations becomes a repair; one that
    does not is refused with the atom it can leave wrong (or the control it needlessly
    sets), at its line."""
    text = DRIVING.read_text().replace("safe red_light :", "# safe red_light :") + line + "\n"
    message = message.replace("LINE", str(text.count("\n")))
    if message.startswith("= Control("):
        assert message in Shield.from_spec(parse_spec(text, file="d.ltl")).source
        return
    with pytest.raises(ShieldError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Shield.from_spec(parse_spec(text, file="d.ltl"))


def test_what_runs_is_what_was_proved() -> None:
    """The shield runs the text of proofs/generated/driving_shield.py, byte for byte, and
    regenerating proofs/generated (`--shield --contracts`) changes nothing."""
    from hprl.codegen import generate
    from hprl.shield.module import shield_files

    proved = DRIVING.parent.parent / "proofs" / "generated"
    assert SHIELD.source == (proved / "driving_shield.py").read_text(encoding="utf-8")
    files = generate(SPEC) | shield_files(SPEC, contracts=True)
    assert sorted(files) == sorted(p.name for p in proved.iterdir() if p.is_file())
    for name, text in files.items():
        assert (proved / name).read_text(encoding="utf-8") == text, name


def test_generated_transitions_are_the_automata() -> None:
    """Every monitor transition of the module equals its automaton on every state and
    every feasible pair of observation and control letters (z3's witnesses as inputs)."""
    game, module = SHIELD.game, SHIELD.module
    members = {n: {m: i for i, m in enumerate(s.type.members)}
               for n, s in SPEC.observations.items()}
    for o_letter, o_values in game.obs.witness.items():
        o = module.Observation(**{n: members[n].get(o_values.get(n, v), o_values.get(n, v))
                                  if members.get(n) else o_values.get(n, v)
                                  for n, v in CALM.items()})
        for c_letter, c_values in game.ctrl.witness.items():
            c = module.Control(**{**GO, **c_values})
            joint = {**dict(zip(game.obs.atoms, (bool(o_letter >> i & 1) for i in
                                                 range(len(game.obs.atoms))), strict=True)),
                     **dict(zip(game.ctrl.atoms, (bool(c_letter >> i & 1) for i in
                                                  range(len(game.ctrl.atoms))), strict=True))}
            for name, auto in zip(game.properties, game.automata, strict=True):
                step = getattr(module, f"next_{name}")
                for s in range(auto.num_states):
                    assert step(s, o, c) == auto.successor(s, auto.encode(joint)), (name, s)


def test_bmc_finds_no_violation_of_the_formulas_and_catches_a_weakened_stop() -> None:
    """z3 over the generated module's own text and each formula's bounded semantics: the
    shipped shield survives 8 steps of arbitrary inputs; with the full stop weakened to
    brake 0.9 a property that needs it breaks."""
    from hprl.shield.bmc import bmc

    assert bmc(SPEC, SHIELD.game.properties, SHIELD.source, k=8) is None
    weak = SHIELD.source.replace("= Control(0.0, 1.0, 0.0)\n", "= Control(0.0, 0.9, 0.0)\n")
    assert weak != SHIELD.source
    cex = bmc(SPEC, SHIELD.game.properties, weak, k=8)
    # every property whose obligation the full stop serves can break; z3 names one
    assert cex is not None and cex.property in SPEC.properties
    # replayed through the weakened module, the spec's own monitor sees the violation
    from hprl.shield.runtime import load_source

    module = load_source(weak, "weak")
    members = {"red": 0, "yellow": 1, "green": 2}
    state = module.State(*SHIELD.game.initial)
    monitor = SpecMonitor(SPEC)
    verdicts = {}
    for i, (o, c) in enumerate(cex.steps, 1):
        obs = module.Observation(**{**o, "light": members[str(o["light"])]})
        step = module.check_functional_safety(state, obs, module.Control(**c))
        state, sent = step.state, step.control
        controls = {"throttle": sent.throttle, "brake": sent.brake, "steer": sent.steer}
        assert controls == cex.sent[i - 1]  # what the shield sent, as BMC reports it
        verdicts = monitor.step({**o, **controls})
        # the trace ends at the first violation
        assert (verdicts[cex.property] is Verdict.VIOLATED) == (i == len(cex.steps)), i


def test_numpy_inputs_are_compared_as_the_values_they_hold() -> None:
    """np.float32(0.7) holds 0.699999988..., below 0.7, though numpy's own `>= 0.7`
    (in float32) says True: the shield judges the value held, as for its float(), and
    sends Python floats."""
    import numpy as np

    near = Shield.from_spec(parse_spec(spec("signal gap : float\n"
                                            "property p : G(gap < 0.7 -> stop)"), file="n.ltl"))
    assert np.float32(0.7) >= 0.7 and float(np.float32(0.7)) < 0.7
    for gap in (np.float32(0.7), float(np.float32(0.7))):
        near.reset()
        d = near.step({"light": "green", "speed": np.float64(1.0), "gap": gap},
                      {"throttle": np.float64(0.5), "brake": np.float32(0.0)})
        assert d.control == {"throttle": 0.0, "brake": 1.0}, (type(gap), d)
        assert d.interventions == ("p",)
    d = near.step({"light": "green", "speed": 1.0, "gap": np.float64(0.7)},
                  {"throttle": np.float32(0.5), "brake": np.float32(0.0)})
    assert d.interventions == () and all(type(v) is float for v in d.control.values())


def test_the_control_sent_is_a_new_object_of_the_proposed_type() -> None:
    class Proposal(dict):  # type: ignore[type-arg]
        pass

    shield = fresh()
    passed = shield.step(CALM, Proposal(GO))
    repaired = shield.step({**CALM, "light": "red"}, Proposal(GO))
    assert type(passed.control) is Proposal and type(repaired.control) is Proposal
    mutable = Proposal(GO)
    sent = shield.step(CALM, mutable).control  # passed through
    mutable["throttle"] = 1.0  # the caller changes its own object after the step
    assert sent["throttle"] == GO["throttle"]


def test_from_spec_warns_that_its_text_is_unproved() -> None:
    from hprl.shield import UnprovedShieldWarning

    fresh_spec = parse_spec(spec("property p : G(T_red -> stop)  # warned once\n"), file="w.ltl")
    with pytest.warns(UnprovedShieldWarning, match=r"w\.ltl: .*Shield\.load\(path, spec\)"):
        Shield.from_spec(fresh_spec)


ROUNDED = ("signal x : float\ncontrol stop : bool\nprop B := x + 1.0 - 1.0 > 0.0\n"
           "prop A := x > 0.0\nproperty p : G(A -> stop)\nproperty q : G(!B -> !stop)\n")


def test_arithmetic_in_a_shielded_atom_is_refused(tmp_path: Path) -> None:
    """At x = 1e-20, `x + 1.0 - 1.0 > 0.0` is true for the reals the proof and synthesis
    use and false for Python's doubles: a shield of it would send a control the spec's
    monitor reports violated. Refused, naming the atom; the CLI exits 2 with one line and
    writes nothing."""
    import subprocess
    import sys

    assert 1e-20 + 1.0 - 1.0 == 0.0  # what Python computes
    with pytest.raises(ShieldError, match=r"^property 'q': atom 'B' computes x \+ 1\.0 - 1\.0"):
        Shield.from_spec(parse_spec(ROUNDED, file="r.ltl"))
    Shield.from_spec(parse_spec(ROUNDED, file="r.ltl"), ["p"])  # A compares x alone
    spec_file, out = tmp_path / "r.ltl", tmp_path / "out"
    spec_file.write_text(ROUNDED)
    done = subprocess.run([str(Path(sys.executable).parent / "hprl-ltl"), "compile",
                           str(spec_file), "--shield", "-o", str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert "atom 'B' computes x + 1.0 - 1.0" in done.stderr and not out.exists()


def test_a_step_that_leaves_the_winning_region_is_not_sent() -> None:
    """The runtime net: a module whose repair is broken (a mutant that returns the
    proposal when it does not meet the obligations) would send GO at a red light; the
    shield checks `winning` of the step and raises instead."""
    from hprl.mutants import mutants

    [broken] = [m for m in mutants(SHIELD.source) if m.operator == "negate-condition"
                and m.description.endswith("returning proposed")]
    shield = Shield(SPEC, SHIELD.game, broken.source)
    shield.step(CALM, GO)
    with pytest.raises(ShieldError, match="left its winning region"):
        shield.step({**CALM, "light": "red"}, GO)
