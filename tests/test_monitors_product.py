"""Products of conjuncts that share atoms, the construction's budgets, and a `compile`
that never hangs: every path the construction takes (product, eager, on the fly) against
the dense reference construction."""

from __future__ import annotations

import random
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hprl.codegen import CodegenError, generate, write
from hprl.ltl import parse_formula, parse_spec
from hprl.ltl.formula import Formula
from hprl.monitors import (
    Automaton,
    Monitor,
    OnTheFly,
    SpecMonitor,
    StateLimitError,
    Verdict,
    build_automaton,
    compile_monitor,
)
from hprl.monitors.monitor import product_parts
from hprl.monitors.product import Product, shared_split, witness, witness_letters
from hprl.monitors.trace import run_letters

from conjunction_families import SPECS, family, nested_until, spec_text
from monitor_reference import dense_monitor
from test_codegen_monitor_module import load
from test_monitors_differential import FUTURE, WITH_PAST, random_formula

V, P = Verdict.VIOLATED, Verdict.PENDING
BIN = Path(sys.executable).parent
ATOMS = ("a", "b", "c")


def agree_with_dense(f: Formula, machine: object, rng: random.Random, words: int = 8) -> None:
    """Step `machine` and the dense reference automaton of `f` side by side."""
    table, verdicts = dense_monitor(f)
    m = Monitor(machine)  # type: ignore[arg-type]
    atoms = tuple(sorted({a.atom_key for a in f.atoms()}))
    assert m.atoms == atoms
    for _ in range(words):
        m.reset()
        s = 0
        assert m.verdict is verdicts[s], str(f)
        for _ in range(25):
            x = rng.randrange(1 << len(atoms))
            s = table[s][x]
            assert m.step_letter(x) is verdicts[s], str(f)


def random_conjunction(rng: random.Random) -> Formula:
    parts = [random_formula(rng, rng.choice([FUTURE, WITH_PAST]), rng.randint(2, 4), ATOMS)
             for _ in range(rng.randint(2, 3))]
    return parse_formula(" & ".join(f"G({p})" if rng.random() < 0.5 else f"({p})"
                                    for p in parts))


def test_every_path_agrees_with_the_dense_reference() -> None:
    """Random conjunctions over shared atoms: the product where a witness exists, the
    minimal automaton or the on-the-fly machine otherwise — each the reference's verdicts."""
    rng = random.Random("shared")
    formulas = [random_conjunction(rng) for _ in range(100)]
    paths = {"product": 0, "eager": 0, "on the fly": 0}
    for f in formulas:
        if len(product_parts(f)) > 1 and shared_split(f, 10_000) is None:
            continue  # atom-disjoint: tests/test_monitors_symbolic.py
        m = compile_monitor(f)
        kind = "product" if isinstance(m.machine, Product) else "eager"
        paths[kind] += 1
        agree_with_dense(f, m.machine, rng)
        if kind == "eager":
            paths["on the fly"] += 1
            agree_with_dense(f, OnTheFly(f), rng, words=2)
    assert paths["product"] >= 30 and paths["eager"] >= 5, paths


def test_a_conjunction_is_violated_while_each_conjunct_is_pending() -> None:
    """The case that makes a product of shared-atom conjuncts wrong in general."""
    f = parse_formula("G(a -> X b) & G(a -> X !b)")
    assert shared_split(f, 10_000) is None and witness(f, 10_000) is None
    assert witness(parse_formula("G(a -> X b) & G(b -> X !c)"), 10_000) == 0b010  # !a b !c
    # b true: a witness of the first conjunct (and a & !b is not), b false of the second
    assert witness_letters(parse_formula("G(a -> X b)"), 10_000) == (("a", "b"), {2, 3})
    assert witness_letters(parse_formula("G(a -> X !b)"), 10_000) == (("a", "b"), {0, 1})
    m = compile_monitor(f)
    assert isinstance(m.machine, Automaton)
    assert m.step({"a": True, "b": True}) is V
    for g in ("G(a -> X b)", "G(a -> X !b)"):
        assert compile_monitor(g).step({"a": True, "b": True}) is P
    # liveness: F(a & !b) & G(a -> b) has no good continuation at all, X a & X !a neither
    for text in ("F(a & !b) & G(a -> b)", "X a & X !a", "G F a & F G !a"):
        g = parse_formula(text)
        assert shared_split(g, 10_000) is None
        assert compile_monitor(g).verdict is V


@pytest.mark.parametrize("kind", ["next", "until", "release", "past", "negated", "mixed"])
def test_families_run_as_products_and_agree(kind: str) -> None:
    rng = random.Random(kind)
    f = parse_formula(family(kind, 5))
    m = compile_monitor(f)
    assert isinstance(m.machine, Product) and len(m.machine.parts) == 4
    agree_with_dense(f, m.machine, rng)
    word = np.asarray([rng.randrange(32) for _ in range(300)], dtype=np.int64)
    ref = build_automaton(f)
    assert run_letters(m.machine, word)[1] == run_letters(ref, word)[1]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", ["next", "until", "release", "past", "mixed"])
def test_16_atoms_compile_and_step_fast(kind: str) -> None:
    """Random letters, each replaced by the witness where it would violate: the trace
    stays pending, so every step is a fresh product state."""
    f = parse_formula(family(kind, 16))
    t0 = time.process_time()
    machine = compile_monitor(f).machine
    assert isinstance(machine, Product)
    c = witness(f, 10_000)
    assert c is not None
    rng = random.Random(3)
    s = machine.initial
    for _ in range(20_000):
        t = machine.successor(s, rng.randrange(1 << 16))
        s = machine.successor(s, c) if machine.verdicts[t] is V else t
    assert machine.verdicts[s] is P and machine.num_states > 1000
    assert time.process_time() - t0 < 5  # bar: 200,000 steps < 10 s; noisy CI


def test_product_cache_flush_keeps_verdicts() -> None:
    rng = random.Random(9)
    f = parse_formula(family("until", 6))
    ref = build_automaton(f)
    parts = [build_automaton(p) for p in shared_split(f, 10_000) or []]
    m = Monitor(Product(f, parts, cache_states=3))
    s = ref.initial
    for _ in range(400):
        x = rng.randrange(64)
        s = ref.successor(s, x)
        assert m.step_letter(x) is ref.verdicts[s]
        if ref.verdicts[s] is V:
            m.reset()
            s = ref.initial


def test_state_limit_stops_the_construction_within_seconds() -> None:
    """Specs whose tableau explodes: the edge budget gives up in seconds, and monitoring
    still works on the fly where the tableau allows it."""
    disjoint = " & ".join(f"G(p{2 * i} -> X p{2 * i + 1})" for i in range(7))  # 129 states
    for text in (" U ".join(f"F b{i}" for i in range(12)), nested_until(30),
                 family("next", 12), disjoint):  # the last: 128 blocks refined per state
        t0 = time.process_time()
        with pytest.raises(StateLimitError, match="needs more than"):
            build_automaton(parse_formula(text))
        assert time.process_time() - t0 < 5, text


@pytest.mark.timeout(120)
@pytest.mark.parametrize("name", sorted(SPECS))
def test_compile_never_hangs(tmp_path: Path, name: str) -> None:
    """`hprl-ltl compile` as a user runs it: a module, or one error line, in < 10 s of
    the child's CPU time (wall time depends on what else runs; a hang is the timeout)."""
    spec = tmp_path / f"{name}.ltl"
    spec.write_text(spec_text(*SPECS[name]))
    expected = {"gf": 0, "since": 0, "next16": 0, "until16": 0, "fu": 2, "nested": 2}
    for limit in ([], ["--max-states", "500"]):
        out = tmp_path / f"out{len(limit)}"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run([str(BIN / "hprl-ltl"), "compile", str(spec), "-o", str(out),
                              *limit], capture_output=True, text=True, timeout=60, check=False)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
        assert cpu < 10, (name, limit, cpu)
        assert res.returncode == expected[name], res.stderr
        if res.returncode == 0:
            assert (out / f"{name}_monitor.py").is_file()
        else:
            assert not out.exists() and "Traceback" not in res.stderr
            assert res.stderr.count("\n") == 1 and "needs more than" in res.stderr
            assert "--max-states" in res.stderr


def test_generated_product_module_agrees(tmp_path: Path) -> None:
    names = [f"s{i}" for i in range(10)]
    text = "".join(f"signal {n} : bool\n" for n in names) + "signal x : float\n"
    text += ("property chain : " + family("mixed", 10).replace("p", "s") + "\n"
             "property plain : G(s0 -> X s1)\n"
             "property fin : F s0 & G(s0 -> X s1)\n"  # a part satisfied, the other not
             "property wide : G(s0 -> X(x > 2.5)) & G((x > 2.5) -> (s1 U s2))\n")
    spec = parse_spec(text, file=str(tmp_path / "prod.ltl"))
    files = generate(spec)
    assert files["prod_monitor.chain.dot"].count("digraph") == 9
    write(spec, tmp_path / "gen")
    out = subprocess.run([sys.executable, "-c", "import sys; sys.modules['hprl'] = None; "
                          "import prod_monitor as m; print(m.chain().step(*[True] * 10))"],
                         cwd=tmp_path / "gen", capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["pending"]
    mod = load(tmp_path / "gen" / "prod_monitor.py")
    gen, ref = mod.monitors(), SpecMonitor(spec)  # type: ignore[attr-defined]
    assert not hasattr(gen["plain"], "_0") and hasattr(gen["chain"], "_8")
    assert hasattr(gen["fin"], "_1")
    rng = random.Random(6)
    for step in range(3000):
        if step % 150 == 0:
            for g in gen.values():
                g.reset()
            ref.reset()
        row: dict[str, object] = {n: rng.random() < 0.6 for n in names}
        row["x"] = rng.choice([1.0, 3.0])
        expected = {n: v.value for n, v in ref.step(row).items()}
        assert {n: g.step_row(row) for n, g in gen.items()} == expected
        assert {n: g.verdict for n, g in gen.items()} == expected


def test_compile_names_the_part_over_the_limit(tmp_path: Path) -> None:
    spec = parse_spec("signal a : bool\nsignal b : bool\nsignal c : bool\n"
                      "property big : G(a -> X X X X X X X X b) & G(c -> F c)\n",
                      file=str(tmp_path / "big.ltl"))
    with pytest.raises(CodegenError, match=r"property 'big' \(part 0 of 2: .*\): the .* "
                                           r"needs more than 100"):
        generate(spec, max_states=100)
