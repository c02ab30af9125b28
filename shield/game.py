"""Shield synthesis: the safety game on the properties' monitor automata.

One round of the game is one control step. The environment picks an observation letter,
then the shield picks a control letter; every property's minimal monitor (Automaton, on
guards) reads the joint letter. The shield wins a play that never reaches `violated` in
any monitor. The game is played on the product of the monitors — the shield's choice
must keep all of them winning at once, since properties share control atoms (`e_stop`
implies `e_stop_lon`) — restricted to letters that can happen (`atoms.feasible_letters`).

The winning region is the greatest fixed point of "for every feasible observation there
is a feasible control whose successor stays in the region", computed on guards: a state
stays when ∀obs ∈ FO ∃ctrl ∈ FC: guard-into-region(obs, ctrl), i.e. when FO implies the
existential projection of FC ∧ guard-into-region onto the observation atoms (BDDs). A
spec whose initial state is not winning cannot be enforced; `ShieldError` names the
observation letters that force a violation whatever the shield does.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hprl.ltl.formula import Formula
from hprl.ltl.spec import Spec
from hprl.ltl.transform import FormulaClass, classify
from hprl.monitors import Automaton, StateLimitError, Verdict, automaton_of
from hprl.monitors.construction import DEFAULT_MAX_STATES
from hprl.monitors.guards import Guards, cube_literals, guard_text
from hprl.monitors.signals import signals_used

from .atoms import Feasible, ShieldError, feasible_letters, satisfiable, split_atoms

Joint = tuple[int, ...]  # one monitor state per property
Literals = tuple[tuple[str, bool], ...]  # (atom key, polarity) pairs


@dataclass(frozen=True)
class Obligation:
    """Property `property` in its monitor state `state`, with the observation literals
    `obs` true: the control must not make the control literals `ctrl` all true (that edge
    leaves the property's own winning region). The paper's `Implies(obligation, control)`."""

    property: str
    state: int
    obs: Literals
    ctrl: Literals

    def when(self) -> str:
        """The observation literals as text (`not D_lon and not L_e`; `always` if none)."""
        return " and ".join(k if pol else f"not {k}" for k, pol in self.obs) or "always"


@dataclass(frozen=True)
class Game:
    """The solved game: the monitors, the players' feasible letters (with witnesses), the
    initial state of the product, its winning region (states reachable from it) and each
    property's own winning region (its contract stub's `winning_<p>`)."""

    properties: tuple[str, ...]
    automata: tuple[Automaton, ...]
    atoms: tuple[str, ...]  # all atoms; bit i of a joint letter is atoms[i]
    obs: Feasible  # over the observation atoms (their own bit order)
    ctrl: Feasible  # over the control atoms
    initial: Joint
    winning: frozenset[Joint]
    own: tuple[frozenset[int], ...]  # each property's winning region on its own

    def obligations(self) -> list[Obligation]:
        """Every way a property's monitor can leave its own winning region in one step,
        on observations and controls that can happen."""
        obs_bit = {k: i for i, k in enumerate(self.obs.atoms)}
        ctrl_bit = {k: i for i, k in enumerate(self.ctrl.atoms)}

        def feasible(lits: Literals, bit: dict[str, int], letters: tuple[int, ...]) -> bool:
            return any(all(bool(x >> bit[k] & 1) == pol for k, pol in lits) for x in letters)

        found = []
        for p, auto, region in zip(self.properties, self.automata, self.own, strict=True):
            for q in sorted(region):
                for guard, t in auto.edges[q]:
                    if t in region:
                        continue
                    for cube in guard:
                        lits = cube_literals(auto.atoms, cube)
                        o = tuple((k, pol) for k, pol in lits if k in obs_bit)
                        c = tuple((k, pol) for k, pol in lits if k in ctrl_bit)
                        if (feasible(o, obs_bit, self.obs.letters)
                                and feasible(c, ctrl_bit, self.ctrl.letters)):
                            found.append(Obligation(p, q, o, c))
        return found

    def is_product(self) -> bool:
        """Whether the joint winning region is every reachable state whose monitors are
        each in their own region: then "every obligation met" is "jointly winning"."""
        own = [np.isin(np.arange(a.num_states), sorted(r))
               for a, r in zip(self.automata, self.own, strict=True)]
        for state in self.winning:
            nxt = self.successors(state)
            mine = np.logical_and.reduce([own[i][nxt[..., i]] for i in range(len(own))])
            if (mine & ~self.wins(nxt)).any():
                return False
        return True

    def stays(self, ctrl: int) -> bool:
        """Whether control letter `ctrl` keeps every winning state winning under every
        feasible observation."""
        k = self.ctrl.letters.index(ctrl)
        return all(self.wins(self.successors(state)[:, k]).all() for state in self.winning)

    def successors(self, state: Joint) -> np.ndarray:
        """The product's successors of `state`: `[obs index, ctrl index, monitor]` over the
        players' feasible letters."""
        return np.stack([t[x] for t, x in zip(self._tables, state, strict=True)], axis=-1)

    def wins(self, states: np.ndarray) -> np.ndarray:
        """Which joint states (last axis: one state per monitor) are winning."""
        codes = (states * self._radix).sum(axis=-1)
        return np.asarray(np.isin(codes, self._winning_codes))

    @cached_property
    def _radix(self) -> np.ndarray:
        sizes = [a.num_states for a in self.automata]
        return np.array([math.prod(sizes[:i]) for i in range(len(sizes))], dtype=np.int64)

    @cached_property
    def _winning_codes(self) -> np.ndarray:
        states = np.array(sorted(self.winning), dtype=np.int64).reshape(-1, len(self.automata))
        return np.asarray((states * self._radix).sum(axis=-1))

    @cached_property
    def _tables(self) -> tuple[np.ndarray, ...]:
        """Per monitor, `[state, obs index, ctrl index] -> successor`."""
        index = {a: i for i, a in enumerate(self.atoms)}
        obs_bits = tuple(index[k] for k in self.obs.atoms)
        ctrl_bits = tuple(index[k] for k in self.ctrl.atoms)
        joint = np.array([[_spread(o, obs_bits) | _spread(c, ctrl_bits)
                           for c in self.ctrl.letters] for o in self.obs.letters],
                         dtype=np.int64)
        tables = []
        for a in self.automata:
            local = np.zeros_like(joint)
            for i, b in enumerate(index[y] for y in a.atoms):
                local |= ((joint >> b) & 1) << i
            tables.append(np.stack([a.decisions.successors(np.full(local.shape, s), local)
                                    for s in range(a.num_states)]))
        return tuple(tables)


def _spread(letter: int, bits: tuple[int, ...]) -> int:
    """A player's letter (bit i = its atom i) as bits of the joint letter."""
    return sum(1 << b for i, b in enumerate(bits) if letter >> i & 1)


def _gather(letter: int, bits: tuple[int, ...]) -> int:
    """A monitor's letter out of the joint letter."""
    return sum(1 << i for i, b in enumerate(bits) if letter >> b & 1)


def solve(spec: Spec, properties: list[str] | None = None,
          max_states: int = DEFAULT_MAX_STATES) -> Game:
    """Synthesise: refuse what cannot be shielded (with the reason), else the solved game."""
    names = list(spec.properties) if properties is None else properties
    for name in names:
        if classify(spec.properties[name].formula) is not FormulaClass.SAFETY:
            raise ShieldError(f"property {name!r} is not a safety property: a shield keeps "
                              "bad prefixes from happening, so it cannot enforce it (it can "
                              "still be monitored)")
    split = split_atoms(spec, names)
    try:
        automata = tuple(automaton_of(spec.properties[n].formula, max_states) for n in names)
    except StateLimitError as err:
        raise ShieldError(f"{err}: a shield needs every property's whole automaton") from None
    obs = feasible_letters(spec, split.observation, split.formulas)
    ctrl = feasible_letters(spec, split.control, split.formulas)
    product = _Product(automata, tuple(sorted(split.formulas)), obs, ctrl)
    initial = tuple(a.initial for a in automata)
    graph = product.explore(initial, max_states)
    win = product.winning(graph)
    own = tuple(_own_winning(a, product.local(a), obs, ctrl, product.obs_bits,
                             product.ctrl_bits) for a in automata)
    if initial not in win:
        alone = [n for n, a, region in zip(names, automata, own, strict=True)
                 if a.initial in region]
        raise ShieldError(_unenforceable(spec, names, product, graph, win, initial, alone))
    game = Game(tuple(names), automata, product.atoms, obs, ctrl, initial, frozenset(win), own)
    _check_safe(spec, game, split.formulas)
    return game


class _Product:
    """The product of the monitors on guards (BDDs over the joint atoms), restricted to
    the players' feasible letters (`fo`, `fc`): its reachable graph and winning region."""

    def __init__(self, automata: tuple[Automaton, ...], atoms: tuple[str, ...],
                 obs: Feasible, ctrl: Feasible) -> None:
        self.automata, self.atoms = automata, atoms
        self.g = g = Guards(len(atoms))
        self.index = {a: i for i, a in enumerate(atoms)}
        self.obs_bits = tuple(self.index[k] for k in obs.atoms)
        self.ctrl_bits = tuple(self.index[k] for k in ctrl.atoms)
        self.fo, self.fc = self._bdd(obs), self._bdd(ctrl)
        self.feasible = g.conj(self.fo, self.fc)
        self.ctrl_vars = [f"a{b}" for b in self.ctrl_bits]
        self.edges = []  # per monitor, per state: (guard BDD, successor)
        for a in automata:
            local = self.local(a)
            self.edges.append([[(g.disj_all(g.cube(_spread(p, local), _spread(n, local))
                                            for p, n in guard), t) for guard, t in out]
                               for out in a.edges])

    def local(self, a: Automaton) -> tuple[int, ...]:
        """Monitor `a`'s atoms as bits of the joint letter."""
        return tuple(self.index[y] for y in a.atoms)

    def _bdd(self, feasible: Feasible) -> int:
        u = self.g.false
        for letter in feasible.letters:
            pos = sum(1 << self.index[k] for i, k in enumerate(feasible.atoms) if letter >> i & 1)
            neg = sum(1 << self.index[k] for i, k in enumerate(feasible.atoms)
                      if not letter >> i & 1)
            u = self.g.disj(u, self.g.cube(pos, neg))
        return u

    def joint_edges(self, state: Joint) -> list[tuple[int, Joint]]:
        g = self.g
        partial: list[tuple[int, Joint]] = [(self.feasible, ())]
        for i, s in enumerate(state):
            nxt = []
            for u, tup in partial:
                for guard, t in self.edges[i][s]:
                    w = g.conj(u, guard)
                    if w != g.false:
                        nxt.append((w, (*tup, t)))
            partial = nxt
        return partial

    def explore(self, initial: Joint, max_states: int) -> dict[Joint, list[tuple[int, Joint]]]:
        """The product's states reachable from `initial`, each with its edges."""
        graph: dict[Joint, list[tuple[int, Joint]]] = {}
        queue = deque([initial])
        while queue:
            s = queue.popleft()
            if s in graph:
                continue
            if len(graph) >= max_states:
                raise ShieldError(f"the product of the monitors has more than {max_states} "
                                  "reachable states")
            graph[s] = self.joint_edges(s)
            queue.extend(t for _, t in graph[s] if t not in graph)
        return graph

    def violated(self, s: Joint) -> bool:
        return any(a.verdicts[x] is Verdict.VIOLATED
                   for a, x in zip(self.automata, s, strict=True))

    def forcing(self, graph: dict[Joint, list[tuple[int, Joint]]], s: Joint,
                safe: set[Joint]) -> int:
        """The observations after which every feasible control leaves `safe`."""
        g = self.g
        into = g.disj_all(u for u, t in graph[s] if t in safe)
        return g.conj(self.fo, g.neg(g.exist(self.ctrl_vars, g.conj(self.fc, into))))

    def winning(self, graph: dict[Joint, list[tuple[int, Joint]]]) -> set[Joint]:
        """The greatest fixed point: states from which no feasible observation forces the
        product out of the region."""
        win = {s for s in graph if not self.violated(s)}
        while True:
            lost = {s for s in win if self.forcing(graph, s, win) != self.g.false}
            if not lost:
                return win
            win -= lost


def _check_safe(spec: Spec, game: Game, formulas: Mapping[str, Formula]) -> None:
    """Each `safe p : ...` of a shielded property must meet every obligation of `p` whatever
    the controls it leaves alone (z3), and set only controls those obligations constrain
    (the shield changes nothing else); else `ShieldError` with the failing atom."""
    obligations = game.obligations()
    for p in game.properties:
        safe = spec.safe.get(p)
        if safe is None:
            continue
        where = f"{spec.file}:{safe.line}: safe {p}"
        mine = [ob for ob in obligations if ob.property == p]
        needed = set(signals_used(spec, [formulas[k] for ob in mine for k, _ in ob.ctrl]))
        extra = [n for n in safe.values if n not in needed]
        if extra:
            raise ShieldError(f"{where}: sets {', '.join(extra)}, which no obligation of {p} "
                              "constrains (a shield changes only what an obligation needs)")
        for ob in mine:
            if satisfiable(spec, formulas, dict(safe.values), ob.ctrl):
                values = ", ".join(f"{n} = {v}" for n, v in safe.values.items())
                left = " and ".join(f"{k} {'true' if pol else 'false'}" for k, pol in ob.ctrl)
                raise ShieldError(f"{where}: {values} can leave {left}, which {p} forbids "
                                  f"in its monitor state {ob.state} when {ob.when()}")


def _own_winning(a: Automaton, local: tuple[int, ...], obs: Feasible, ctrl: Feasible,
                 bits: tuple[int, ...], cbits: tuple[int, ...]) -> frozenset[int]:
    """One property's winning region on its own: whether a refused spec's properties are
    enforceable one by one."""
    win = {s for s in range(a.num_states) if a.verdicts[s] is not Verdict.VIOLATED}
    while True:
        lost = {s for s in win if not all(
            any(a.successor(s, _gather(_spread(o, bits) | _spread(c, cbits), local)) in win
                for c in ctrl.letters) for o in obs.letters)}
        if not lost:
            return frozenset(win)
        win -= lost


def _unenforceable(spec: Spec, names: list[str], product: _Product,
                   graph: dict[Joint, list[tuple[int, Joint]]], win: set[Joint],
                   initial: Joint, alone: list[str]) -> str:
    """Why the initial state loses: a play where the environment forces a violation."""
    g = product.g
    # attractor layers of the violated states: rank k = forced into rank < k in one step
    rank = {s: 0 for s in graph if product.violated(s)}
    layer = 0
    while initial not in rank:
        layer += 1
        safe = set(graph) - set(rank)
        new = [s for s in safe if product.forcing(graph, s, safe) != g.false]
        rank.update((s, layer) for s in new)
    play, s = [], initial
    while rank[s]:
        safe = {t for t in graph if rank.get(t, layer + 1) >= rank[s]}
        cube = g.cover(product.forcing(graph, s, safe))[0]
        play.append(guard_text((cube,), product.atoms))
        s = min((t for u, t in graph[s] if g.conj(u, g.cube(*cube)) != g.false),
                key=lambda t: rank.get(t, layer + 1))
    lost = [n for n in names if n not in alone]
    what = (", ".join(lost) if lost else
            f"{', '.join(names)} together (each alone can be enforced)")
    steps = "; then ".join(play) if play else "(nothing: violated before any step)"
    return (f"{spec.file}: no shield can enforce {what}: the environment forces a violation "
            f"whatever the controls: observe {steps}")
