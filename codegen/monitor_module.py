"""Standalone Python monitor modules from a spec (`hprl-ltl compile`).

The module is built from the machine the library monitors with (`machine_of`): each
property's minimal automaton, or, where the property is a conjunction whose verdict is
exactly that of a product (`hprl.monitors.product`), one automaton per part and a class
that steps them all and combines their verdicts. A part's `step(<signals>)` evaluates its
atoms inline: up to 8 atoms one lookup in a flat transition tuple, above that the state's
decision diagram as nested conditionals. It runs without hprl at a few million steps per
second. A part the construction cannot build within `max_states` (one the library would
monitor on the fly) is refused with the reason. The output depends only on the spec (no
time stamps), so it is byte-for-byte reproducible.
"""

from __future__ import annotations

import re
from pathlib import Path

from hprl.ltl.formula import Formula
from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Spec
from hprl.monitors import (
    DEFAULT_MAX_STATES,
    Automaton,
    DecisionDiagram,
    StateLimitError,
    automaton_of,
)
from hprl.monitors.automaton import DENSE_ATOMS
from hprl.monitors.monitor import product_parts
from hprl.monitors.signals import signals_used

from .emit import CodegenError, identifier, source_of

_PY_TYPE = {"bool": "bool", "int": "int", "float": "float", "enum": "str"}


def module_name(spec: Spec) -> str:
    """`<spec file stem>_monitor`, with anything but [A-Za-z0-9_] replaced by `_`
    (`formula_monitor` for the command lines' `-f`, `stdin_monitor` for `-`)."""
    stem = {"-f": "formula", "-": "stdin"}.get(spec.file) or re.sub(
        r"[^A-Za-z0-9_]", "_", Path(spec.file).stem) or "spec"
    if not stem[0].isalpha():
        stem = f"spec_{stem}"
    return f"{stem}_monitor"


def _tuple(items: list[str], indent: str = "    ", width: int = 96) -> str:
    """A tuple literal wrapped at `width` columns."""
    if not items:
        return "()"
    lines, line = [], indent
    for item in items:
        if len(line) + len(item) + 2 > width and line.strip():
            lines.append(line.rstrip())
            line = indent
        line += item + ", "
    lines.append(line.rstrip())
    return "(\n" + "\n".join(lines) + "\n)"


Part = tuple[Formula, Automaton]


def _signature(spec: Spec, formula: Formula) -> tuple[list[str], str, str]:
    """The signals a formula reads, its `step` parameters, and its `step_row` arguments."""
    params = signals_used(spec, [formula])
    for p in params:
        identifier(p)
    signature = "".join(f", {p}: {_PY_TYPE[spec.signals[p].type.kind]}" for p in params)
    return params, signature, ", ".join(f"row[{p!r}]" for p in params)


def _property_source(spec: Spec, name: str, parts: list[Part], emit: Interpreter[str]) -> str:
    cls = identifier(name)
    if len(parts) == 1:
        return _automaton_source(spec, cls, f"Monitor of property {name!r}", parts[0], emit)
    prop = spec.properties[name]
    params, signature, row_args = _signature(spec, prop.formula)
    atoms = tuple(sorted({a for _, auto in parts for a in auto.atoms}))
    k = len(parts)
    sources = [_automaton_source(spec, f"_{cls}_{i}", f"Part {i} of property {name!r}",
                                 part, emit) for i, part in enumerate(parts)]
    calls = []
    for i, (f, _) in enumerate(parts):
        args = ", ".join(signals_used(spec, [f]))
        calls.append(f"self._{i}.step({args})")
    init = "\n".join(f"        self._{i} = _{cls}_{i}()" for i in range(k))
    reset = "\n".join(f"        self._{i}.reset()" for i in range(k))
    verdicts = ", ".join(f"self._{i}.verdict" for i in range(k))
    steps = ",\n                         ".join(calls)
    return "".join(sources) + f'''

class {cls}:
    """Monitor of property {name!r}: the product of its {k} parts' monitors, whose
    verdicts combine exactly (violated if a part is, satisfied if all are)."""

    FORMULA = {str(prop.formula)!r}
    ATOMS = {atoms!r}
    SIGNALS = {tuple(params)!r}
    __slots__ = {tuple(f"_{i}" for i in range(k))!r}

    def __init__(self) -> None:
{init}

    def reset(self) -> None:
{reset}

    @property
    def verdict(self) -> str:
        return _combine(({verdicts},))

    def step(self{signature}) -> str:
        return _combine(({steps},))

    def step_row(self, row: dict[str, object]) -> str:
        return self.step({row_args})  # type: ignore[arg-type]
'''


def _automaton_source(spec: Spec, cls: str, doc: str, part: Part,
                      emit: Interpreter[str]) -> str:
    formula, auto = part
    params, signature, row_args = _signature(spec, formula)
    verdict_names = [v.name for v in auto.verdicts]
    n = len(auto.atoms)
    atom_src = []
    for key in auto.atoms:
        atom = next(a for a in formula.atoms() if a.atom_key == key)
        atom_src.append(emit.formula(atom))
    if n <= DENSE_ATOMS:
        flat = [str(t) for row in auto.transitions for t in row]
        terms = [src if i == 0 else f"({src} << {i})" for i, src in enumerate(atom_src)]
        index = " + ".join(["self.state", *terms])
        tables = f"""
# `state` holds the current state shifted left by the number of atoms ({n}), so that one
# addition of the letter bits indexes the flat transition table
_NEXT_{cls} = tuple(t << {n} for t in {_tuple(flat)})
_VERDICT_{cls} = tuple(v for v in {_tuple(verdict_names)} for _ in range({1 << n}))
"""
        step = f"""    def step(self{signature}, _next: tuple[int, ...] = _NEXT_{cls},
             _verdict: tuple[str, ...] = _VERDICT_{cls}) -> str:
        s = self.state = _next[{index}]
        return _verdict[s]"""
    else:
        tables = f"""
# {n} atoms: each state's successor is found by a decision diagram over the atoms, emitted
# as nested conditionals (only the atoms that matter in that state are evaluated)
_VERDICT_{cls} = {_tuple(verdict_names)}
"""
        body = _dispatch(auto, atom_src, 0, auto.num_states, "        ")
        step = f"""    def step(self{signature}, _verdict: tuple[str, ...] = _VERDICT_{cls}) -> str:
        s = self.state
{body}
        self.state = s
        return _verdict[s]"""
    return f'''
{tables}

class {cls}:
    """{doc}; `FORMULA` is its text, `ATOMS` its letter bits."""

    FORMULA = {str(formula)!r}
    ATOMS = {auto.atoms!r}
    SIGNALS = {tuple(params)!r}
    __slots__ = ("state",)

    def __init__(self) -> None:
        self.state = 0

    def reset(self) -> None:
        self.state = 0

    @property
    def verdict(self) -> str:
        return _VERDICT_{cls}[self.state]

{step}

    def step_row(self, row: dict[str, object]) -> str:
        return self.step({row_args})  # type: ignore[arg-type]
'''


def _dispatch(auto: Automaton, atom_src: list[str], lo: int, hi: int, indent: str) -> str:
    """States lo..hi-1 by bisection on `s`, each state's decision diagram at the leaves."""
    if hi - lo == 1:
        return _decide(auto.decisions, auto.decisions.roots[lo], atom_src, indent)
    mid = (lo + hi) // 2
    return (f"{indent}if s < {mid}:\n{_dispatch(auto, atom_src, lo, mid, indent + '    ')}\n"
            f"{indent}else:\n{_dispatch(auto, atom_src, mid, hi, indent + '    ')}")


def _decide(dd: DecisionDiagram, ref: int, atom_src: list[str], indent: str) -> str:
    if ref < 0:
        return f"{indent}s = {~ref}"
    deeper = indent + "    "
    return (f"{indent}if {atom_src[dd.var[ref]]}:\n{_decide(dd, dd.hi[ref], atom_src, deeper)}\n"
            f"{indent}else:\n{_decide(dd, dd.lo[ref], atom_src, deeper)}")


def generate(spec: Spec, max_states: int = DEFAULT_MAX_STATES) -> dict[str, str]:
    """File name -> content: the module and one DOT file per property."""
    mod = module_name(spec)
    emit = source_of(spec)
    if not re.fullmatch(r"[0-9a-f]{64}", spec.sha256):
        raise CodegenError("spec has no sha256")
    machines = {name: _parts(name, p.formula, max_states)
                for name, p in spec.properties.items()}
    signals = [identifier(s) for s in spec.signals]
    head = f'''"""Exact LTL3 runtime monitors for the properties of a spec, generated by
`hprl-ltl compile` from a spec file with sha256 {spec.sha256}.

Standalone: needs no hprl at run time. Each property class steps a minimal deterministic
automaton; `step(<signals it reads>)` (or `step_row(row)`) returns VIOLATED, SATISFIED or
PENDING for the prefix read so far. Do not edit; regenerate from the spec.
"""

from __future__ import annotations

VIOLATED = "violated"
SATISFIED = "satisfied"
PENDING = "pending"
SOURCE_SHA256 = {spec.sha256!r}
SIGNALS = {_tuple([repr(s) for s in signals])}
'''
    if any(len(parts) > 1 for parts in machines.values()):
        head += _COMBINE
    body = "".join(_property_source(spec, name, parts, emit)
                   for name, parts in machines.items())
    names = ", ".join(f"{n!r}: {n}" for n in machines)
    tail = f'''

PROPERTIES = {{{names}}}


def monitors() -> dict[str, object]:
    """A fresh monitor for every property."""
    return {{name: cls() for name, cls in PROPERTIES.items()}}
'''
    files = {f"{mod}.py": head + body + tail}
    for name, parts in machines.items():  # a product: one graph per part, in one file
        files[f"{mod}.{name}.dot"] = "".join(
            auto.to_dot(name if len(parts) == 1 else f"{name}_{i}")
            for i, (_, auto) in enumerate(parts))
    return files


def _parts(name: str, formula: Formula, max_states: int) -> list[Part]:
    """The property's parts (one: the whole formula) with their minimal automata."""
    parts = product_parts(formula, max_states)
    out = []
    for i, f in enumerate(parts):
        try:
            out.append((f, automaton_of(f, max_states)))
        except StateLimitError as err:
            which = f" (part {i} of {len(parts)}: {f})" if len(parts) > 1 else ""
            raise CodegenError(f"property {name!r}{which}: {err}; a generated module needs "
                               "the whole automaton (raise --max-states)") from None
    return out


_COMBINE = '''

def _combine(verdicts: tuple[str, ...]) -> str:
    """The verdict of a product property from its parts' verdicts."""
    if VIOLATED in verdicts:
        return VIOLATED
    return SATISFIED if all(v == SATISFIED for v in verdicts) else PENDING
'''
