"""The check `hprl-verify --bmc K` runs on each generated shield after the proofs, proved
or not: z3 over K steps of the module's own text against its spec's formulas
(`hprl.shield.bmc`); how a check is shown is `hprl.verify_report`'s."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from hprl.ltl import Spec
from hprl.mutants import is_generated_shield, outdated
from hprl.nagini_env import VerifySetupError

if TYPE_CHECKING:
    from hprl.shield.bmc import Counterexample
    from hprl.shield.game import Game


@dataclass(frozen=True)
class BmcCheck:
    """A shield checked for `k` steps against the `properties` it enforces, or a `--spec`
    no shield can enforce (`refusal`: the observations that force a violation); failed
    when it has a counterexample or a refusal."""

    path: str
    k: int
    properties: tuple[str, ...] = ()
    counterexample: Counterexample | None = None
    refusal: str | None = None

    @property
    def failed(self) -> bool:
        return self.counterexample is not None or self.refusal is not None


def generated_shields(paths: Sequence[str], checked: bool) -> list[Path]:
    """The generated shields among `paths`; with `checked` (`--bmc` and `--mutants` read
    their methods) one of an earlier generator's shape is a set-up error."""
    sources = {Path(p): Path(p).read_text(encoding="utf-8") for p in paths}
    shields = [path for path, text in sources.items() if is_generated_shield(text)]
    for path in shields if checked else []:
        problem = outdated(sources[path])
        if problem is not None:
            raise VerifySetupError(f"{path}: error: a shield of an earlier hprl-ltl ({problem}):"
                                   " regenerate it with `hprl-ltl compile --shield`")
    return shields


def bmc_checks(shields: Sequence[Path], given: Sequence[tuple[Path, Spec]], explicit: bool,
               k: int) -> list[BmcCheck]:
    """`--bmc K`: each explicitly given spec no shield can enforce (synthesis's forcing
    play), then each shield against the spec its header names by sha256 (each spec solved
    once). A shield whose spec is not given is a set-up error."""
    from hprl.shield import ShieldError, solve
    from hprl.shield.bmc import bmc

    games: dict[str, Game | ShieldError] = {}

    def game_of(spec: Spec) -> Game | ShieldError:
        if spec.sha256 not in games:
            try:
                games[spec.sha256] = solve(spec)
            except ShieldError as err:
                games[spec.sha256] = err
        return games[spec.sha256]

    checks = []
    for file, spec in given if explicit else []:
        refusal = game_of(spec)
        if isinstance(refusal, ShieldError):
            checks.append(BmcCheck(str(file), k, refusal=str(refusal).removeprefix(
                f"{spec.file}: ")))  # the path is said once
    specs = {spec.sha256: spec for _, spec in given}
    for path in shields:
        source = path.read_text(encoding="utf-8")
        match = next((s for sha, s in specs.items() if f"sha256 {sha}" in source), None)
        if match is None:
            raise VerifySetupError(f"{path}: error: --bmc needs the spec it was generated "
                                   "from (pass it with --spec)")
        game = game_of(match)
        try:
            if isinstance(game, ShieldError):
                raise game
            cex = bmc(match, game.properties, source, k)
        except ShieldError as err:
            raise VerifySetupError(str(err)) from None
        checks.append(BmcCheck(str(path), k, game.properties, cex))
    return checks
