"""Least interference per control: on random specs over bool controls, every repair the
shield sends changes as few controls as any control keeping every monitor winning
(checked by enumeration against the game's own automata), and the shipped shield's
repairs change only what an obligation needs."""

from __future__ import annotations

import itertools
import random
import subprocess
import sys
import warnings
from pathlib import Path

from hprl.ltl import parse_spec
from hprl.shield import Shield, ShieldError, UnprovedShieldWarning

OBS, CTRL = ("o0", "o1"), ("c0", "c1", "c2")


def _literal(rng: random.Random, names: tuple[str, ...]) -> str:
    return ("!" if rng.random() < 0.5 else "") + rng.choice(names)


def _random_spec(seed: int) -> str:
    """Signals o0, o1 and controls c0..c2 (bool); one to three properties of the shapes
    `G(obs -> ctrl)` and `G(obs -> X ctrl)`, each side a literal or a conjunction or
    disjunction of two."""
    rng = random.Random(seed)
    lines = [f"signal {o} : bool" for o in OBS] + [f"control {c} : bool" for c in CTRL]

    def side(names: tuple[str, ...]) -> str:
        a, b = _literal(rng, names), _literal(rng, names)
        return rng.choice([a, f"({a} & {b})", f"({a} | {b})"])

    for k in range(rng.randint(1, 3)):
        nxt = "X " if rng.random() < 0.3 else ""
        lines.append(f"property p{k} : G({side(OBS)} -> {nxt}{side(CTRL)})")
    return "\n".join(lines) + "\n"


def _fewest_changes(shield: Shield, joint: tuple[int, ...], obs: dict[str, bool],
                    proposed: dict[str, bool]) -> int:
    """The fewest controls any control letter keeping every monitor winning changes."""
    game = shield.game
    best = len(CTRL) + 1
    for values in itertools.product((False, True), repeat=len(CTRL)):
        control = dict(zip(CTRL, values, strict=True))
        letter = {**obs, **control}
        after = tuple(a.successor(s, sum(1 << i for i, k in enumerate(a.atoms) if letter[k]))
                      for a, s in zip(game.automata, joint, strict=True))
        if after in game.winning:
            best = min(best, sum(control[c] != proposed[c] for c in CTRL))
    return best


def test_repairs_change_the_fewest_controls_on_random_specs() -> None:
    checked = 0
    for seed in range(80):
        text = _random_spec(seed)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UnprovedShieldWarning)
                shield = Shield.from_spec(parse_spec(text, file=f"random{seed}.ltl"))
        except ShieldError:
            continue  # not enforceable
        checked += 1
        for joint in sorted(shield.game.winning):
            for o_values in itertools.product((False, True), repeat=len(OBS)):
                obs = dict(zip(OBS, o_values, strict=True))
                for p_values in itertools.product((False, True), repeat=len(CTRL)):
                    proposed = dict(zip(CTRL, p_values, strict=True))
                    shield.state = shield.module.State(*joint)
                    sent = shield.step(obs, proposed).control
                    changed = sum(sent[c] != proposed[c] for c in CTRL)
                    assert changed == _fewest_changes(shield, joint, obs, proposed), (
                        text, joint, obs, proposed, sent)
    assert checked >= 40, checked  # most random specs are enforceable


def test_too_many_repair_candidates_is_one_line_error(tmp_path: Path) -> None:
    """Twelve controls in one atom: 4,096 letters, each over its controls' subsets, is
    past the limit: `hprl-ltl compile --shield` says so in one line, writes nothing."""
    names = [f"c{i}" for i in range(12)]
    spec = tmp_path / "big.ltl"
    spec.write_text("signal o : bool\n" + "".join(f"control {c} : bool\n" for c in names)
                    + f"property p : G(o -> !({' & '.join(names)}))\n")
    out = subprocess.run([str(Path(sys.executable).parent / "hprl-ltl"), "compile", str(spec),
                          "--shield", "-o", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=300, check=False)
    assert (out.returncode, out.stdout) == (2, "")
    assert out.stderr == (f"{spec}: error: no shield: the repair would choose among 16773120 "
                          "candidate controls (4096 control letters, each over its controls' "
                          "subsets); a shield takes at most 4096\n")
    assert not (tmp_path / "out").exists()


def test_every_candidate_of_the_shipped_repair_changes_what_is_sent() -> None:
    """Of the shipped spec's candidates (every subset of every witness), those left are
    the ones without which the shield would send another control for some input:
    `brake = 1.0` alone, say, is reached (a lead closer than 15 m, the throttle at 0) but sends
    what the later `throttle = 0.0, brake = 1.0` sends there, so a mutant dropping it
    would survive the proof."""
    from hprl.ltl import load_spec
    from hprl.shield.game import solve
    from hprl.shield.repairs import repairs

    spec = load_spec(Path(__file__).resolve().parents[1] / "specs" / "driving.ltl")
    assert repairs(spec, solve(spec)) == [
        {"brake": 1.0, "throttle": 0.0}, {"brake": 1.0, "throttle": 0.0, "steer": 0.0}]
