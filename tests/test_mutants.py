"""Mutants of a generated shield: every operator applies, each mutant is one edit at the
node it names, and a module that is not a generated shield is refused."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from hprl.mutants import OPERATORS, is_generated_shield, mutants, outdated

ROOT = Path(__file__).resolve().parent.parent
SOURCE = (ROOT / "proofs" / "generated" / "driving_shield.py").read_text(encoding="utf-8")


def test_each_operator_yields_mutants_that_parse_and_differ_in_one_place() -> None:
    found = mutants(SOURCE)
    assert {m.operator for m in found} == set(OPERATORS)
    assert len({m.source for m in found}) == len(found)  # no duplicates
    before = SOURCE.splitlines()
    for m in found:
        ast.parse(m.source)
        after = m.source.splitlines()
        if m.operator == "drop-override" and not m.description.startswith("met:"):
            # the branch's lines deleted, nothing else (an obligation of `met` is one edit)
            k = m.line - 1
            assert after[:k] == before[:k] and after[k:] == before[k + 2:], m.description
            continue
        differ = [i + 1 for i, (a, b) in enumerate(zip(before, after, strict=True)) if a != b]
        if m.operator in ("weaken-winning", "constant-predicate"):
            # one expression made a constant, in as many lines as it had
            assert differ == list(range(m.line, m.line + len(differ))), (m.description, differ)
            continue
        assert differ[0] == m.line and len(differ) <= 2, (m.description, differ)
        if len(differ) == 2:  # a swapped table: two edges of one state
            assert m.operator == "swap-table", m.description


def test_mutant_edits_are_the_ones_described() -> None:
    by = {(m.operator, m.description): m for m in mutants(SOURCE)}
    flip = by[("flip-comparison", "atom_2: o.dist_lead >= 15.0 -> o.dist_lead > 15.0")]
    assert "return (o.dist_lead > 15.0)" in flip.source and flip.method == "atom_2"
    shift = by[("shift-threshold", "atom_2: 15.0 -> 15.5")]
    assert "return (o.dist_lead >= 15.5)" in shift.source
    repair = by[("repair-constant", "r1 field 1: 1.0 -> 1.5")]
    assert "r1 = Control(0.0, 1.5, 0.0)" in repair.source
    drop = by[("drop-override", "delete the branch returning r0")]
    assert "if met(s, o, r0):" not in drop.source and "r0 = Control" in drop.source
    assert drop.method == "repair" and repair.method == "repair"
    obligation = by[("drop-override", "met: drop the obligation "
                     "not (s.red_light == 1 and atom_6(o)) or atom_7(c)")]
    assert "return ((True)\n" in obligation.source
    stronger = by[("strengthen-precondition", "check_functional_safety: also require atom_2(o)")]
    assert "proposed.steer <= 1.0 and atom_2(o))\n    Ensures(" in stronger.source
    assert stronger.method == "check_functional_safety"
    initial = by[("strengthen-precondition",
                  "check_functional_safety: also require s.lon_distance == 0")]
    assert "proposed.steer <= 1.0 and s.lon_distance == 0)\n" in initial.source
    weak = by[("weaken-winning", "winning: return True")]
    assert "def winning(" in weak.source and "    return ((True\n\n\n\n))\n" in weak.source
    never = by[("constant-predicate", "allowed: return False")]
    assert "def allowed(" in never.source and "    return ((False\n" in never.source


def test_only_generated_shields_are_mutated() -> None:
    contracts = (ROOT / "proofs" / "generated" / "driving_contracts.py").read_text()
    assert is_generated_shield(SOURCE) and not is_generated_shield(contracts)
    with pytest.raises(ValueError, match="not a generated shield"):
        mutants(contracts)
    earlier = SOURCE.replace("repair(", "choose(")  # an earlier generator's shape
    assert is_generated_shield(earlier) and outdated(earlier) == "no repair()"
    assert outdated(SOURCE) is None
    with pytest.raises(ValueError, match=r"not a generated shield: no repair\(\)"):
        mutants(earlier)
