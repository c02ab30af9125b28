"""The root of an hprl source checkout, seen as a package.

Python imports this file only when `import hprl` runs in the folder that *contains* a
checkout named `hprl` (pytest does the same when it collects such a checkout). Without it,
that import would find the checkout as an empty namespace package and fail later with an
obscure AttributeError. Here `hprl` becomes the real package instead, read from this
checkout with the folder mapping of pyproject.toml (`hprl.ltl` is `ltl/`, ...).
"""

from pathlib import Path

if __name__ == "hprl":
    _ROOT = Path(__file__).resolve().parent
    _INIT = _ROOT / "hprl" / "__init__.py"
    __path__ = [str(_ROOT / "hprl"), str(_ROOT)]
    __file__ = str(_INIT)
    exec(compile(_INIT.read_text(encoding="utf-8"), __file__, "exec"))
