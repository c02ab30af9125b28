"""The shield as a Nagini-annotated module (`hprl-ltl compile --shield`).

One module holds, for the spec's properties: frozen `Observation`/`Control`/`State`/`Step`
dataclasses, each atom as a `@Pure` function of the observation or of the control, each
monitor's transition as a `@Pure` function, the joint winning region as a `@Pure`
predicate, lemma methods (`table_<p>`: the transition is the automaton's table), the
repair chain `repair`, and `check_functional_safety(s, o, proposed)` in the shape of the
paper's Algorithm 1. Its contracts, proved by `hprl-verify`, say:

- the inductive invariant: the monitors winning before the step are winning after it
  (with the initial state winning: no shielded run ever violates a property);
- per property, the paper's `Implies(obligation, required control)`, over the inputs and
  the monitor state, with atoms written out from the spec;
- least interference: a control variable that no active obligation constrains is sent as
  proposed, and with no active obligation the proposed control itself is returned;
- the state returned is every monitor's transition on the control returned, and the
  control sent lies in the declared ranges.

The repair tries candidates in a fixed order, fewest controls changed first
(`shield.repairs`), and returns the first that keeps every monitor winning; the proof
shows the last one always does. `hprl-verify --mutants`
checks that each of these contracts is load-bearing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from hprl.codegen.emit import (
    CONTRACTS_COMMAND,
    SHIELD_COMMAND,
    CodegenError,
    PythonSource,
    generated_by,
    identifier,
)
from hprl.codegen.monitor_module import module_name
from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Spec
from hprl.monitors import Automaton, Verdict
from hprl.monitors.construction import DEFAULT_MAX_STATES
from hprl.monitors.guards import Guard
from hprl.monitors.signals import signals_used

from .atoms import ShieldError
from .game import Game, Obligation, solve
from .repairs import repairs as candidates

_TYPES = {"bool": "bool", "int": "int", "float": "float", "enum": "int"}
INITIAL, NEXT = "initial_step", "next_step"  # the entry's runs (`_ShieldModule.runs`)


class NaginiSource(PythonSource):
    """Python source in the subset Nagini proves: signals as fields of the observation
    (`o`) or of the control (`control`: `c`, or e.g. `Result()[1]` in a contract), enum
    members as their indices, `abs` as a conditional."""

    def __init__(self, spec: Spec, control: str = "c") -> None:
        self.spec = spec
        self.control = control
        self._member = {m: i for s in spec.signals.values() for i, m in enumerate(s.type.members)}

    def signal(self, name: str) -> str:
        owner = self.control if self.spec.signals[name].is_control else "o"
        return f"{owner}.{identifier(name)}"

    def member(self, name: str) -> str:
        return repr(self._member[name])

    def absolute(self, a: str) -> str:
        return f"({a} if {a} >= 0 else -{a})"

    def number(self, value: int | float) -> str:
        text = super().number(value)
        return text if isinstance(value, int) or "e" not in text else repr(float(value))


class _Parts:
    """The pieces the shield and the contract stubs share: dataclasses, atoms as `@Pure`
    functions, and each monitor's transition as a `@Pure` function."""

    def __init__(self, spec: Spec, game: Game) -> None:
        self.spec = spec
        self.game = game
        self.walk = Interpreter(NaginiSource(spec), spec.signals, spec.consts, spec.props)
        self.props = [identifier(p) for p in game.properties]
        self.ctrl_set = set(game.ctrl.atoms)
        self.atom_fn = {key: f"atom_{i}" for i, key in enumerate(game.atoms)}
        self.formulas = {a.atom_key: a for p in spec.properties.values()
                         for a in p.formula.atoms()}
        for key in game.atoms:
            if key not in set(game.obs.atoms) | self.ctrl_set:
                raise CodegenError(f"atom {key!r} is neither an observation nor a control atom")

    def header(self, what: str, command: str, use: str, imports: str) -> list[str]:
        return [f'"""{what}, {generated_by(command)} from a',
                f"spec file with sha256 {self.spec.sha256}.", "", use, '"""', "",
                "from dataclasses import dataclass", "",
                f"from nagini_contracts.contracts import {imports}", "", ""]

    def dataclasses(self) -> list[str]:
        lines = []
        for cls, sigs in (("Observation", self.spec.observations),
                          ("Control", self.spec.controls)):
            lines += ["@dataclass(frozen=True)", f"class {cls}:"]
            lines += [f"    {identifier(n)}: {_TYPES[s.type.kind]}" for n, s in sigs.items()]
            lines += ["", ""]
        lines += ["@dataclass(frozen=True)", "class State:"]
        lines += [f"    {p}: int" for p in self.props]
        return [*lines, "", ""]

    def atoms(self) -> list[str]:
        lines = []
        for key in self.game.atoms:
            arg = "c: Control" if key in self.ctrl_set else "o: Observation"
            lines += ["@Pure", f"def {self.atom_fn[key]}({arg}) -> bool:",
                      f"    # {key}".replace("\n", " "),
                      f"    return {self.walk.formula(self.formulas[key])}", "", ""]
        return lines

    def call(self, key: str) -> str:
        return f"{self.atom_fn[key]}({'c' if key in self.ctrl_set else 'o'})"

    def guard(self, auto: Automaton, guard: Guard) -> str:
        return " or ".join(
            "(" + " and ".join([self.call(a) if pos >> i & 1 else f"not {self.call(a)}"
                                for i, a in enumerate(auto.atoms)
                                if (pos | neg) >> i & 1] or ["True"]) + ")"
            for pos, neg in guard)

    def inline(self, key: str, control: str) -> str:
        """Atom `key` written out from the spec (not through its `atom_<i>` function), its
        controls read from `control`: contracts that restate the spec independently of
        the functions they check."""
        walk = Interpreter(NaginiSource(self.spec, control), self.spec.signals,
                           self.spec.consts, self.spec.props)
        return walk.formula(self.formulas[key])

    def table(self, p: str, auto: Automaton, value: str) -> list[str]:
        """The automaton's edges as postconditions on `value`, the successor: a wrong entry
        of `next_<p>` fails their proof. Each is "not in `s`, or its guard false, or the
        successor is `t`": Silicon checks a disjunction as one term where it branches on an
        `Implies` and carries both branches through the contracts after it (the shield's
        proofs take ~20% less time, docs/verify.md); the paper's `Implies` stays for the
        obligations."""
        def edge(s: int, guard: Guard, t: int) -> str:
            text = self.guard(auto, guard)  # "(...)", or "(...) or (...)" for several
            negated = f"not {text}" if len(guard) == 1 else f"not ({text})"
            cases = [f"s != {s}", *([] if text == "(True)" else [negated])]
            return f"    Ensures({' or '.join([*cases, f'{value} == {t}'])})"

        return [edge(s, g, t) for s, out in enumerate(auto.edges) for g, t in out]

    def transition(self, p: str, auto: Automaton, table: bool = True) -> list[str]:
        """`next_<p>`, with the automaton's table as its postconditions (`table`; the
        shield states it once in the lemma `table_<p>` instead, which the verifier's
        per-method cache keeps, while a function's postconditions are proved again on every
        run), so that a controller proved against the contract stubs is proved against the
        table. The body is one conditional expression, the last state and the last edge of
        each state its `else`s: Silicon checks it in about 60% of the time an `if`/`return`
        chain takes (a function is checked again on every run, docs/verify.md)."""
        def successor(out: Sequence[tuple[Guard, int]]) -> str:
            *guarded, (_, last) = out
            return " else ".join([*(f"{t} if {self.guard(auto, g)}" for g, t in guarded),
                                  str(last)])

        states = [f"({successor(out)})" if len(out) > 1 else successor(out)
                  for out in auto.edges]
        *tested, final = states
        lines = ["@Pure", f"def next_{p}(s: int, o: Observation, c: Control) -> int:",
                 f"    Requires(0 <= s and s < {auto.num_states})"]
        lines += self.table(p, auto, "Result()") if table else []
        body = [f"{value} if s == {s}" for s, value in enumerate(tested)] + [final]
        lines.append(f"    return ({body[0]}")
        lines += [f"            else {value}" for value in body[1:]]
        lines[-1] += ")"
        return [*lines, "", ""]


def _when(ob: Obligation, lit: Callable[[str, bool], str]) -> str:
    """When obligation `ob` is active: its monitor state and observation literals, each
    literal written by `lit(atom key, polarity)`."""
    return " and ".join([f"s.{identifier(ob.property)} == {ob.state}",
                         *(lit(k, pol) for k, pol in ob.obs)])


def _required(ob: Obligation, lit: Callable[[str, bool], str]) -> str:
    """The control `ob` requires: one of its control literals false."""
    return " or ".join(lit(k, not pol) for k, pol in ob.ctrl)


class _SpecContracts:
    """Contracts that restate the spec inline (atoms written out from the spec, not through
    `atom_<i>`), so a wrong atom, threshold or repair is a failed proof, not a consistent
    change of code and contract: per property the paper's `Implies(obligation, required
    control)`, and, when the region is a product (`product`: `Game.is_product`), least
    interference: a control variable no active obligation constrains is sent as proposed,
    and with every obligation met the proposal itself. (Otherwise the joint region can
    forbid what no single obligation does: sending `c` while `e` is seen, in
    tests/data/interacting.ltl; transparency is then stated through `winning`.)

    `helpers` are the `@Pure` predicates they are stated with: `active_<i>(s, o)`, one per
    obligation (when it is active; named, the verifier handles each once), and, for a
    product, `allowed(s, o, c)`: `c` meets every active obligation."""

    def __init__(self, parts: _Parts, obligations: list[Obligation], product: bool) -> None:
        self.parts, self.obligations, self.product = parts, obligations, product
        self.active = {id(ob): f"active_{i}(s, o)" for i, ob in enumerate(obligations)}
        self.helpers: list[str] = []
        for i, ob in enumerate(obligations):
            self.helpers += ["@Pure", f"def active_{i}(s: State, o: Observation) -> bool:",
                             f"    # {ob.property} in state {ob.state}, {ob.when()}"
                             .replace("\n", " "),
                             f"    return {_when(ob, self._inline(''))}", "", ""]
        if product:
            terms = [f"(not {self.active[id(ob)]} or {self._required(ob, 'c')})"
                     for ob in obligations]
            self.helpers += ["@Pure", "def allowed(s: State, o: Observation, c: Control) -> bool:",
                             "    return (" + "\n            and ".join(terms or ["True"]) + ")",
                             "", ""]

    def _inline(self, control: str) -> Callable[[str, bool], str]:
        def lit(key: str, pol: bool) -> str:
            text = self.parts.inline(key, control)
            return text if pol else f"not ({text})"
        return lit

    def _required(self, ob: Obligation, control: str) -> str:
        return _required(ob, self._inline(control))

    def obliged(self, control: str) -> list[str]:
        """Per obligation: when it is active, `control` is what it requires."""
        return [f"    Ensures(Implies({self.active[id(ob)]}, {self._required(ob, control)}))"
                for ob in self.obligations]

    def interference(self, control: str) -> list[str]:
        """Least interference of `control`, the control sent (a product region only: else
        the joint region may ask more than the obligations say): each variable as
        proposed unless an obligation on it is active, and the proposal itself if it is
        allowed. Disjunctions, not `Implies`, as in `_Parts.table`."""
        if not self.product:
            return []
        spec, parts, lines = self.parts.spec, self.parts, []
        for name in spec.controls:
            reads = [ob for ob in self.obligations if name in signals_used(
                spec, [parts.formulas[k] for k, _ in ob.ctrl])]
            kept = f"{control}.{identifier(name)} == proposed.{identifier(name)}"
            lines.append("    Ensures(" + " or ".join([*(self.active[id(ob)] for ob in reads),
                                                     kept]) + ")")
        return [*lines, f"    Ensures(not allowed(s, o, proposed) or {control} is proposed)"]


def _met(parts: _Parts, obligations: list[Obligation]) -> list[str]:
    """`met(s, o, c)`: `c` meets every obligation active in `s` under `o`, through the
    code's atoms. With a product region this is "every successor on `c` is winning" (the
    shield's choice is the same), and it proves in 0.82-0.93 of the time of computing the
    successors of every candidate (benchmarks/bench_shield_proof.py): the successors are
    computed once, for the control sent."""
    def lit(key: str, pol: bool) -> str:
        return parts.call(key) if pol else f"not {parts.call(key)}"

    terms = [f"(not ({_when(ob, lit)}) or {_required(ob, lit)})" for ob in obligations]
    return ["@Pure", "def met(s: State, o: Observation, c: Control) -> bool:",
            "    return (" + "\n            and ".join(terms or ["True"]) + ")", "", ""]


def _region(props: list[str], region: frozenset[tuple[int, ...]]) -> list[str]:
    """The joint winning region as lines of a Python condition: per monitor its states,
    conjoined, when the region is the product of those (smaller for the verifier), else
    one conjunction per joint state."""
    sets = [sorted({state[i] for state in region}) for i in range(len(props))]
    if len(region) == math.prod(len(x) for x in sets):
        return [("and " if i else "") + "(" + " or ".join(f"{p} == {x}" for x in xs) + ")"
                for i, (p, xs) in enumerate(zip(props, sets, strict=True))]
    return [("or " if i else "") + "(" + " and ".join(
        f"{p} == {x}" for p, x in zip(props, state, strict=True)) + ")"
        for i, state in enumerate(sorted(region))]


def generate_shield(spec: Spec, game: Game, use_met: bool | None = None) -> str:
    """The module's source; deterministic in the spec and the game. Candidates are tested
    with `met` when the region is a product (`use_met=False` forces the test through each
    candidate's successors, the general form: `benchmarks/bench_shield_proof.py` compares
    the two).

    The proof is split into methods, each proved once and kept by the verifier's
    per-method cache while its text is unchanged: lemmas (`table_<p>`: the transition is
    the automaton's table; with `met`, `winning_kept`: meeting every obligation keeps the
    monitors winning, and `met_obliges`: `met` is the spec's obligations), `repair` (the
    candidate chain) and `check_functional_safety`, which calls them. A lemma's body is
    empty: at run time its call does nothing."""
    product = game.is_product()
    if use_met and not product:
        raise CodegenError("met() decides only for a product region")
    module = _ShieldModule(spec, game, product, product if use_met is None else use_met)
    lines = module.model() + module.lemmas() + module.repair() + module.check() + module.runs()
    return "\n".join(lines) + "\n"


class _ShieldModule:
    """The shield module's text, section by section: the model (types, atoms, transitions,
    the winning region), the lemmas, `repair` and `check_functional_safety`."""

    def __init__(self, spec: Spec, game: Game, product: bool, met: bool) -> None:
        self.spec, self.game, self.product, self.met = spec, game, product, met
        self.parts = _Parts(spec, game)
        self.props = self.parts.props
        self.obligations = game.obligations()
        self.contracts = _SpecContracts(self.parts, self.obligations, product)
        self.src = PythonSource()
        self.winning_s = [f"    Requires(winning({', '.join(f's.{p}' for p in self.props)}))"]
        self.winning_s += [f"    Requires(0 <= s.{p} and s.{p} < {a.num_states})"
                           for p, a in zip(self.props, game.automata, strict=True)]

    def after(self, state: str, ctrl: str) -> str:
        """Each monitor's successor from `state` on control `ctrl`."""
        return ", ".join(f"next_{p}({state}.{p}, o, {ctrl})" for p in self.props)

    def inside(self, value: str, name: str) -> str:
        """`value`'s field `name` lies in its declared range."""
        bounds = self.spec.signals[name].typed_bounds
        assert bounds is not None
        lo, hi = (self.src.number(b) for b in bounds)
        return f"{lo} <= {value}.{identifier(name)} and {value}.{identifier(name)} <= {hi}"

    def model(self) -> list[str]:
        """Header, dataclasses, atoms, each monitor's transition and `winning`."""
        parts, props = self.parts, self.props
        lines = parts.header(
            f"Shield for {', '.join(props)}", SHIELD_COMMAND,
            "Proved with Nagini (`hprl-verify`); run by `hprl.shield` as it is. Do not edit.",
            "Ensures, Implies, Pure, Requires, Result, isNaN")
        lines += parts.dataclasses()
        lines += ["@dataclass(frozen=True)", "class Step:", "    state: State",
                  "    control: Control", "", ""]  # a dataclass: Nagini proves tuples slower
        lines += parts.atoms()
        for p, auto in zip(props, self.game.automata, strict=True):
            lines += parts.transition(p, auto, table=False)
        params = ", ".join(f"{p}: int" for p in props)
        region = "\n            ".join(_region(props, self.game.winning))
        return [*lines, "@Pure", f"def winning({params}) -> bool:", f"    return ({region})",
                "", ""]

    def lemmas(self) -> list[str]:
        """The spec's contract helpers, `met`, the `table_<p>` lemmas and, with `met`,
        `winning_kept` and `met_obliges`."""
        lines = self.contracts.helpers + (_met(self.parts, self.obligations) if self.met
                                          else [])
        for p, auto in zip(self.props, self.game.automata, strict=True):
            lines += [f"def table_{p}(s: int, o: Observation, c: Control) -> None:",
                      f"    Requires(0 <= s and s < {auto.num_states})",
                      *self.parts.table(p, auto, f"next_{p}(s, o, c)"), "", ""]
        lines += self.safe_region()
        if self.met:
            lines += ["def winning_kept(s: State, o: Observation, c: Control) -> None:",
                      *self.winning_s, "    Requires(met(s, o, c))",
                      f"    Ensures(winning({self.after('s', 'c')}))", "", "",
                      "def met_obliges(s: State, o: Observation, c: Control) -> None:",
                      "    Requires(met(s, o, c))", *self.contracts.obliged("c"), "", "",
                      "def allowed_is_met(s: State, o: Observation, c: Control) -> None:",
                      "    Ensures(allowed(s, o, c) == met(s, o, c))", "", ""]
        return lines

    def safe_region(self) -> list[str]:
        """`winning_safe`: no monitor of a winning state is in a state its automaton
        marks violated (so `winning` cannot be weakened to admit one unnoticed)."""
        violated = [f"    Ensures(s.{p} != {q})"
                    for p, auto in zip(self.props, self.game.automata, strict=True)
                    for q, verdict in enumerate(auto.verdicts) if verdict is Verdict.VIOLATED]
        return ["def winning_safe(s: State) -> None:", self.winning_s[0], *violated, "", ""]

    def requires(self) -> list[str]:
        """What `repair` and `check_functional_safety` assume: a winning state and the
        inputs' assumptions."""
        return [*self.winning_s, *self.inputs("o", "proposed")]

    def inputs(self, o: str, c: str) -> list[str]:
        """What the entry assumes of observation `o` and proposed control `c`: no NaN,
        inside their declared ranges."""
        spec = self.spec
        requires = [f"    Requires(not isNaN({o}.{n}))"
                    for n, s in spec.observations.items() if s.type.kind == "float"]
        requires += [f"    Requires(not isNaN({c}.{n}))"
                     for n, s in spec.controls.items() if s.type.kind == "float"]
        requires += [f"    Requires({self.inside(o, n)})"
                     for n, s in spec.observations.items() if s.bounds is not None]
        requires += [f"    Requires({self.inside(c, n)})"
                     for n, s in spec.controls.items() if s.bounds is not None]
        return requires

    def sends(self, control: str) -> list[str]:
        """What both methods say of the control they send."""
        out = [f"    Ensures({self.inside(control, n)})"
               for n, s in self.spec.controls.items() if s.bounds is not None]
        if not self.product:  # else transparency is stated over the spec (_SpecContracts)
            out.append(f"    Ensures(not winning({self.after('s', 'proposed')}) "
                       f"or {control} is proposed)")
            read = signals_used(self.spec, [self.parts.formulas[k] for k in self.game.ctrl.atoms])
            out += [f"    Ensures({control}.{identifier(n)} == proposed.{identifier(n)})"
                    for n in self.spec.controls if n not in read]  # what may change: `read`
        return out + self.contracts.interference(control)

    def control(self, values: dict[str, object]) -> str:
        """A `Control(...)` of `values`, the proposed value for a control not in them."""
        args = []
        for n in self.spec.controls:
            if n in values:
                v = values[n]
                args.append(self.src.truth(v) if isinstance(v, bool) else
                            self.src.number(v) if isinstance(v, int | float) else repr(v))
            else:
                args.append(f"proposed.{identifier(n)}")
        return f"Control({', '.join(args)})"

    def attempt(self, var: str, tag: str, last: bool) -> list[str]:
        """Keep control `var` if it meets every active obligation (`met`, a product
        region) or else if each monitor's successor on it is winning."""
        if last:
            return [f"    return {var}"]
        if self.met:
            return [f"    if met(s, o, {var}):", f"        return {var}"]
        names = [f"{tag}_{p}" for p in self.props]
        out = [f"    {n} = next_{p}(s.{p}, o, {var})"
               for n, p in zip(names, self.props, strict=True)]
        return [*out, f"    if winning({', '.join(names)}):", f"        return {var}"]

    def repair(self) -> list[str]:
        """`repair`: the proposed control, then each repair candidate in turn."""
        keeps = ("met(s, o, Result())" if self.met
                 else f"winning({self.after('s', 'Result()')})")
        lines = ["def repair(s: State, o: Observation, proposed: Control) -> Control:",
                 *self.requires(), *self.sends("Result()"), f"    Ensures({keeps})"]
        lines += self.attempt("proposed", "p", False)
        repairs = [self.control(v) for v in candidates(self.spec, self.game)]
        for k, ctrl in enumerate(repairs):
            lines.append(f"    r{k} = {ctrl}")
            lines += self.attempt(f"r{k}", f"n{k}", k == len(repairs) - 1)
        return lines

    def check(self) -> list[str]:
        """`check_functional_safety`: `repair`, the lemmas' calls, the next state."""
        props = self.props
        lines = ["", "", "def check_functional_safety(s: State, o: Observation, proposed: "
                 "Control) -> Step:", *self.requires(), *self.sends("Result().control"),
                 f"    Ensures(winning({', '.join(f'Result().state.{p}' for p in props)}))"]
        lines += [f"    Ensures(Result().state.{p} == next_{p}(s.{p}, o, Result().control))"
                  for p in props]
        lines += self.contracts.obliged("Result().control")
        lines.append("    sent = repair(s, o, proposed)")
        if self.met:
            lines += ["    winning_kept(s, o, sent)", "    met_obliges(s, o, sent)"]
        lines.append(f"    return Step(State({self.after('s', 'sent')}), sent)")
        return lines

    def runs(self) -> list[str]:
        """Against vacuity: `initial_step` calls the entry from the initial state on any
        inputs the entry may assume, and `next_step` again from the state it returned, so
        that a precondition stronger than "winning, inputs without NaN and in range" (which
        would make the entry's contracts hold of no run, or only of some) fails its proof."""
        initial = ", ".join(str(x) for x in self.game.initial)
        return ["", "", f"def {INITIAL}(o: Observation, proposed: Control) -> Step:",
                *self.inputs("o", "proposed"),
                f"    return check_functional_safety(State({initial}), o, proposed)", "", "",
                f"def {NEXT}(s: State, o: Observation, proposed: Control, o2: Observation, "
                "proposed2: Control) -> Step:",
                *self.requires(), *self.inputs("o2", "proposed2"),
                "    first = check_functional_safety(s, o, proposed)",
                "    return check_functional_safety(first.state, o2, proposed2)"]


def generate_contracts(spec: Spec, game: Game) -> str:
    """Per property, the Nagini stubs a hand-written controller is proved against: its
    atoms, its transition with the automaton's table as postconditions, `winning_<p>`
    (its own winning region), and `obliged_<p>(s, o, c)`: `c` keeps it winning."""
    parts = _Parts(spec, game)
    lines = parts.header(
        f"Contract stubs for {', '.join(parts.props)}", CONTRACTS_COMMAND,
        "Import these in a controller's contracts and prove it with Nagini. Do not edit.",
        "Ensures, Implies, Pure, Requires, Result")
    lines += parts.dataclasses() + parts.atoms()
    for p, auto, region in zip(parts.props, game.automata, game.own, strict=True):
        lines += parts.transition(p, auto)
        cond = " or ".join(f"s == {x}" for x in sorted(region)) or "False"
        lines += ["@Pure", f"def winning_{p}(s: int) -> bool:", f"    return {cond}", "", "",
                  "@Pure", f"def obliged_{p}(s: int, o: Observation, c: Control) -> bool:",
                  f"    Requires(0 <= s and s < {auto.num_states})",
                  f"    return winning_{p}(next_{p}(s, o, c))", "", ""]
    return "\n".join(lines).rstrip("\n") + "\n"


def shield_files(spec: Spec, shield: bool = True, contracts: bool = False,
                 shielded: list[str] | None = None,
                 max_states: int = DEFAULT_MAX_STATES) -> dict[str, str]:
    """File name -> content: with `shield` the shield module `<spec stem>_shield.py`, with
    `contracts` the contract stubs `<spec stem>_contracts.py`, both over the properties
    `shielded` (default all); a spec that cannot be shielded is a `CodegenError` with the
    reason (the game is solved first)."""
    stem = module_name(spec).removesuffix("_monitor")
    files = {}
    try:
        game = solve(spec, shielded, max_states=max_states)
        if shield:
            files[f"{stem}_shield.py"] = generate_shield(spec, game)
    except ShieldError as err:
        raise CodegenError(f"no shield: {err}") from None
    if contracts:
        files[f"{stem}_contracts.py"] = generate_contracts(spec, game)
    return files
