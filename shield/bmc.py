"""Bounded model checking of the generated shield against the formulas themselves (z3).

An independent check of monitors and shield together: the generated module's text is read
back (`ast`) and encoded as z3 terms — its `check_functional_safety`, its transitions and
atoms, exactly as written — and run for K steps from the initial state on arbitrary
observations and proposed controls. Each property is then checked with its *own* bounded
semantics, not with the monitor automaton: a violation within K steps is an informative
bad prefix, a prefix on which ¬φ (in negation normal form) is already true whatever comes
next (future obligations past step K count as unmet, past operators are exact). z3 either
finds observations and proposals that lead the shielded car into such a prefix — a
counterexample — or proves there are none up to K.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import z3

from hprl.ltl.formula import Formula, Not, Op
from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Spec
from hprl.monitors.tableau import core

from .atoms import _Z3, ShieldError


@dataclass(frozen=True)
class Counterexample:
    """Per step up to the first violation, the observation and the proposed control z3
    found and the control the shield sent; the property whose bad prefix the shielded run
    reaches there (`len(steps)` is that step)."""

    property: str
    steps: tuple[tuple[dict[str, object], dict[str, object]], ...]
    sent: tuple[dict[str, object], ...]


class _Module:
    """The generated module's functions evaluated on z3 terms. The module is written in a
    small subset (assignments, `if` chains that end in `return`, boolean and comparison
    expressions, dataclass construction, calls): anything else is a `ShieldError`."""

    def __init__(self, source: str, ctx: Any) -> None:
        tree = ast.parse(source)
        self.ctx = ctx
        self.funcs = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
        self.classes = {c.name: [s.target.id for s in c.body
                                 if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)]
                        for c in tree.body if isinstance(c, ast.ClassDef)}

    def call(self, name: str, args: list[Any]) -> Any:
        f = self.funcs[name]
        env = {a.arg: v for a, v in zip(f.args.args, args, strict=True)}
        return self._block(f.body, env)

    def _block(self, body: list[ast.stmt], env: dict[str, Any]) -> Any:
        for i, st in enumerate(body):
            if isinstance(st, ast.Expr) and isinstance(st.value, ast.Call):
                continue  # Requires / Ensures, a lemma's call: contracts, not behaviour
            if isinstance(st, ast.Assign) and isinstance(st.targets[0], ast.Name):
                env = {**env, st.targets[0].id: self._expr(st.value, env)}
            elif isinstance(st, ast.Return) and st.value is not None:
                return self._expr(st.value, env)
            elif isinstance(st, ast.If):
                rest = body[i + 1:]
                return _merge(self._expr(st.test, env), self._block(st.body + rest, env),
                              self._block(st.orelse + rest, env))
            else:
                raise ShieldError(f"line {st.lineno}: not in the generated subset")
        raise ShieldError("a path of the generated module ends without return")

    def _expr(self, e: ast.expr, env: dict[str, Any]) -> Any:
        ctx = self.ctx
        if isinstance(e, ast.Name):
            return env[e.id]
        if isinstance(e, ast.Constant):
            v = e.value
            if isinstance(v, bool):
                return z3.BoolVal(v, ctx)
            if isinstance(v, int):
                return z3.IntVal(v, ctx)
            if isinstance(v, float):
                return z3.RealVal(Fraction(v), ctx)
            raise ShieldError(f"line {e.lineno}: constant {v!r} not in the generated subset")
        if isinstance(e, ast.Attribute):
            return self._expr(e.value, env)[e.attr]
        if isinstance(e, ast.BoolOp):
            parts = [self._expr(v, env) for v in e.values]
            return z3.And(*parts) if isinstance(e.op, ast.And) else z3.Or(*parts)
        if isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.Not | ast.USub):
            v = self._expr(e.operand, env)
            return z3.Not(v) if isinstance(e.op, ast.Not) else -v
        if isinstance(e, ast.BinOp):
            a, b = self._expr(e.left, env), self._expr(e.right, env)
            if isinstance(e.op, ast.Add):
                return a + b
            if isinstance(e.op, ast.Sub):
                return a - b
            if isinstance(e.op, ast.Mult):
                return a * b
            if isinstance(e.op, ast.Div):
                return a / b
        if isinstance(e, ast.Compare) and len(e.ops) == 1:
            a, b = self._expr(e.left, env), self._expr(e.comparators[0], env)
            cmp = {ast.Lt: a < b, ast.LtE: a <= b, ast.Gt: a > b, ast.GtE: a >= b,
                   ast.Eq: a == b, ast.NotEq: a != b}
            return cmp[type(e.ops[0])]
        if isinstance(e, ast.IfExp):
            return _merge(self._expr(e.test, env), self._expr(e.body, env),
                          self._expr(e.orelse, env))
        if isinstance(e, ast.Tuple):
            return tuple(self._expr(x, env) for x in e.elts)
        if isinstance(e, ast.Call) and isinstance(e.func, ast.Name):
            args = [self._expr(a, env) for a in e.args]
            if e.func.id in self.classes:
                return dict(zip(self.classes[e.func.id], args, strict=True))
            return self.call(e.func.id, args)
        raise ShieldError(f"line {e.lineno}: expression not in the generated subset")


def _merge(test: Any, a: Any, b: Any) -> Any:
    if isinstance(a, dict):
        return {k: _merge(test, a[k], b[k]) for k in a}
    if isinstance(a, tuple):
        return tuple(_merge(test, x, y) for x, y in zip(a, b, strict=True))
    return z3.If(test, a, b)


class _StepZ3(_Z3):
    """The spec's z3 back end with each signal bound to its value at one step."""

    def __init__(self, spec: Spec, ctx: Any, values: dict[str, Any]) -> None:
        super().__init__(spec, ctx)
        self.vars = {**self.vars, **values}


def _bad_prefix(f: Formula, atom: Any, k: int, ctx: Any) -> Any:
    """z3 term: ¬f is informatively true on steps 0..k-1 (atom(g, i): g's value at i)."""
    memo: dict[tuple[Formula, int], Any] = {}
    false = z3.BoolVal(False, ctx)
    true = z3.BoolVal(True, ctx)

    def inf(g: Formula, i: int) -> Any:
        key = (g, i)
        if key in memo:
            return memo[key]
        op = g.op
        if op is Op.TRUE or op is Op.FALSE:
            out = true if op is Op.TRUE else false
        elif op is Op.AP:
            out = atom(g, i)
        elif op is Op.NOT:
            out = z3.Not(atom(g.left, i))
        elif op in (Op.AND, Op.OR):
            a, b = inf(g.left, i), inf(g.right, i)
            out = z3.And(a, b) if op is Op.AND else z3.Or(a, b)
        elif op is Op.X:
            out = inf(g.left, i + 1) if i + 1 < k else false
        elif op is Op.Y:
            out = inf(g.left, i - 1) if i > 0 else false
        elif op is Op.Z:
            out = inf(g.left, i - 1) if i > 0 else true
        elif op is Op.U:  # b at some j >= i within the bound, a before
            out = z3.Or([z3.And(inf(g.right, j), *[inf(g.left, m) for m in range(i, j)])
                         for j in range(i, k)] or [false])
        elif op is Op.R:  # only informative once released within the bound
            out = z3.Or([z3.And(inf(g.left, j), *[inf(g.right, m) for m in range(i, j + 1)])
                         for j in range(i, k)] or [false])
        elif op is Op.S:
            out = z3.Or([z3.And(inf(g.right, j), *[inf(g.left, m) for m in range(j + 1, i + 1)])
                         for j in range(i + 1)])
        elif op is Op.T:
            out = z3.And([z3.Or(inf(g.right, j), *[inf(g.left, m) for m in range(j + 1, i + 1)])
                          for j in range(i + 1)])
        else:
            raise ShieldError(f"operator {op.value} is not in the core")
        memo[key] = out
        return out

    return inf(core(Not(f)), 0)


MAX_DEPTH = 200  # steps: the encoding grows linearly, z3's time faster


def bmc(spec: Spec, properties: tuple[str, ...], source: str, k: int = 20
        ) -> Counterexample | None:
    """A shielded run of at most `k` steps that reaches a bad prefix, or None."""
    if not 1 <= k <= MAX_DEPTH:
        raise ShieldError(f"bmc depth {k}: expected 1 to {MAX_DEPTH} steps")
    ctx = z3.Context()
    module = _Module(source, ctx)
    solver = z3.Solver(ctx=ctx)
    state = dict(zip(module.classes["State"], [z3.IntVal(0, ctx)] * len(properties),
                     strict=True))
    steps_obs, steps_prop, steps_sent, walks = [], [], [], []
    for i in range(k):
        back = _Z3(spec, ctx)
        obs = {n: z3.Const(f"{n}@{i}", back.vars[n].sort()) for n in spec.observations}
        prop = {n: z3.Const(f"{n}@{i}", back.vars[n].sort()) for n in spec.controls}
        for n, v in {**obs, **prop}.items():
            solver.add(*back.domain_of(n, v))
        step = module.call("check_functional_safety", [state, obs, prop])
        state, sent = step["state"], step["control"]
        step_back = _StepZ3(spec, ctx, {**obs, **sent})
        walks.append(Interpreter(step_back, spec.signals, spec.consts, spec.props))
        steps_obs.append(obs)
        steps_prop.append(prop)
        steps_sent.append(sent)

    def atom(g: Formula, i: int) -> Any:
        return walks[i].formula(g)

    bad = {p: _bad_prefix(spec.properties[p].formula, atom, k, ctx) for p in properties}
    solver.add(z3.Or(list(bad.values())))
    if solver.check() != z3.sat:
        return None
    model = solver.model()

    def value(n: str, v: Any) -> object:
        x = model.eval(v, model_completion=True)
        kind = spec.signals[n].type.kind
        if kind == "bool":
            return z3.is_true(x)
        if kind == "enum":
            return spec.signals[n].type.members[x.as_long()]
        return x.as_long() if kind == "int" else float(x.as_fraction())

    def holds(term: Any) -> bool:
        return bool(z3.is_true(model.eval(term, model_completion=True)))

    # the first step at which the model's run is a bad prefix (a prefix of j steps reads
    # only those steps, so the same model answers for each j)
    j, broken = next((j, p) for j in range(1, k + 1) for p in properties
                     if holds(_bad_prefix(spec.properties[p].formula, atom, j, ctx)))
    return Counterexample(broken, tuple(
        ({n: value(n, v) for n, v in o.items()}, {n: value(n, v) for n, v in c.items()})
        for o, c in zip(steps_obs[:j], steps_prop[:j], strict=True)),
        tuple({n: value(n, v) for n, v in c.items()} for c in steps_sent[:j]))
