"""The paper's five properties on the worked traces of docs/semantics.md."""

from __future__ import annotations

from pathlib import Path

import pytest

from hprl.ltl import Lasso, holds, load_spec, parse_formula

SPEC = load_spec(Path(__file__).resolve().parents[1] / "specs" / "driving.ltl")


P = "priority_other > priority_ego"


def trace(atoms: tuple[str, ...], rows: list[str]) -> list[dict[str, bool]]:
    """Rows of 0/1 columns, one column per atom."""
    return [{a: bit == "1" for a, bit in zip(atoms, row.split(), strict=True)} for row in rows]


# (property, atoms, prefix rows, loop rows, expected) — the same tables as the docs
EXAMPLES = [
    # 1. red light: stopped from the step the light turns red until it is no longer red
    ("red_light", ("T_red", "e_stop"), ["0 0", "1 1", "1 1", "0 0"], ["0 0"], True),
    ("red_light", ("T_red", "e_stop"), ["0 0", "1 1", "1 0", "0 0"], ["0 0"], False),
    # ... not required at the step the light turns green again (standard R would require it)
    ("red_light", ("T_red", "e_stop"), ["0 0", "1 1", "0 0"], ["0 0"], True),
    # 2. lead vehicle becomes unsafe at step 1; braking until a lane change releases it
    ("lon_distance", ("D_lon", "L_e", "e_stop_lon"), ["1 0 0", "0 0 1", "0 1 0"], ["0 1 0"], True),
    ("lon_distance", ("D_lon", "L_e", "e_stop_lon"), ["1 0 0", "0 0 1", "0 0 0"], ["1 0 0"], False),
    # 3. lateral gap becomes unsafe; no steering until a lane change away is triggered
    ("lat_distance", ("D_lat", "L_ev", "e_stop_lat"), ["1 0 0", "0 0 1", "0 1 0"], ["1 0 0"], True),
    ("lat_distance", ("D_lat", "L_ev", "e_stop_lat"), ["1 0 0", "0 0 0"], ["1 0 0"], False),
    # 4. at a junction with a higher-priority vehicle: stopped until the junction is clear
    (
        "junction_priority",
        ("J_ev", P, "e_stop"),
        ["1 1 1", "1 0 1", "0 0 0"],
        ["0 0 0"],
        True,
    ),
    (
        "junction_priority",
        ("J_ev", P, "e_stop"),
        ["1 1 1", "1 0 0", "0 0 0"],
        ["0 0 0"],
        False,
    ),
    # 5. lane change requested without clearance: stopped until the target lane is clear
    ("lane_clearance", ("L_e", "C_eps", "e_stop"), ["1 0 1", "1 0 1", "1 1 0"], ["0 1 0"], True),
    ("lane_clearance", ("L_e", "C_eps", "e_stop"), ["1 0 1", "1 0 0"], ["0 1 0"], False),
]


@pytest.mark.parametrize(("name", "atoms", "prefix", "loop", "expected"), EXAMPLES)
def test_worked_examples(
    name: str, atoms: tuple[str, ...], prefix: list[str], loop: list[str], expected: bool
) -> None:
    f = SPEC.properties[name].formula
    assert sorted(atoms) == [a.atom_key for a in f.atoms()]
    assert holds(f, Lasso(trace(atoms, prefix), trace(atoms, loop))) is expected


def test_standard_release_would_reject_the_release_step() -> None:
    """Why the paper needs Rbar: with R, the stop is demanded also at the green step."""
    f = parse_formula("G((!T_red & X T_red) -> X(!T_red R e_stop))")
    atoms = ("T_red", "e_stop")
    assert holds(
        SPEC.properties["red_light"].formula,
        Lasso(trace(atoms, ["0 0", "1 1"]), trace(atoms, ["0 0"])),
    )
    assert not holds(f, Lasso(trace(atoms, ["0 0", "1 1"]), trace(atoms, ["0 0"])))
