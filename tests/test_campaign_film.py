"""`hprl run --out`'s GIFs: one filmed episode per scenario, a multi-frame GIF of the town
at the film's size, the same episode as unfilmed, and no rendering without `--out`."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest
from highway_env.envs.common.abstract import AbstractEnv
from PIL import Image

from hprl import run_cli
from hprl.agents import backends, campaign, film
from hprl.ltl import load_spec

ROOT = Path(__file__).resolve().parent.parent
PROOFS = ROOT / "proofs"
SPEC_PATH = ROOT / "specs" / "driving.ltl"
SETUP = campaign.Setup(SPEC_PATH, PROOFS, require_proof=False)
SCENARIO = "red_light_runner"  # short: about 300 policy steps a mission


def _timeless(result: campaign.EpisodeResult) -> campaign.Outcome:
    return dataclasses.replace(result.outcome, shield_seconds=0.0)


def test_a_filmed_episode_is_the_same_episode_and_its_gif_shows_the_town(
        tmp_path: Path) -> None:
    todo = campaign.jobs([SCENARIO], 1, 40_000, ["dqn"])
    assert campaign.filmed(todo) == {campaign.Job(SCENARIO, "dqn", True, 40_000)}
    plain = campaign.run(SETUP, todo, record=True)
    shot = campaign.run(SETUP, todo, record=True, film=campaign.filmed(todo))
    assert [_timeless(r) for r in shot] == [_timeless(r) for r in plain]
    assert [r.gif is not None for r in shot] == [True, False]
    assert all(r.gif is None for r in plain)
    written = campaign.write_outputs(tmp_path, load_spec(SPEC_PATH), shot,
                                     campaign.summarise(shot), "unproved")
    path = tmp_path / "gifs" / SCENARIO / "dqn_shielded_40000.gif"
    assert path in written and path.read_bytes() == shot[0].gif
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.size == (400, 300)
        assert gif.n_frames > 1 and gif.info["duration"] == 600  # 3 steps at 5 Hz
        lanes = np.asarray(gif.convert("RGB"))
    assert (lanes.min(axis=2) > 150).sum() > 1000  # lane markings (halved): drawn, not blank
    assert not list(tmp_path.rglob(".*.tmp*"))


def test_hprl_run_films_only_with_out(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    def no_render(self: AbstractEnv) -> None:
        raise AssertionError("rendered without --out")

    args = ([SCENARIO], 1, 40_000, backends.local(), ["dqn"], PROOFS, True)
    with monkeypatch.context() as patch:
        patch.setattr(AbstractEnv, "render", no_render)
        run_cli.campaign_rows(*args, out=None, as_json=True)
    run_cli.campaign_rows(*args, out=tmp_path, as_json=True)
    assert "1 GIF under" in capsys.readouterr().err
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.gif")] == [
        f"gifs/{SCENARIO}/dqn_shielded_40000.gif"]


class _Screen:
    """A stand-in env: a different frame each render, at the town's screen size."""

    render_mode: str | None = None

    def __init__(self) -> None:
        self.config, self.shots = {"policy_frequency": 5}, 0

    def render(self) -> np.ndarray:
        self.shots += 1
        return np.full((600, 800, 3), self.shots % 256, dtype=np.uint8)

    def close(self) -> None:
        pass


def test_the_longest_mission_keeps_at_most_max_frames() -> None:
    """A 240 s mission at 5 Hz: the stride doubles twice, the GIF stays in real time."""
    camera, screen = film.Film(), _Screen()
    for _ in range(1200):
        camera(screen)  # type: ignore[arg-type]
    data = camera.gif()
    assert camera.stride == 4 * film.STRIDE and len(camera.frames) <= film.MAX_FRAMES
    with Image.open(io.BytesIO(data)) as gif:
        assert gif.n_frames == len(camera.frames) and gif.info["duration"] == 2400
