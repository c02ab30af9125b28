"""Conjunctions whose conjuncts share atoms, for the tests and `benchmarks/bench_symbolic.py`
(no hprl import: the benchmark also runs them on an older checkout's code)."""

from __future__ import annotations


def family(kind: str, n: int) -> str:
    """The conjunctions over shared atoms p0..p{n-1} of the benchmarks."""
    pairs = [(f"p{i}", f"p{i + 1}") for i in range(n - 1)]
    form = {"next": "G({0} -> X {1})", "until": "G({0} -> ({0} U {1}))",
            "release": "G({0} -> ({1} R {0}))", "past": "G({1} -> ({1} S {0}))",
            "negated": "G({0} -> X !{1})"}
    if kind == "mixed":
        forms = list(form.values())
        return " & ".join(forms[i % len(forms)].format(a, b) for i, (a, b) in enumerate(pairs))
    return " & ".join(form[kind].format(a, b) for a, b in pairs)
