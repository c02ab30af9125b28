"""Differential tests of the monitors against the lasso oracle `hprl.ltl.semantics`.

Soundness: a `violated` (`satisfied`) verdict on a prefix of a lasso is only allowed when
the lasso is false (true). Completeness for safety: a syntactic safety formula false on
u v^ω must be `violated` within |u| + (m+1)|v| steps, m = number of monitor states: after
u the run reads v again and again, so its state at |u| + j|v| is a deterministic function
of the state at |u| + (j-1)|v| and repeats by j = m; every state the run ever visits is
visited by then, and an exact monitor visits `violated` on a word with a bad prefix (all
safety violations have one). Exactness: by brute force, `pending` must have both a
satisfying and a violating continuation, and a decided verdict none of the other kind.

Sizes fit a 2-core CI run; `HPRL_FULL=1` runs ≥ 10,000 formulas per family.
"""

from __future__ import annotations

import itertools
import os
import random

import pytest

from hprl.ltl import formula as fm
from hprl.ltl.formula import Formula
from hprl.ltl.semantics import Lasso, holds
from hprl.ltl.transform import FormulaClass, classify
from hprl.monitors import Verdict, automaton_of

FULL = bool(os.environ.get("HPRL_FULL"))
# the full run takes about 20 minutes per family on a shared 2-core machine
slow_when_full = pytest.mark.timeout(4 * 3600 if FULL else 300)
ATOMS = ("a", "b", "c")
UNARY = sorted(fm.UNARY_OPS, key=lambda o: o.value)
BINARY = sorted(fm.BINARY_OPS, key=lambda o: o.value)
FUTURE = {"unary": [o for o in UNARY if o not in fm.PAST_OPS],
          "binary": [o for o in BINARY if o not in fm.PAST_OPS]}
WITH_PAST = {"unary": UNARY, "binary": BINARY}


def random_formula(rng: random.Random, ops: dict[str, list[fm.Op]], size: int,
                   atoms: tuple[str, ...] = ATOMS) -> Formula:
    if size <= 1:
        r = rng.random()
        return fm.TRUE if r < 0.05 else fm.FALSE if r < 0.1 else fm.Ap(rng.choice(atoms))
    if rng.random() < 0.4:
        return fm.make(rng.choice(ops["unary"]), random_formula(rng, ops, size - 1, atoms))
    left = rng.randint(1, size - 1)
    return fm.make(rng.choice(ops["binary"]), random_formula(rng, ops, left, atoms),
                   random_formula(rng, ops, size - left, atoms))


def random_lasso(rng: random.Random, atoms: tuple[str, ...] = ATOMS) -> Lasso:
    def letter() -> dict[str, bool]:
        return {a: rng.random() < 0.5 for a in atoms}

    return Lasso([letter() for _ in range(rng.randint(0, 3))],
                 [letter() for _ in range(rng.randint(1, 3))])


def letter_mask(auto_atoms: tuple[str, ...], letter: dict[str, bool]) -> int:
    return sum(1 << i for i, a in enumerate(auto_atoms) if letter[a])


def verdicts_on(f: Formula, lasso: Lasso, steps: int) -> list[Verdict]:
    """The verdict before any step, then after each of the first `steps` letters."""
    auto = automaton_of(f)
    s = auto.initial
    out = [auto.verdicts[s]]
    for letter in lasso.word(steps):
        s = auto.transitions[s][letter_mask(auto.atoms, letter)]
        out.append(auto.verdicts[s])
    return out


def check_sound_and_safety_complete(f: Formula, lasso: Lasso) -> None:
    auto = automaton_of(f)
    steps = len(lasso.prefix) + (auto.num_states + 1) * len(lasso.loop)
    truth = holds(f, lasso)
    seen = verdicts_on(f, lasso, steps)
    wrong = Verdict.SATISFIED if not truth else Verdict.VIOLATED
    assert wrong not in seen, f"{f}: {wrong.value} at step {seen.index(wrong) - 1} but the " \
        f"lasso {lasso} makes it {truth}"
    if not truth and classify(f) is FormulaClass.SAFETY:
        assert seen[-1] is Verdict.VIOLATED, f"safety {f} false on {lasso} never violated"


@slow_when_full
@pytest.mark.parametrize("family,ops", [("future", FUTURE), ("past", WITH_PAST)])
def test_random_formulas_against_oracle(family: str, ops: dict[str, list[fm.Op]]) -> None:
    rng = random.Random(f"differential-{family}")
    n_formulas = 10_000 if FULL else 300
    for _ in range(n_formulas):
        f = random_formula(rng, ops, rng.randint(2, 7))
        for _ in range(4):
            check_sound_and_safety_complete(f, random_lasso(rng))


@slow_when_full
def test_rbar_formulas_against_oracle() -> None:
    """Rbar nested with past and future: the shapes of the shipped properties and worse."""
    rng = random.Random("differential-rbar")
    n_formulas = 10_000 if FULL else 200
    for _ in range(n_formulas):
        a, b, c = (random_formula(rng, WITH_PAST, rng.randint(1, 3)) for _ in range(3))
        shape = rng.randrange(3)
        if shape == 0:
            f = fm.G(fm.Implies(a, fm.X(fm.Rbar(b, c))))
        elif shape == 1:
            f = fm.Rbar(fm.Y(a), fm.Or(b, c))
        else:
            f = fm.G(fm.Implies(fm.And(fm.Not(a), fm.X(a)), fm.X(fm.Rbar(fm.Not(a), b))))
        for _ in range(4):
            check_sound_and_safety_complete(f, random_lasso(rng))


# ---- exactness by enumeration: 2 atoms, continuations u' v'^ω with |u'| <= 2, |v'| <= 2

SMALL = ("a", "b")
LETTERS = [dict(zip(SMALL, bits, strict=True))
           for bits in itertools.product((False, True), repeat=2)]
WORDS = [list(w) for n in range(3) for w in itertools.product(LETTERS, repeat=n)]
LOOPS = [list(w) for n in (1, 2) for w in itertools.product(LETTERS, repeat=n)]


@slow_when_full
def test_exactness_by_enumeration() -> None:
    rng = random.Random("exactness")
    n_formulas = 2000 if FULL else 50
    for _ in range(n_formulas):
        f = random_formula(rng, WITH_PAST, rng.randint(2, 4), SMALL)
        auto = automaton_of(f)
        for prefix in WORDS[:5]:  # prefixes of length 0 and 1
            state = auto.run([letter_mask(auto.atoms, x) for x in prefix])
            verdict = auto.verdicts[state]
            truths = {holds(f, Lasso(prefix + u, v)) for u in WORDS for v in LOOPS}
            expected = (Verdict.PENDING if truths == {True, False}
                        else Verdict.SATISFIED if truths == {True} else Verdict.VIOLATED)
            # enumeration can miss a long witness; it can never invent one
            if verdict is Verdict.PENDING:
                assert truths == {True, False}, f"{f} after {prefix}: pending, but every " \
                    f"enumerated continuation is {truths}"
            else:
                assert verdict is expected, f"{f} after {prefix}: {verdict}, enum {truths}"
