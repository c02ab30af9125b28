"""Conjunctions whose conjuncts share atoms, and specs that `hprl-ltl compile` must never
hang on, for the tests and `benchmarks/bench_symbolic.py` (no hprl import: the benchmark
also runs them on an older checkout's code)."""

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


def nested_until(k: int) -> str:
    """`a U (b U (c U ...))`, k times `U` over three atoms."""
    f = "abc"[k % 3]
    for i in range(k):
        f = f"{'abc'[i % 3]} U ({f})"
    return f


SPECS = {  # name: (atoms, formula): specs `hprl-ltl compile` must compile or refuse fast
    "gf": (12, " & ".join(f"G F b{i}" for i in range(12))),
    "fu": (12, " U ".join(f"F b{i}" for i in range(12))),
    "nested": (3, nested_until(30)),
    "since": (12, "G(" + " & ".join(f"(b{i} S b{(i + 1) % 12})" for i in range(12)) + ")"),
    "next16": (16, family("next", 16).replace("p", "b")),
    "until16": (16, family("until", 16).replace("p", "b")),
}


def spec_text(atoms: int, formula: str) -> str:
    """A spec declaring b0..b{atoms-1} (or a, b, c) and one property `p`."""
    names = [f"b{i}" for i in range(atoms)] if atoms != 3 else ["a", "b", "c"]
    return "".join(f"signal {n} : bool\n" for n in names) + f"property p : {formula}\n"
