"""The program P on the town: missions follow the options' handover graph, the decision
core decides as proved and runs only with its certificate, and the campaign's shielded
runs never violate the spec, with traces that `hprl-ltl monitor` re-checks alike."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import shutil
import socket
import subprocess
import sys
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from hprl.agents import backends, campaign
from hprl.agents.perception import CAP
from hprl.agents.program.core import ProgramError, load_core
from hprl.agents.program.driver import MAX_TIME, QUEUE_CYCLES, time_limit
from hprl.agents.program.mission import JUNCTION_OPTIONS, plan
from hprl.agents.rewards import spec_const
from hprl.agents.scenarios import SCENARIOS
from hprl.agents.town.options import FOLLOWERS
from hprl.agents.town.world import TownRoad
from hprl.ltl import load_spec
from hprl.monitors.trace import check_trace
from hprl.shield import Shield

ROOT = Path(__file__).resolve().parent.parent
PROOFS = ROOT / "proofs"
SPEC_PATH = ROOT / "specs" / "driving.ltl"
SPEC = load_spec(SPEC_PATH)
HPRL = str(Path(sys.executable).parent / "hprl")
CALM = {"light": "green", "speed": 8.0, "dist_lead": 200.0, "lat_gap": 200.0,
        "lane_change": False, "lane_change_away": False, "in_junction": False,
        "priority_ego": 0, "priority_other": 0, "target_gap": 200.0}


def test_missions_follow_the_options_handover_graph() -> None:
    road = TownRoad()
    missions = 0
    points = road.town.entries
    for start, goal in itertools.permutations(points, 2):
        mission = plan(road.planner, start, goal)  # every point reaches every other one
        missions += 1
        assert mission.tasks[0] == mission.tasks[-1] == "drive_straight"
        assert all(b in FOLLOWERS[a] for a, b in itertools.pairwise(mission.tasks))
        junctions = sum(lane in road.town.by_connector for lane in mission.route)
        assert sum(t in JUNCTION_OPTIONS for t in mission.tasks) == junctions
    assert missions == len(points) * (len(points) - 1)
    via = plan(road.planner, "S.w", "U.e", via=("L.a", "L.b", 1))
    assert "change_right_lane" in via.tasks and ("L.a", "L.b", 1) in via.route


def test_a_routes_time_limit_covers_the_queues_at_its_lights() -> None:
    """A fixed MAX_TIME ends routes that are moving with a queue at a light (one through
    S's east approach reached its goal at 327 s); a route without lights keeps MAX_TIME."""
    road = TownRoad()
    through_s = plan(road.planner, "U.e", "S.w")
    cycles = [light.phase.cycle for lane in through_s.route
              if (light := road.signals.light_for(lane)) is not None]
    assert len(cycles) == 1 and time_limit(road, through_s.route) > 327.0
    assert time_limit(road, through_s.route) == MAX_TIME + QUEUE_CYCLES * cycles[0]
    u_only = plan(road.planner, "U.e", "U.n")
    assert time_limit(road, u_only.route) == MAX_TIME


@pytest.fixture(scope="module")
def core_and_shield() -> tuple[ModuleType, Shield]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_core(PROOFS, SPEC, require_proof=False), Shield.from_spec(SPEC)


def test_the_core_waits_at_the_line_for_its_turn(
        core_and_shield: tuple[ModuleType, Shield]) -> None:
    core, shield = core_and_shield
    st, go = shield.state, shield.module.Control(0.5, 0.0, 0.0)
    junction = core.junction_step
    o = shield.observation
    approach, wait, cross = core.APPROACH, core.WAIT, core.CROSS
    assert junction(approach, False, st, o(CALM), go) == approach  # not at the line yet
    assert junction(approach, True, st, o(CALM), go) == cross
    assert junction(approach, True, st, o({**CALM, "light": "red"}), go) == wait
    rival = {**CALM, "in_junction": True, "priority_other": 1}
    assert junction(wait, True, st, o(rival), go) == wait  # a rival goes first
    assert junction(wait, True, st, o({**CALM, "light": "yellow"}), go) == cross
    assert junction(cross, True, st, o({**CALM, "light": "red"}), go) == cross  # committed
    change = core.may_change_lane
    tight = o({**CALM, "lane_change": True, "target_gap": 5.0})
    assert not change(True, 0, st, tight, go)
    assert change(True, 0, st, o({**CALM, "lane_change": True}), go)
    assert not change(False, 3, st, o({**CALM, "lane_change": True}), go)  # blocked < t_eps


def test_the_core_runs_only_with_its_certificate_and_this_specs_contracts(
        tmp_path: Path) -> None:
    tree = tmp_path / "proofs"
    shutil.copytree(PROOFS, tree, ignore=shutil.ignore_patterns("__proofs__"))
    with pytest.raises(ProgramError, match="no passing proof"):
        load_core(tree, SPEC)
    contracts = tree / "generated" / "driving_contracts.py"
    contracts.write_text(contracts.read_text().replace(">= 9.0", ">= 8.0"))
    with pytest.raises(ProgramError, match="not the contracts"):
        load_core(tree, SPEC, require_proof=False)


SETUP = campaign.Setup(SPEC_PATH, PROOFS, require_proof=False)


def test_shielded_runs_never_violate_the_spec_and_traces_recheck_alike(
        tmp_path: Path) -> None:
    """The junction scenarios where the shield acts: shielded, no monitor says violated;
    unshielded, the spec's own monitors catch what the program alone let through. The
    Parquet traces give `check_trace` the online verdicts."""
    todo = campaign.jobs(["red_light_runner", "right_turn_yield"], 2, 40_000, ["dqn"])
    results = campaign.run(SETUP, todo, backends.local(2), record=True)
    shielded = [r for r in results if r.job.shielded]
    assert all(not r.outcome.violations for r in shielded), [
        (r.job, r.outcome.violations) for r in shielded]
    assert sum(sum(r.outcome.interventions.values()) for r in shielded) > 0
    assert any(r.outcome.violations for r in results if not r.job.shielded)
    rows = campaign.summarise(results)
    # the shield's cost beyond the pass-through watch, measured in the same run
    assert all((r.overhead is not None) == r.shielded for r in rows), rows
    assert all(-0.05 < (r.overhead or 0.0) < 0.05 for r in rows), rows
    assert "shield overhead per step, against pass-through: dqn " in "\n".join(
        campaign.render(rows, "proved"))
    written = campaign.write_outputs(tmp_path, SPEC, results, rows, "unproved")
    for result, trace in zip(results, [p for p in written if p.suffix == ".parquet"],
                             strict=True):
        report = check_trace(SPEC, trace)
        assert report.steps == result.outcome.steps
        assert {r.property: r.verdict.value for r in report.results} == (
            result.outcome.verdicts)
    assert json.loads((tmp_path / "results.json").read_text())[0]["scenario"] == (
        "red_light_runner")
    with (tmp_path / "episodes.csv").open(encoding="utf-8") as stream:
        episodes = list(csv.DictReader(stream))
    assert [(e["scenario"], int(e["seed"]), e["end"]) for e in episodes] == [
        (r.job.scenario, r.job.seed, r.outcome.end) for r in results]
    # the same seeds in one process: the same episodes
    again = campaign.run(SETUP, todo[:2], backends.local(1))
    assert [r.outcome.steps for r in again] == [r.outcome.steps for r in results[:2]]


def test_every_scenario_starts_and_states_what_it_exercises() -> None:
    for scn in SCENARIOS.values():
        env, _, mission = campaign.start(scn, 40_000)
        env.close()
        assert scn.properties and set(scn.properties) <= set(SPEC.properties), scn.name
        assert mission.tasks, scn.name


def free_port() -> int:
    """A local TCP port nothing listens on (bound, then released)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_hprl_run_refuses_what_it_cannot_run(tmp_path: Path) -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([HPRL, "run", *args], capture_output=True, text=True,
                              timeout=300, check=False, cwd=ROOT)

    unproved = tmp_path / "proofs"
    shutil.copytree(PROOFS, unproved, ignore=shutil.ignore_patterns("__proofs__"))
    for args, message in ((["no_such"], "unknown scenario 'no_such'"),
                          (["--algo", "ppo"], "unknown algo 'ppo'"),
                          (["--proofs", str(unproved)], "no passing proof"),
                          (["--proofs", str(tmp_path / "none")], "cannot read"),
                          (["--first-seed", "-1"], "out of range"),
                          (["--backend", "dask"], "unknown backend 'dask'"),
                          (["--shield", "maybe"], "unknown shield setting 'maybe'"),
                          (["--ray-address", "auto"], "--ray-address goes with --backend ray"),
                          (["--backend", "ray", "--ray-address", "nohost"],
                           "expected auto, HOST:PORT or ray://HOST:PORT"),
                          (["--backend", "ray", "--ray-address", f"127.0.0.1:{free_port()}"],
                           "nothing takes a connection at 127.0.0.1:")):
        out = run(*args)
        assert out.returncode == 2, (args, out.stderr)
        assert message in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    out = run("lead_braking", "--seeds", "1", "--algo", "ddpg", "--allow-unproved", "--json",
              "--workers", "1")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [(r["scenario"], r["algo"], r["shielded"]) for r in rows] == [
        ("lead_braking", "ddpg", True), ("lead_braking", "ddpg", False)]
    for key in ("episodes", "success_rate", "collisions", "red_light_crossings",
                "interventions"):
        assert key in rows[0]
    assert rows[0]["shield"] == "unproved" and np.isfinite(rows[0]["ms_per_step"])
    out = run("lead_braking", "--seeds", "1", "--algo", "ddpg", "--allow-unproved", "--json",
              "--workers", "1", "--shield", "off", "--shield", "off", "--out",
              str(tmp_path / "off"))
    assert out.returncode == 0, out.stderr
    assert [(r["scenario"], r["shielded"], r["episodes"]) for r in json.loads(out.stdout)] == [
        ("lead_braking", False, 1)]  # one setting, once
    assert list((tmp_path / "off" / "gifs" / "lead_braking").iterdir())  # filmed unshielded


def test_hprl_run_lists_each_scenario_with_its_traffic() -> None:
    """`--list` is where a user finds what `--vehicles` overrides: one line per scenario,
    the traffic count on the lines of scenarios that have traffic."""
    out = subprocess.run([HPRL, "run", "--list"], capture_output=True, text=True, timeout=120,
                         check=True, cwd=ROOT).stdout.splitlines()
    assert [line.split()[0] for line in out] == list(SCENARIOS)
    for line, scn in zip(out, SCENARIOS.values(), strict=True):
        assert line.endswith(f"({scn.vehicles} traffic cars)") == (scn.vehicles > 0), line


def test_the_docs_example_runs() -> None:
    """docs/program.md's Python example, with the unproved text (the test tree has no
    certificates; `hprl run`'s refusal of that is tested above)."""
    text = (ROOT / "docs" / "program.md").read_text(encoding="utf-8")
    example = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert "require_proof=True" in example
    example = example.replace("require_proof=True", "require_proof=False").replace(
        "seeds=3", "seeds=1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        subprocess.run([sys.executable, "-c", example], cwd=ROOT, check=True, timeout=600,
                       capture_output=True)


def test_the_program_changes_lanes_around_a_lead_that_blocks_it() -> None:
    """Held behind a crawling lead for t_eps, the program re-plans through the free lane
    and the lane change takes it past (the mission had no lane change)."""
    scn = SCENARIOS["lane_change_slow_lead"]
    env, _, mission = campaign.start(scn, 40_000)
    env.close()
    assert not set(mission.tasks) & {"change_left_lane", "change_right_lane"}
    result = campaign.run_episode(SETUP, campaign.Job(scn.name, "dqn", True, 40_000))
    assert result.succeeded and result.outcome.tasks_done == len(mission.tasks) + 2


@pytest.mark.parametrize("kick", [0.5, -0.5])
def test_the_program_recovers_from_a_half_radian_kick(kick: float,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Kicked 0.5 rad off its lane (out of every option's operating set) with a lateral
    slip and 0.4 s of lost actuation, the ego is steered back by the program and its
    mission goes on to the goal, shielded and not (the trained drive_straight alone left
    the road in 8 of 10 such episodes)."""
    kicked = {"kind": "control_loss", "at": [2.0, 6.0], "heading": [kick, kick],
              "slip": [-0.5, 0.5], "lost": 0.4}
    monkeypatch.setitem(SCENARIOS, "control_loss", dataclasses.replace(
        SCENARIOS["control_loss"], events=(kicked,)))
    for seed, shielded in itertools.product((40_000, 40_001), (True, False)):
        result = campaign.run_episode(SETUP, campaign.Job("control_loss", "dqn", shielded,
                                                          seed))
        assert result.succeeded, (seed, shielded, result.outcome.end)


def test_the_unprotected_left_turn_waits_for_the_oncoming_car() -> None:
    """unprotected_left runs S on the permissive plan: the ego reaches its line first,
    the oncoming car crosses the junction before the ego turns, and the mission reaches
    its goal."""
    scn = SCENARIOS["unprotected_left"]
    _, make = campaign.prepare(SETUP, "dqn")
    for seed in (40_000, 40_001):
        env, obs, mission = campaign.start(scn, seed)
        assert env.road.signal_plan == "permissive"
        road, seen = env.road, set()

        def observe(_: object, road: TownRoad = road, seen: set[object] = seen) -> None:
            seen.update(road.vehicles)

        out = make(True).run(env, obs, mission, seed, observe=observe)
        oncoming = [v for v in seen if v is not env.ego
                    and road.town.entries["S.n"] in getattr(v, "route_plan", ())]
        assert out.success and len(oncoming) == 1, (seed, out.end, oncoming)
        assert env.ego.arrived_at["S"] < oncoming[0].arrived_at["S"]  # the ego was first
        assert oncoming[0].entered["S"] < env.ego.entered["S"]  # yet it went second


@pytest.mark.parametrize("algo", ["dqn", "ddpg"])
def test_the_program_passes_on_the_oncoming_lane_in_a_gap(algo: str) -> None:
    """passing: held behind the stopped car, the program lets oncoming cars go by, then
    passes through the passing lane and changes back; while the ego's body is in the
    oncoming lane no oncoming car comes within SAFE_GAP_LON of it."""
    from hprl.agents.town.perception import facing

    scn = SCENARIOS["passing"]
    _, make = campaign.prepare(SETUP, algo)
    waited = 0
    (lane, base), = TownRoad().town.passing.items()  # the same map in every episode
    geometry = TownRoad().town.lane(lane)
    for seed in (40_000, 40_001, 40_002):
        env, obs, mission = campaign.start(scn, seed)
        road, ego = env.road, env.ego
        seen: dict[str, Any] = {"passed": set(), "gaps": [], "on_passing_lane": False}

        def observe(_: object, road: TownRoad = road, ego: Any = ego,
                    seen: dict[str, Any] = seen) -> None:
            s_ego = geometry.local_coordinates(ego.position)[0]
            oncoming = [v for v in road.vehicles if v.lane_index in road.town.oncoming[base]]
            ahead = [geometry.local_coordinates(v.position)[0] - s_ego - ego.LENGTH
                     for v in oncoming]
            if facing(road, ego):
                seen["gaps"] += [gap for gap in ahead if gap > -ego.LENGTH]
            seen["on_passing_lane"] |= ego.lane_index == lane
            if not seen["on_passing_lane"]:
                seen["passed"] |= {v for v, gap in zip(oncoming, ahead, strict=True)
                                   if gap < -ego.LENGTH}

        out = make(True).run(env, obs, mission, seed, observe=observe)
        assert out.success and seen["on_passing_lane"], (seed, out.end)
        assert min(seen["gaps"], default=CAP) >= spec_const("SAFE_GAP_LON"), seed
        waited += bool(seen["passed"])
    assert waited  # at least one start let an oncoming car by first


def test_no_lane_change_begins_closer_to_the_lead_than_the_options_can_clear() -> None:
    """passing seed 40015: stopped 6.0 m behind the car, under the 6.5 m the lane changes
    were trained to clear, the DQN's change clipped its corner; the program waits."""
    result = campaign.run_episode(SETUP, campaign.Job("passing", "dqn", True, 40_015))
    assert result.outcome.end == "time limit" and result.outcome.tasks_done == 0


@pytest.mark.parametrize("seed", [40_001, 40_030])
def test_a_car_in_the_box_clears_it_before_a_red_light_runner(seed: int) -> None:
    """red_light_runner: drive_straight's lead, in the box when the runner comes, waited
    there for it (the runner goes first) while the runner braked behind it, for good."""
    result = campaign.run_episode(SETUP, campaign.Job("red_light_runner", "dqn", True, seed))
    assert result.succeeded, result.outcome.end


def test_the_sudden_obstacle_appears_on_the_link_with_room_to_pass() -> None:
    """obstacle_sudden says "30-45 m ahead of the ego on the link": with the ego started
    anywhere on the link, two in three obstacles landed past its end or within its last
    30 m (in the merge, or on U's single-lane approach: no way around, or a lane change
    that ran off the link's end and the road); it starts in the link's first 20 m."""
    from highway_env.vehicle.objects import Obstacle

    from hprl.agents.world import StopLine

    scn = SCENARIOS["obstacle_sudden"]
    _, make = campaign.prepare(SETUP, "dqn")
    for seed in range(40_000, 40_008):
        env, obs, mission = campaign.start(scn, seed)
        make(True).run(env, obs, mission, seed, max_time=3.0)  # the event is at 1-2 s
        [obstacle] = [o for o in env.road.objects
                      if isinstance(o, Obstacle) and not isinstance(o, StopLine)]
        index = env.road.network.get_closest_lane_index(obstacle.position, obstacle.heading)
        lane = env.road.network.get_lane(index)
        assert index[:2] == ("L.a", "L.b"), (seed, index)
        assert lane.length - lane.local_coordinates(obstacle.position)[0] >= 30.0, seed


def test_no_lane_change_is_begun_without_room_to_finish_it() -> None:
    """Blocked near the link's end (these three seeds of lane_change_slow_lead), a lane
    change around the crawling lead ran past the link into the merge and off the road: the
    program begins one only with LANE_CHANGE_ROOM of target lane ahead, else waits."""
    for seed in (40_020, 40_031, 40_039):
        result = campaign.run_episode(SETUP, campaign.Job("lane_change_slow_lead", "dqn",
                                                          True, seed))
        assert result.succeeded, (seed, result.outcome.end)


def test_an_option_begun_outside_its_initiation_set_is_counted() -> None:
    """unprotected_left seed 40010, DQN shielded: drive_straight pulls away from the
    shield's hold short of the line and reaches its handover point 0.415 m off centre
    (the trigger box allows 0.4); the left turn begins there, outside its initiation set,
    and leaves the road. The episode counts that one option; unshielded, the same mission
    begins every option inside its set and reaches the goal."""
    job = campaign.Job("unprotected_left", "dqn", True, 40_010)
    shielded = campaign.run_episode(SETUP, job).outcome
    assert (shielded.end, shielded.outside_initiation) == ("off road", 1)
    unshielded = campaign.run_episode(SETUP, dataclasses.replace(job, shielded=False))
    assert unshielded.succeeded and unshielded.outcome.outside_initiation == 0
