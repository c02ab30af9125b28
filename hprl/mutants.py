"""Mutation testing of generated shields (`hprl-verify --mutants`): is every contract
load-bearing?

Each mutant changes one thing in a module `hprl-ltl compile --shield` generated, in the
ways a shield goes wrong: an override dropped or its condition negated, an atom's
comparison flipped or its threshold shifted, a repair constant changed, a monitor update
skipped or corrupted, two entries of a monitor's table swapped; and the ways its proof
goes vacuous: the entry's precondition strengthened (it then holds of no run, or only of
some), `winning` weakened (it admits a violating state), `allowed` or `met` made constant.
Nagini must reject every mutant; one it proves is a survivor: the contracts do not pin
down what it changed.

Mutants are edits of the text at the mutated node (everything else byte for byte), so a
failure Nagini reports points at the line of the original.
"""

from __future__ import annotations

import ast
import hashlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from hprl.codegen.emit import SHIELD_COMMAND, generated_by
from hprl.nagini_env import NaginiInstall
from hprl.shield.module import INITIAL
from hprl.verify import ModuleResult, Status, default_cache_dir, run

ENTRY = "check_functional_safety"
REPAIR = "repair"  # the candidate chain the entry calls
OPERATORS = ("drop-override", "negate-condition", "flip-comparison", "shift-threshold",
             "repair-constant", "skip-update", "corrupt-update", "swap-table",
             "strengthen-precondition", "weaken-winning", "constant-predicate")
_FLIP = {ast.GtE: ">", ast.Gt: ">=", ast.LtE: "<", ast.Lt: "<=", ast.Eq: "!=", ast.NotEq: "=="}
SHIFT = 0.5  # added to a threshold or a repair constant


@dataclass(frozen=True)
class Mutant:
    """One mutation: which operator, where (line of the original), what, and the text."""

    operator: str
    line: int
    description: str
    source: str
    method: str = ""  # the function of the original the line is in


@dataclass(frozen=True)
class Outcome:
    """What Nagini made of one mutant of the module at `original`."""

    mutant: Mutant
    original: str
    status: Status
    killed_by: str | None  # the first failed obligation: "postcondition at line N: why"

    @property
    def killed(self) -> bool:
        """Rejected by a failed proof (a mutant that does not translate is not killed: the
        mutation, not the contracts, would be at fault)."""
        return self.status is Status.FAILED


def run_mutants(modules: Sequence[Path], install: Callable[[], NaginiInstall], *,
                cache_dir: Path | None = None, jobs: int = 2, timeout: float = 600.0,
                operators: Sequence[str] = OPERATORS, limit: int | None = None,
                progress: Callable[[Outcome, int, int], None] | None = None,
                echo: Callable[[str], None] = lambda _: None) -> list[Outcome]:
    """Verify the mutants of each generated shield in `modules` (those of `operators`, at
    most `limit` per operator) in one verifier run; results are cached by content like
    any module, so an unchanged shield's mutants answer from the cache."""
    root = (cache_dir or default_cache_dir()) / "mutants"
    jobs_of: dict[str, tuple[Mutant, Path]] = {}
    for path in modules:
        source = path.read_text(encoding="utf-8")
        digest = hashlib.sha256(source.encode()).hexdigest()[:16]
        taken: dict[str, int] = {}
        for k, m in enumerate(mutants(source)):
            if m.operator not in operators or taken.get(m.operator, 0) == limit:
                continue
            taken[m.operator] = taken.get(m.operator, 0) + 1
            file = root / digest / f"{k:03d}" / path.name
            if not file.is_file() or file.read_text(encoding="utf-8") != m.source:
                file.parent.mkdir(parents=True, exist_ok=True)
                file.write_text(m.source, encoding="utf-8")
            jobs_of[str(file)] = (m, path)
    outcomes: list[Outcome] = []

    def done(result: ModuleResult, count: int, total: int) -> None:
        mutant, original = jobs_of[result.path]
        failed = next((o for o in result.obligations if o.status == "failed"), None)
        why = None if failed is None else f"{failed.kind} at line {failed.line}: {failed.reason}"
        outcomes.append(Outcome(mutant, str(original), result.status, why))
        if progress is not None:
            progress(outcomes[-1], count, total)

    if jobs_of:
        run([Path(f) for f in jobs_of], install, cache_dir=cache_dir, jobs=jobs,
            timeout=timeout, progress=done, echo=echo, first_error=True)
    return outcomes


def is_generated_shield(source: str) -> bool:
    """A module `hprl-ltl compile --shield` wrote (its docstring says so) with the entry."""
    return generated_by(SHIELD_COMMAND) in source and f"def {ENTRY}(" in source


def outdated(source: str) -> str | None:
    """What a generated shield lacks of the methods this hprl writes (an earlier hprl-ltl
    wrote no `repair`), or None: mutants and `--bmc` read those methods."""
    names = {f.name for f in ast.parse(source).body if isinstance(f, ast.FunctionDef)}
    missing = [f"{n}()" for n in (ENTRY, REPAIR) if n not in names]
    return "no " + " and no ".join(missing) if missing else None


class _Text:
    """The module's text, edited at a node's exact span."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.lines = source.splitlines(keepends=True)
        self.starts = [0]
        for line in self.lines:
            self.starts.append(self.starts[-1] + len(line))

    def offset(self, line: int, col: int) -> int:
        return self.starts[line - 1] + len(self.lines[line - 1].encode()[:col].decode())

    def replace(self, node: ast.AST, text: str) -> str:
        a = self.offset(node.lineno, node.col_offset)  # type: ignore[attr-defined]
        b = self.offset(node.end_lineno, node.end_col_offset)  # type: ignore[attr-defined]
        return self.source[:a] + text + self.source[b:]

    def delete_lines(self, node: ast.stmt) -> str:
        a, b = self.starts[node.lineno - 1], self.starts[node.end_lineno or node.lineno]
        return self.source[:a] + self.source[b:]


def mutants(source: str) -> list[Mutant]:
    """Every mutant of a generated shield, in a fixed order (operator, then line)."""
    tree = ast.parse(source)
    text = _Text(source)
    functions = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
    problem = outdated(source)
    if problem is not None:
        raise ValueError(f"not a generated shield: {problem}")
    found = [*_overrides(text, functions[REPAIR]), *_obligations(text, functions.get("met")),
             *_atoms(text, [f for n, f in functions.items() if n.startswith("atom_")]),
             *_repairs(text, functions[REPAIR]),
             *_updates(text, functions[ENTRY]),
             *_tables(text, [f for n, f in functions.items() if n.startswith("next_")]),
             *_preconditions(text, functions[ENTRY],
                             [n for n, f in functions.items() if n.startswith("atom_")
                              and f.args.args[0].arg == "o"], _initial(functions)),
             *_winning(text, functions["winning"]),
             *_predicates(text, [functions[n] for n in ("allowed", "met") if n in functions])]
    rank = {op: i for i, op in enumerate(OPERATORS)}

    def method(line: int) -> str:
        return next((f.name for f in functions.values()
                     if f.lineno <= line <= (f.end_lineno or f.lineno)), "<module>")

    return sorted((replace(m, method=method(m.line)) for m in found),
                  key=lambda m: (rank[m.operator], m.line, m.description))


def _overrides(text: _Text, repair: ast.FunctionDef) -> Iterator[Mutant]:
    """Each `if met(...): return ...` (or `if winning(...)`) of the repair chain: deleted,
    and negated."""
    for stmt in repair.body:
        if isinstance(stmt, ast.If):
            ret = stmt.body[0]
            assert isinstance(ret, ast.Return) and ret.value is not None
            what = ast.unparse(ret.value)  # the control it returns
            yield Mutant("drop-override", stmt.lineno, f"delete the branch returning {what}",
                         text.delete_lines(stmt))
            yield Mutant("negate-condition", stmt.lineno,
                         f"negate the test before returning {what}",
                         text.replace(stmt.test, f"not {ast.unparse(stmt.test)}"))


def _obligations(text: _Text, met: ast.FunctionDef | None) -> Iterator[Mutant]:
    """Each obligation of `met` (a product region's check of the candidates) dropped."""
    ret = met.body[-1] if met is not None else None
    if not (isinstance(ret, ast.Return) and isinstance(ret.value, ast.BoolOp)):
        return
    for term in ret.value.values:
        yield Mutant("drop-override", term.lineno,
                     f"met: drop the obligation {ast.unparse(term)}", text.replace(term, "True"))


def _atoms(text: _Text, atoms: list[ast.FunctionDef]) -> Iterator[Mutant]:
    """Each comparison of an atom flipped (`>=` to `>`, `==` to `!=`, ...) and each number
    in it shifted by `SHIFT`."""
    for fn in atoms:
        for node in ast.walk(fn):
            if isinstance(node, ast.Compare) and len(node.ops) == 1:
                op = _FLIP.get(type(node.ops[0]))
                if op is not None:
                    new = f"{ast.unparse(node.left)} {op} {ast.unparse(node.comparators[0])}"
                    yield Mutant("flip-comparison", node.lineno,
                                 f"{fn.name}: {ast.unparse(node)} -> {new}",
                                 text.replace(node, new))
            value = _number(node)
            if value is not None and isinstance(node, ast.Constant):
                yield Mutant("shift-threshold", node.lineno,
                             f"{fn.name}: {value!r} -> {_shifted(value)!r}",
                             text.replace(node, repr(_shifted(value))))


def _repairs(text: _Text, repair: ast.FunctionDef) -> Iterator[Mutant]:
    """Each constant of each repair `rK = Control(...)` shifted by `SHIFT`."""
    for stmt in repair.body:
        if (isinstance(stmt, ast.Assign) and isinstance(stmt.value, ast.Call)
                and isinstance(stmt.value.func, ast.Name) and stmt.value.func.id == "Control"):
            target = ast.unparse(stmt.targets[0])
            for i, arg in enumerate(stmt.value.args):
                value = _number(arg)
                if value is not None:
                    yield Mutant("repair-constant", stmt.lineno,
                                 f"{target} field {i}: {value!r} -> {_shifted(value)!r}",
                                 text.replace(arg, repr(_shifted(value))))


def _updates(text: _Text, entry: ast.FunctionDef) -> Iterator[Mutant]:
    """In the entry's `return Step(State(...), sent)`, each monitor's update skipped (its
    old state kept) and corrupted (the initial state 0 instead)."""
    for ret in ast.walk(entry):
        if not (isinstance(ret, ast.Return) and isinstance(ret.value, ast.Call)
                and ret.value.args and isinstance(ret.value.args[0], ast.Call)):
            continue
        for arg in ret.value.args[0].args:  # `next_<p>(s.<p>, o, sent)`
            assert isinstance(arg, ast.Call) and isinstance(arg.func, ast.Name)
            prop = arg.func.id.removeprefix("next_")
            for operator, new in (("skip-update", f"s.{prop}"), ("corrupt-update", "0")):
                yield Mutant(operator, ret.lineno,
                             f"State field {prop}: {ast.unparse(arg)} -> {new}",
                             text.replace(arg, new))


def _tables(text: _Text, transitions: list[ast.FunctionDef]) -> Iterator[Mutant]:
    """In each monitor state's successor expression, the successors of its first two edges
    with different successors swapped."""
    for fn in transitions:
        for state, expr in _states(fn):
            succ = _successors(expr)
            pair = next(((a, b) for i, a in enumerate(succ) for b in succ[i + 1:]
                         if ast.unparse(a) != ast.unparse(b)), None)
            if pair is None:
                continue
            a, b = pair
            va, vb = ast.unparse(a), ast.unparse(b)
            swapped = _Text(text.replace(b, va)).replace(a, vb)  # b is after a
            yield Mutant("swap-table", a.lineno,
                         f"{fn.name}, s == {state}: successors {va} and {vb} swapped", swapped)


def _states(fn: ast.FunctionDef) -> list[tuple[int, ast.expr]]:
    """`next_<p>`'s one conditional expression split by monitor state: `X if s == k else
    ...`, the last state the final `else`."""
    ret = fn.body[-1]
    assert isinstance(ret, ast.Return) and ret.value is not None
    out: list[tuple[int, ast.expr]] = []
    expr = ret.value
    while (isinstance(expr, ast.IfExp) and isinstance(expr.test, ast.Compare)
           and ast.unparse(expr.test.left) == "s"):
        out.append((len(out), expr.body))
        expr = expr.orelse
    return [*out, (len(out), expr)]


def _successors(expr: ast.expr) -> list[ast.expr]:
    """The successors of one state's edges, `t1 if g1 else t2 if g2 else tk`, in order."""
    out: list[ast.expr] = []
    while isinstance(expr, ast.IfExp):
        out.append(expr.body)
        expr = expr.orelse
    return [*out, expr]


def _number(node: ast.AST) -> int | float | None:
    """The value of a numeric literal (not a bool), else None."""
    if (isinstance(node, ast.Constant) and isinstance(node.value, int | float)
            and not isinstance(node.value, bool)):
        return node.value
    return None


def _shifted(value: int | float) -> int | float:
    return value + 1 if isinstance(value, int) else value + SHIFT


def _initial(functions: dict[str, ast.FunctionDef]) -> list[tuple[str, str]]:
    """The monitors' initial states as (field, value) pairs, read from `initial_step`'s
    `State(...)` (the fields in `winning`'s parameter order); none without it."""
    run = functions.get(INITIAL)
    if run is None:
        return []
    state = next(n for n in ast.walk(run) if isinstance(n, ast.Call)
                 and isinstance(n.func, ast.Name) and n.func.id == "State")
    names = [a.arg for a in functions["winning"].args.args]
    return list(zip(names, (ast.unparse(a) for a in state.args), strict=True))


def _preconditions(text: _Text, entry: ast.FunctionDef, obs_atoms: list[str],
                   initial: list[tuple[str, str]]) -> Iterator[Mutant]:
    """The entry's last precondition conjoined with `False`, with each observation atom,
    and with each monitor at its initial state: assumptions the entry's runs
    (`initial_step`, `next_step`) cannot meet."""
    last = [stmt for stmt in entry.body if isinstance(stmt, ast.Expr)
            and isinstance(stmt.value, ast.Call) and ast.unparse(stmt.value.func) == "Requires"]
    if not last:
        return
    cond = last[-1].value.args[0]  # type: ignore[attr-defined]
    extra = ["False", *(f"{a}(o)" for a in obs_atoms), *(f"s.{p} == {v}" for p, v in initial)]
    for e in extra:
        yield Mutant("strengthen-precondition", cond.lineno, f"{ENTRY}: also require {e}",
                     text.replace(cond, f"{ast.unparse(cond)} and {e}"))


def _winning(text: _Text, winning: ast.FunctionDef) -> Iterator[Mutant]:
    """`winning` returning True, and each of its conjuncts (a monitor's states, for a
    product region) made True."""
    ret = winning.body[-1]
    assert isinstance(ret, ast.Return) and ret.value is not None
    yield Mutant("weaken-winning", ret.lineno, "winning: return True",
                 text.replace(ret.value, _constant(ret.value, "True")))
    if isinstance(ret.value, ast.BoolOp) and isinstance(ret.value.op, ast.And):
        for term in ret.value.values:
            yield Mutant("weaken-winning", term.lineno, f"winning: {ast.unparse(term)} -> True",
                         text.replace(term, _constant(term, "True")))


def _predicates(text: _Text, predicates: list[ast.FunctionDef]) -> Iterator[Mutant]:
    """`allowed` and `met` returning a constant."""
    for fn in predicates:
        ret = fn.body[-1]
        assert isinstance(ret, ast.Return) and ret.value is not None
        for value in ("False", "True"):
            yield Mutant("constant-predicate", ret.lineno, f"{fn.name}: return {value}",
                         text.replace(ret.value, _constant(ret.value, value)))


def _constant(node: ast.expr, value: str) -> str:
    """`value` in place of `node`, in as many lines (the lines after it keep their
    numbers)."""
    return f"({value}" + "\n" * ((node.end_lineno or node.lineno) - node.lineno) + ")"
