"""Deterministic LTL3 monitors: emptiness on the tableau × past-tracker product, subset
construction over real letters, Moore minimisation (Bauer, Leucker, Schallhart 2011).

A product node is (tableau state, past carries). It is *alive* when some infinite
continuation is accepted from it: it reaches a strongly connected component that has an
internal edge and sees every Büchi mark. A monitor state is (past carries, alive states of
φ, alive states of ¬φ); φ's set empty means every continuation violates φ (`violated`),
¬φ's empty means every continuation satisfies it (`satisfied`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from hprl.ltl.formula import Formula, Not

from .tableau import Tableau, build_tableau, core

MAX_ATOMS = 16


class Verdict(StrEnum):
    """The LTL3 verdict of a finite prefix."""

    VIOLATED = "violated"
    SATISFIED = "satisfied"
    PENDING = "pending"


@dataclass(frozen=True)
class Automaton:
    """A minimal deterministic Moore machine over letters = bitmasks of `atoms`.

    `transitions[s][letter]` is the successor of state `s`; bit i of `letter` is the value
    of `atoms[i]`. States are numbered breadth-first from `initial` (= 0), so the object is
    canonical for the formula's language. Plain tuples: codegen and shields reuse it.
    """

    formula: str
    atoms: tuple[str, ...]
    initial: int
    transitions: tuple[tuple[int, ...], ...]
    verdicts: tuple[Verdict, ...]

    @property
    def num_states(self) -> int:
        return len(self.transitions)

    def run(self, letters: list[int], state: int | None = None) -> int:
        """The state reached after reading `letters` from `state` (default: initial)."""
        s = self.initial if state is None else state
        for letter in letters:
            s = self.transitions[s][letter]
        return s

    def to_dot(self, name: str = "monitor") -> str:
        """Graphviz text; edge labels are cube covers of the letter sets."""
        lines = [f"digraph {_dot_id(name)} {{", "  rankdir=LR;",
                 f"  label={_dot_str(self.formula)};"]
        colour = {Verdict.VIOLATED: "red", Verdict.SATISFIED: "green", Verdict.PENDING: "black"}
        lines.append('  init [shape=point]; init -> s0;')
        for s, v in enumerate(self.verdicts):
            lines.append(f'  s{s} [shape=box, color={colour[v]}, label="{s}: {v.value}"];')
        for s, row in enumerate(self.transitions):
            targets: dict[int, list[int]] = {}
            for letter, t in enumerate(row):
                targets.setdefault(t, []).append(letter)
            for t, letters in sorted(targets.items()):
                label = cube_label(letters, self.atoms)
                lines.append(f"  s{s} -> s{t} [label={_dot_str(label)}];")
        lines.append("}")
        return "\n".join(lines) + "\n"


def _dot_id(name: str) -> str:
    return name if name.isidentifier() else _dot_str(name)


def _dot_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def cube_label(letters: list[int], atoms: tuple[str, ...]) -> str:
    """A readable boolean cover of a letter set (merged cubes, greedily chosen)."""
    n = len(atoms)
    full = (1 << n) - 1
    if len(letters) == 1 << n:
        return "true"
    cubes = {(letter, full) for letter in letters}  # (values, care mask)
    primes: set[tuple[int, int]] = set()
    while cubes:
        merged: set[tuple[int, int]] = set()
        used: set[tuple[int, int]] = set()
        for v, care in cubes:
            for i in range(n):
                bit = 1 << i
                if care & bit and not v & bit and (v | bit, care) in cubes:
                    merged.add((v, care & ~bit))
                    used.update({(v, care), (v | bit, care)})
        primes |= cubes - used
        cubes = merged
    todo, chosen = set(letters), []
    for v, care in sorted(primes, key=lambda c: (bin(c[1]).count("1"), c)):
        covered = {x for x in todo if x & care == v}
        if covered:
            chosen.append((v, care))
            todo -= covered
    terms = []
    for v, care in sorted(chosen):
        lits = [a if v >> i & 1 else f"!{a}" for i, a in enumerate(atoms) if care >> i & 1]
        terms.append(" & ".join(lits) if lits else "true")
    return " | ".join(terms)


def build_automaton(f: Formula) -> Automaton:
    """The minimal LTL3 monitor of `f`; atoms are read by their `atom_key`."""
    atoms = tuple(sorted({a.atom_key for a in f.atoms()}))
    if len(atoms) > MAX_ATOMS:
        raise ValueError(f"{len(atoms)} atoms: monitors take at most {MAX_ATOMS}")
    tab = build_tableau((core(f), core(Not(f))), atoms)
    alive = _alive(tab)
    table, verdicts = _minimise(*_determinise(tab, alive))
    return Automaton(str(f), atoms, 0, table, verdicts)


def _successors(tab: Tableau, node: tuple[int, int]) -> dict[tuple[int, int], int]:
    """Product edges out of (state, carries), with the union of their marks."""
    q, bits = node
    tracker = tab.tracker
    free_atoms = tracker.atom_mask
    out: dict[tuple[int, int], int] = {}
    for e in tab.edges[q]:
        if not tracker.outputs:
            out[(e.target, 0)] = out.get((e.target, 0), 0) | e.marks
            continue
        base = e.pos & free_atoms
        free = free_atoms & ~(e.pos | e.neg)
        sub = free
        while True:  # every assignment of the past-relevant atoms the cube allows
            values, nbits = tracker.step(bits, base | sub)
            if values & e.ppos == e.ppos and not values & e.pneg:
                key = (e.target, nbits)
                out[key] = out.get(key, 0) | e.marks
            if not sub:
                break
            sub = (sub - 1) & free
    return out


def _alive(tab: Tableau) -> set[tuple[int, int]]:
    """Product nodes with a non-empty language (iterative Tarjan, sinks first)."""
    roots = [(q, tab.tracker.initial) for q in tab.initials]
    graph: dict[tuple[int, int], dict[tuple[int, int], int]] = {}
    queue = deque(roots)
    while queue:
        node = queue.popleft()
        if node in graph:
            continue
        graph[node] = succ = _successors(tab, node)
        queue.extend(t for t in succ if t not in graph)

    index: dict[tuple[int, int], int] = {}
    low: dict[tuple[int, int], int] = {}
    on_stack: set[tuple[int, int]] = set()
    stack: list[tuple[int, int]] = []
    alive: set[tuple[int, int]] = set()
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, it = work[-1]
            advanced = False
            for t in it:
                if t not in index:
                    index[t] = low[t] = counter
                    counter += 1
                    stack.append(t)
                    on_stack.add(t)
                    work.append((t, iter(graph[t])))
                    advanced = True
                    break
                if t in on_stack:
                    low[node] = min(low[node], index[t])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                scc: set[tuple[int, int]] = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.add(w)
                    if w == node:
                        break
                marks, internal, exits = 0, False, False
                for v in scc:
                    for t, m in graph[v].items():
                        if t in scc:
                            internal = True
                            marks |= m
                        elif t in alive:
                            exits = True
                if exits or (internal and marks == tab.all_marks):
                    alive |= scc
    return alive


def _determinise(
    tab: Tableau, alive: set[tuple[int, int]]
) -> tuple[list[list[int]], list[Verdict]]:
    """Subset construction over real letters, keeping only alive tableau states.

    Vectorised over the letters: for each monitor state, a (letters × tableau states)
    boolean matrix of successors per half (φ, ¬φ), one numpy expression per edge; equal
    rows (with equal past carries) are the same successor."""
    tracker = tab.tracker
    n_states = len(tab.edges)
    letters = np.arange(1 << len(tab.atoms), dtype=np.int64)
    phi0, neg0 = tab.initials
    bits0 = tracker.initial
    start = (bits0, frozenset({phi0} & {q for q, b in alive if b == bits0}),
             frozenset({neg0} & {q for q, b in alive if b == bits0}))
    index = {start: 0}
    keys = [start]
    trans: list[list[int]] = []
    while len(trans) < len(keys):
        bits, phi, neg = keys[len(trans)]
        steps = [tracker.step(bits, int(x)) for x in letters] if tracker.outputs else []
        values = np.array([v for v, _ in steps] or [0], dtype=np.int64)
        nbits = np.array([b for _, b in steps] or [0], dtype=np.int64)
        carries, carry_of = np.unique(nbits, return_inverse=True)
        succ = np.zeros((len(letters), 2 * n_states), dtype=bool)
        for half, group in enumerate((phi, neg)):
            for q in group:
                for e in tab.edges[q]:
                    ok = ((letters & e.pos) == e.pos) & ((letters & e.neg) == 0)
                    if e.ppos or e.pneg:
                        ok &= ((values & e.ppos) == e.ppos) & ((values & e.pneg) == 0)
                    live = np.array([(e.target, int(c)) in alive for c in carries])
                    ok &= live[carry_of]
                    succ[:, half * n_states + e.target] |= ok
        rows = np.concatenate(
            [np.broadcast_to(carry_of, len(letters))[:, None].astype(np.uint32).view(np.uint8),
             np.packbits(succ, axis=1)], axis=1)
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        targets = []
        for letter in first.tolist():
            row = succ[letter]
            key = (int(carries[carry_of[letter] if tracker.outputs else 0]),
                   frozenset(np.flatnonzero(row[:n_states]).tolist()),
                   frozenset(np.flatnonzero(row[n_states:]).tolist()))
            if key not in index:
                index[key] = len(keys)
                keys.append(key)
            targets.append(index[key])
        trans.append([targets[i] for i in inverse.ravel().tolist()])
    verdicts = [
        Verdict.VIOLATED if not phi else Verdict.SATISFIED if not neg else Verdict.PENDING
        for _, phi, neg in keys
    ]
    return trans, verdicts


def _minimise(
    trans: list[list[int]], verdicts: list[Verdict]
) -> tuple[tuple[tuple[int, ...], ...], tuple[Verdict, ...]]:
    """Moore partition refinement, then breadth-first renumbering from state 0."""
    order = {v: i for i, v in enumerate(Verdict)}
    block = [order[v] for v in verdicts]
    n_blocks = len(set(block))
    while True:
        sigs: dict[tuple[int, ...], int] = {}
        new = [sigs.setdefault((block[s], *(block[t] for t in row)), len(sigs))
               for s, row in enumerate(trans)]
        block = new
        if len(sigs) == n_blocks:
            break
        n_blocks = len(sigs)
    number = {block[0]: 0}
    queue = deque([0])
    rep = {block[0]: 0}
    while queue:
        s = queue.popleft()
        for t in trans[s]:
            b = block[t]
            if b not in number:
                number[b] = len(number)
                rep[b] = t
                queue.append(t)
    by_number = sorted(number, key=number.__getitem__)
    table = tuple(tuple(number[block[t]] for t in trans[rep[b]]) for b in by_number)
    return table, tuple(verdicts[rep[b]] for b in by_number)
