"""The one rule for names a spec may declare: names that generated Python can hold.

Every declared name (signal, control, const, proposition, property, enum value) may end up
as an identifier, a class or a parameter of a generated monitor module (`hprl.codegen`),
so the spec checker refuses, with a location, what the generator would refuse later.
"""

from __future__ import annotations

import builtins
import keyword
import re

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: The generated module's own top-level names and the receiver of `step`.
GENERATED = frozenset({"VIOLATED", "SATISFIED", "PENDING", "SOURCE_SHA256", "SIGNALS",
                       "PROPERTIES", "monitors", "self", "abs"})
#: Python's builtins (`tuple`, `range`, `print`, ...): a class or parameter named so
#: would shadow what the generated module itself calls.
BUILTINS = frozenset(dir(builtins))


def name_problem(name: str) -> str | None:
    """Why `name` cannot be a declared name, or None when it can."""
    if not IDENTIFIER.match(name):
        return "is not an identifier"
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        return "is a Python keyword"
    if name.startswith("_"):
        return "starts with '_' (reserved for generated code)"
    if name in GENERATED:
        return "is a name of the generated monitor module"
    if name in BUILTINS:
        return "is a Python builtin"
    return None
