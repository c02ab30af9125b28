"""A dense reference construction of the LTL3 monitor, for differential tests only.

Letter by letter, exactly what the symbolic construction avoids: the product with the
past tracker stepped on every letter, emptiness by plain reachability of accepting
cycles, full subsets (no subsumption), Moore minimisation on letter rows, breadth-first
numbering in letter order. Slow (2^n per state) and obviously right on small alphabets.
"""

from __future__ import annotations

from hprl.ltl.formula import Formula, Not
from hprl.monitors import Verdict
from hprl.monitors.tableau import build_tableau, core

Table = tuple[tuple[tuple[int, ...], ...], tuple[Verdict, ...]]


def dense_monitor(f: Formula) -> Table:
    atoms = tuple(sorted({a.atom_key for a in f.atoms()}))
    tab = build_tableau((core(f), core(Not(f))), atoms)
    letters = range(1 << len(atoms))

    def succ(node: tuple[int, int]) -> dict[tuple[int, int], int]:
        q, bits = node
        out: dict[tuple[int, int], int] = {}
        for x in letters:
            values, nb = tab.tracker.step(bits, x)
            for e in tab.edges(q):
                if x & (e.pos | e.neg) == e.pos and values & (e.ppos | e.pneg) == e.ppos:
                    out[(e.target, nb)] = out.get((e.target, nb), 0) | e.marks
        return out

    graph: dict[tuple[int, int], dict[tuple[int, int], int]] = {}
    todo = [(q, tab.tracker.initial) for q in tab.initials]
    while todo:
        node = todo.pop()
        if node not in graph:
            graph[node] = succ(node)
            todo.extend(graph[node])

    def reach(node: tuple[int, int]) -> set[tuple[int, int]]:
        seen, stack = {node}, [node]
        while stack:
            for t in graph[stack.pop()]:
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return seen

    reaches = {v: reach(v) for v in graph}
    # v lies on an accepting cycle iff the nodes that reach v back and that v reaches (its
    # SCC) have internal edges carrying every mark
    accepting = set()
    for v in graph:
        scc = {u for u in reaches[v] if v in reaches[u]}
        marks = 0
        cyclic = False
        for u in scc:
            for t, m in graph[u].items():
                if t in scc:
                    cyclic = True
                    marks |= m
        if cyclic and marks == tab.all_marks:
            accepting.add(v)
    alive = {v for v in graph if reaches[v] & accepting}

    start = (tab.tracker.initial,
             frozenset(q for q in tab.initials[:1] if (q, tab.tracker.initial) in alive),
             frozenset(q for q in tab.initials[1:] if (q, tab.tracker.initial) in alive))
    keys = [start]
    index = {start: 0}
    rows: list[list[int]] = []
    while len(rows) < len(keys):
        bits, phi, neg = keys[len(rows)]
        row = []
        for x in letters:
            values, nb = tab.tracker.step(bits, x)
            halves = []
            for group in (phi, neg):
                halves.append(frozenset(
                    e.target for q in group for e in tab.edges(q)
                    if x & (e.pos | e.neg) == e.pos and values & (e.ppos | e.pneg) == e.ppos
                    and (e.target, nb) in alive))
            key = (nb, halves[0], halves[1])
            if key not in index:
                index[key] = len(keys)
                keys.append(key)
            row.append(index[key])
        rows.append(row)
    verdicts = [Verdict.VIOLATED if not p else Verdict.SATISFIED if not n else Verdict.PENDING
                for _, p, n in keys]
    block = [list(Verdict).index(v) for v in verdicts]
    while True:
        sigs: dict[tuple[int, ...], int] = {}
        new = [sigs.setdefault((block[s], *(block[t] for t in row)), len(sigs))
               for s, row in enumerate(rows)]
        if len(set(new)) == len(set(block)):
            break
        block = new
    number = {block[0]: 0}
    rep = {block[0]: 0}
    queue = [0]
    for s in queue:
        for t in rows[s]:
            if block[t] not in number:
                number[block[t]] = len(number)
                rep[block[t]] = t
                queue.append(t)
    order = sorted(number, key=number.__getitem__)
    table = tuple(tuple(number[block[t]] for t in rows[rep[b]]) for b in order)
    return table, tuple(verdicts[rep[b]] for b in order)
