"""`hprl report`: `hprl run --out` folders over different seeds combined into the table one
run over all their seeds gives (`campaign.summarise` on every episode is the oracle), and
what cannot be combined refused in one line."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from hprl.agents import campaign
from hprl.ltl import load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC_PATH = ROOT / "specs" / "driving.ltl"
SETUP = campaign.Setup(SPEC_PATH, ROOT / "proofs", require_proof=False)
HPRL = str(Path(sys.executable).parent / "hprl")


def _same(row: dict[str, Any], expected: dict[str, Any]) -> None:
    """Equal, floats to rounding: a weighted mean is not summed in np.mean's order."""
    assert row.keys() == expected.keys()
    for key, value in expected.items():
        assert row[key] == (pytest.approx(value) if isinstance(value, float) else value), key


@pytest.fixture(scope="module")
def episodes() -> list[campaign.EpisodeResult]:
    """Three seeds of one scenario, shielded and not; one unshielded episode counted as
    failed, so that times to goal average over goals, not episodes."""
    done = campaign.run(SETUP, campaign.jobs(["lead_braking"], 3, 40_000, ["ddpg"]))
    failed = next(i for i, r in enumerate(done) if not r.job.shielded and r.job.seed == 40_001)
    r = done[failed]
    done[failed] = dataclasses.replace(
        r, succeeded=False, outcome=dataclasses.replace(r.outcome, success=False))
    return done


def test_rows_of_runs_over_different_seeds_combine_into_the_rows_of_one_run(
        episodes: list[campaign.EpisodeResult], tmp_path: Path) -> None:
    whole = [r.as_dict() for r in campaign.summarise(episodes)]
    assert whole[1]["success_rate"] == pytest.approx(2 / 3)  # the failure is in the oracle
    first = [r for r in episodes if r.job.seed == 40_000]
    rest = [r for r in episodes if r.job.seed != 40_000]  # uneven parts: weights matter
    combined = campaign.combine([*campaign.summarise(first), *campaign.summarise(rest)])
    assert len(combined) == len(whole) == 2
    for row, expected in zip(combined, whole, strict=True):
        _same(row.as_dict(), expected)
    spec = load_spec(SPEC_PATH)
    for name, part in (("a", first), ("b", rest)):
        campaign.write_outputs(tmp_path / name, spec, part, campaign.summarise(part),
                               "unproved")
    out = subprocess.run([HPRL, "report", str(tmp_path / "a"), str(tmp_path / "b"), "--json"],
                         capture_output=True, text=True, timeout=300, check=True)
    for row, expected in zip(json.loads(out.stdout), whole, strict=True):
        _same(row, {**expected, "shield": "unproved"})


def test_hprl_report_refuses_what_it_cannot_combine(
        episodes: list[campaign.EpisodeResult], tmp_path: Path) -> None:
    spec = load_spec(SPEC_PATH)
    run = tmp_path / "run"
    campaign.write_outputs(run, spec, episodes, campaign.summarise(episodes), "proved")
    row = json.loads((run / "results.json").read_text())[0]
    broken: dict[str, Path] = {}
    for name, rows in (("missing", '[{"scenario": "lead_braking"}]'),
                       ("mistyped", json.dumps([{**row, "episodes": "ten"}])),
                       ("unlabelled", json.dumps([{**row, "shield": None}])),
                       ("uncounted", json.dumps([row]))):
        broken[name] = tmp_path / name
        broken[name].mkdir()
        (broken[name] / "results.json").write_text(rows)
        (broken[name] / "episodes.csv").write_text("scenario,algo,shielded,seed\n")
    for args, message in (
            ([run, run], f"{run} and {run} both ran lead_braking ddpg shielded seed 40000"),
            ([run, tmp_path / "none"], f"cannot read {tmp_path / 'none' / 'results.json'}"),
            ([run / "episodes.csv"], f"{run / 'episodes.csv'}: not a folder"),
            ([broken["missing"]], "results.json: not the output of `hprl run --out` (row "
                                  "0.algo: Field required)"),
            ([broken["mistyped"]], "(row 0.episodes: Input should be a valid integer)"),
            ([broken["unlabelled"]], "(shield labels ['None'])"),
            ([broken["uncounted"]], "(0 episodes in episodes.csv, 3 in results.json)")):
        out = subprocess.run([HPRL, "report", *map(str, args)], capture_output=True,
                             text=True, timeout=300, check=False)
        assert out.returncode == 2 and out.stdout == "", (args, out.stderr)
        assert out.stderr.strip().splitlines() == [out.stderr.strip()], out.stderr
        assert message in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_a_run_that_did_not_count_handovers_reads_and_combines_as_not_counted(
        episodes: list[campaign.EpisodeResult], tmp_path: Path) -> None:
    """results.json of an `hprl run` older than `outside_initiation` reads as None, and a
    combination with it stays None: never a 0 that was not measured."""
    rows = campaign.summarise(episodes)
    campaign.write_outputs(tmp_path, load_spec(SPEC_PATH), episodes, rows, "proved")
    results = tmp_path / "results.json"
    older = [{k: v for k, v in row.items() if k != "outside_initiation"}
             for row in json.loads(results.read_text())]
    results.write_text(json.dumps(older))
    read, _, _ = campaign.read_outputs(tmp_path)
    assert [r.outside_initiation for r in read] == [None, None]
    assert [r.outside_initiation for r in campaign.combine([*read, *rows])] == [None, None]
    counted = [r.outside_initiation for r in rows]
    assert None not in counted
    assert [r.outside_initiation for r in campaign.combine([*rows, *rows])] == [
        2 * (n or 0) for n in counted]
