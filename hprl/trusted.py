"""The constructs of a Nagini module that its proof takes on trust instead of proving.

Nagini proves a module under its assumptions: `Assume(e)` adds `e` as a fact (`Assume(False)`
proves anything after it), a `@ContractOnly` function's body is never checked against its
contract, and a recursive `@Pure` function is a Viper function whose termination is not
checked (one defined by itself lets Nagini prove any postcondition of it). `hprl-verify`
finds them in the module's syntax and reports the module `trusted`, not `proved`, unless
the user allows them (docs/verify.md).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass

_CONTRACTS = ("nagini_contracts", "nagini_contracts.contracts")


@dataclass(frozen=True)
class Trusted:
    """One trusted construct: where it is and what it is."""

    line: int
    col: int  # 1-based
    construct: str

    def render(self, file: str) -> str:
        return f"{file}:{self.line}:{self.col}: trusted: {self.construct}"


def _contract_names(tree: ast.Module) -> dict[str, str]:
    """Local name -> Nagini name of each name imported from nagini_contracts."""
    names = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module in _CONTRACTS:
            names.update({a.asname or a.name: a.name for a in node.names})
    if "*" in names:
        names.update({n: n for n in ("Assume", "ContractOnly", "Pure")})
    return names


def _nagini_name(node: ast.expr, names: dict[str, str]) -> str | None:
    """The Nagini name `node` refers to: a name imported from nagini_contracts, or any
    attribute of that name (`contracts.Assume`)."""
    if isinstance(node, ast.Name):
        return names.get(node.id)
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _recursive_pure(tree: ast.Module, names: dict[str, str]) -> list[ast.FunctionDef]:
    """The module's @Pure functions that can call themselves, through other @Pure
    functions of the module or directly."""
    pure = {f.name: f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)
            and any(_nagini_name(d, names) == "Pure" for d in f.decorator_list)}
    calls = {name: {c.func.id for c in ast.walk(f) if isinstance(c, ast.Call)
                    and isinstance(c.func, ast.Name) and c.func.id in pure}
             for name, f in pure.items()}

    def reaches_itself(start: str) -> bool:
        seen: set[str] = set()
        todo = list(calls[start])
        while todo:
            name = todo.pop()
            if name == start:
                return True
            if name not in seen:
                seen.add(name)
                todo.extend(calls[name])
        return False

    return [f for name, f in pure.items() if reaches_itself(name)]


def trusted_constructs(tree: ast.Module) -> tuple[Trusted, ...]:
    """Every `Assume` call, `@ContractOnly` function and recursive `@Pure` function of
    `tree`, in line order."""
    names = _contract_names(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and _nagini_name(node.func, names) == "Assume":
            found.append(Trusted(node.lineno, node.col_offset + 1,
                                 "Assume (assumed, not proved)"))
        elif isinstance(node, ast.FunctionDef):
            for d in node.decorator_list:
                if _nagini_name(d, names) == "ContractOnly":
                    found.append(Trusted(d.lineno, d.col_offset + 1,
                                         f"@ContractOnly {node.name} (body not checked "
                                         f"against its contract)"))
    found += [Trusted(f.lineno, f.col_offset + 1, f"recursive @Pure {f.name} (its "
                      f"termination is not proved)") for f in _recursive_pure(tree, names)]
    return tuple(sorted(found, key=lambda t: (t.line, t.col)))
