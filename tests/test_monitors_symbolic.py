"""The symbolic construction: the same minimal automaton as the dense reference, guard
partitions, decision diagrams, state limits, on-the-fly and product monitors, 64 atoms."""

from __future__ import annotations

import pickle
import random
import time
from pathlib import Path

import numpy as np
import pytest

from hprl.codegen import CodegenError, generate, write
from hprl.ltl import formula as fm
from hprl.ltl import parse_formula, parse_spec
from hprl.ltl.formula import Formula, Op
from hprl.monitors import (
    AtomLimitError,
    Automaton,
    AutomatonError,
    Monitor,
    OnTheFly,
    SignalError,
    SpecMonitor,
    StateLimitError,
    Verdict,
    build_automaton,
    compile_monitor,
)
from hprl.monitors.guards import guard_holds
from hprl.monitors.product import Product, components
from hprl.monitors.trace import run_letters

from monitor_reference import dense_monitor
from test_codegen_monitor_module import load
from test_monitors_differential import FUTURE, WITH_PAST, random_formula

V, S, P = Verdict.VIOLATED, Verdict.SATISFIED, Verdict.PENDING
# G over boolean and past operators: pure-past atoms, computed by the tracker
PAST_ONLY = {"unary": sorted(fm.PAST_OPS & fm.UNARY_OPS | {Op.NOT}, key=lambda o: o.value),
             "binary": sorted((fm.PAST_OPS | fm.BOOL_BINARY_OPS) - fm.UNARY_OPS,
                              key=lambda o: o.value)}


def random_formulas(seed: str, count: int, atoms: tuple[str, ...], size: int,
                    ops: dict[str, list[Op]] = WITH_PAST) -> list[Formula]:
    rng = random.Random(seed)
    return [random_formula(rng, ops, rng.randint(2, size), atoms) for _ in range(count)]


# with 8 atoms, past over future (guessed commitments) makes tableaux too big for CI
@pytest.mark.parametrize("atoms,count,size,ops", [
    (("a", "b", "c"), 150, 7, WITH_PAST),
    (tuple(f"p{i}" for i in range(8)), 40, 10, FUTURE),
    (tuple(f"p{i}" for i in range(8)), 40, 6, PAST_ONLY),
])
def test_symbolic_equals_dense_reference(atoms: tuple[str, ...], count: int, size: int,
                                         ops: dict[str, list[Op]]) -> None:
    """Same states (canonically numbered), same successor for every letter, same verdicts."""
    for f in random_formulas(f"dense-{len(atoms)}-{size}", count, atoms, size, ops):
        auto = build_automaton(f)
        table, verdicts = dense_monitor(f)
        assert auto.transitions == table and auto.verdicts == verdicts, str(f)


def test_guards_partition_the_letters_and_diagrams_agree() -> None:
    for f in random_formulas("partition", 60, ("a", "b", "c", "d"), 8):
        auto = build_automaton(f)
        for s, out in enumerate(auto.edges):
            assert len({t for _, t in out}) == len(out)  # one edge per successor
            for letter in range(1 << len(auto.atoms)):
                hits = [t for guard, t in out if guard_holds(guard, letter)]
                assert hits == [auto.successor(s, letter)], (str(f), s, letter)


def test_bad_edges_are_refused() -> None:
    with pytest.raises(AutomatonError, match="cover"):
        Automaton("a", ("a",), 0, (((((1, 0),), 0),),), (P,))  # only letters with a
    with pytest.raises(AutomatonError, match="overlap"):
        Automaton("a", ("a",), 0, (((((0, 0),), 0), (((1, 0),), 1)), ((((0, 0),), 1),)),
                  (P, P))
    auto = build_automaton(parse_formula("G(a -> X b)"))
    assert pickle.loads(pickle.dumps(auto)) == auto
    assert "a & !b" not in auto.to_dot() and "!b" in auto.to_dot()


def test_state_limit_and_on_the_fly() -> None:
    f = parse_formula("G(a -> X X X X X X b)")  # 2^6 + 1 states
    assert build_automaton(f).num_states == 65
    with pytest.raises(StateLimitError, match="more than 20"):
        build_automaton(f, max_states=20)
    m = compile_monitor(f, max_states=20)
    assert isinstance(m.machine, OnTheFly) and "on the fly" in repr(m)
    with pytest.raises(StateLimitError):
        m.to_dot()
    ref = compile_monitor(f)
    rng = random.Random(5)
    for _ in range(40):
        m.reset()
        ref.reset()
        for _ in range(30):
            x = {"a": rng.random() < 0.3, "b": rng.random() < 0.9}
            assert m.step(x) is ref.step(x)


def test_on_the_fly_agrees_with_the_automaton_also_when_its_cache_flushes() -> None:
    rng = np.random.default_rng(11)
    for f in random_formulas("otf", 60, ("a", "b", "c"), 7):
        auto = build_automaton(f)
        otf = Monitor(OnTheFly(f, cache_states=3))  # flushes every few steps
        word = rng.integers(0, 1 << len(auto.atoms), 60)
        s = auto.initial
        for x in word.tolist():
            s = auto.successor(s, x)
            assert otf.step_letter(x) is auto.verdicts[s], str(f)
        assert run_letters(OnTheFly(f), word) == (
            run_letters(OnTheFly(f), word)[0], run_letters(auto, word)[1])


def test_product_of_disjoint_parts_is_exact() -> None:
    rng = random.Random(8)
    for _ in range(25):
        left = random_formula(rng, WITH_PAST, rng.randint(2, 6), ("a", "b"))
        right = random_formula(rng, WITH_PAST, rng.randint(2, 6), ("c", "d"))
        f = parse_formula(f"({left}) & ({right})")
        m = compile_monitor(f)
        ref = build_automaton(f)  # the direct construction, as one automaton
        if len(components(f)) == 1:
            continue  # a part with no atoms (true/false) joins no group
        assert isinstance(m.machine, Product) and m.atoms == ref.atoms
        rows = [{a: rng.random() < 0.5 for a in "abcd"} for _ in range(40)]
        word = np.asarray([ref.encode(x) for x in rows], dtype=np.int64)
        s = ref.initial
        for x in rows:
            s = ref.successor(s, ref.encode(x))
            assert m.step(x) is ref.verdicts[s], str(f)
        assert run_letters(m.machine, word)[1] == run_letters(ref, word)[1], str(f)


def test_components_split_only_disjoint_atoms() -> None:
    f = parse_formula("G(a -> X b) & G((c -> X d) & (b -> e)) & F g")
    assert [str(p) for p in components(f)] == ["G(a -> X b) & G(b -> e)", "G(c -> X d)", "F g"]
    g = parse_formula("G(a -> X b) & G(b -> X a)")
    assert components(g) == [g]


def test_family_of_the_issue_compiles_fast_at_32_atoms() -> None:
    f = parse_formula(" & ".join(f"G(p{2 * i} -> X p{2 * i + 1})" for i in range(16)))
    t0 = time.process_time()
    m = compile_monitor(f)
    assert time.process_time() - t0 < 5  # bar 10 s; noisy CI
    assert len(m.atoms) == 32
    for _ in range(3):
        assert m.step({a: a in ("p0", "p1") for a in m.atoms}) is P
    assert m.step({a: a in ("p1", "p30") for a in m.atoms}) is P  # p1 was owed; owes p31
    assert m.step({a: False for a in m.atoms}) is V  # p31 owed after p30


def test_64_atoms_compile_and_65_are_refused() -> None:
    ps = [f"p{i}" for i in range(64)]
    f = parse_formula(f"G(({' & '.join(ps[:40])}) -> X(({' | '.join(ps[40:50])}) Rbar "
                      f"({' & '.join(ps[50:])})))")
    t0 = time.process_time()
    auto = build_automaton(f)
    assert len(auto.atoms) == 64 and time.process_time() - t0 < 10
    m = compile_monitor(f)
    assert m.step({p: True for p in ps}) is P
    assert m.step({p: p in ps[:40] for p in ps}) is V  # neither released nor r
    with pytest.raises(AtomLimitError, match="65 atoms"):
        build_automaton(parse_formula(" & ".join(f"X q{i}" for i in range(65))))


def test_step_rejects_what_is_not_a_bool_or_a_letter() -> None:
    m = compile_monitor("G(a -> X b)")
    with pytest.raises(SignalError, match="expected bool, got str 'false'"):
        m.step({"a": "false", "b": True})
    with pytest.raises(SignalError, match="no value for atom"):
        m.step({"a": True})
    for bad in (-1, 4, 1.0, True):
        with pytest.raises(SignalError):
            m.step_letter(bad)  # type: ignore[arg-type]
    assert m.step({"a": np.bool_(True), "b": np.bool_(False)}) is P
    with pytest.raises(TypeError):
        compile_monitor(None)  # type: ignore[arg-type]


def test_generated_module_with_many_atoms_agrees(tmp_path: Path) -> None:
    names = [f"s{i}" for i in range(12)]
    text = "".join(f"signal {n} : bool\n" for n in names) + "signal x : float\n"
    text += ("property wide : G((s0 & s1 & X s2) -> X((s3 | s4 | x > 2.5) Rbar "
             "(s5 & (s6 S s7) & !s8 & (s9 | s10) & Y s11)))\n")
    spec = parse_spec(text, file=str(tmp_path / "wide.ltl"))
    write(spec, tmp_path / "gen")
    mod = load(tmp_path / "gen" / "wide_monitor.py")
    gen, ref = mod.wide(), SpecMonitor(spec)  # type: ignore[attr-defined]
    assert "nested conditionals" in (tmp_path / "gen" / "wide_monitor.py").read_text()
    rng = random.Random(4)
    for step in range(4000):
        if step % 400 == 0:
            gen.reset()
            ref.reset()
        row: dict[str, object] = {n: rng.random() < 0.7 for n in names}
        row["x"] = rng.choice([1.0, 3.0])
        assert gen.step_row(row) == ref.step(row)["wide"].value


def test_compile_refuses_an_automaton_over_the_limit(tmp_path: Path) -> None:
    spec = parse_spec("signal a : bool\nsignal b : bool\n"
                      "property big : G(a -> X X X X X X X X X X b)\n",
                      file=str(tmp_path / "big.ltl"))
    with pytest.raises(CodegenError, match=r"property 'big': the .* needs more than 100"):
        generate(spec, max_states=100)
    assert not (tmp_path / "out").exists()
