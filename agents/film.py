"""A GIF of one episode from the town's highway-env rendering, small enough to keep one per
scenario beside a campaign's results (`hprl run --out`): a frame every `STRIDE` policy
steps, at half the env's screen size, in `COLOURS` colours.

Rendering only reads the world (the tests check that a filmed episode ends as an unfilmed
one), offscreen: no display is needed.
"""

from __future__ import annotations

import io
import os
import time

from PIL import Image

from hprl.agents.town.option_envs.base import TownOptionEnv

#: policy steps between frames (0.6 s of world time at the town's 5 Hz)
STRIDE = 3
#: frames kept at most: past it every second one is dropped and the stride doubles, so the
#: longest mission (240 s) has at most 200 frames (a 200 s route in traffic: about 200 KB)
MAX_FRAMES = 200
#: the env's screen (800 × 600) over this: 400 × 300 frames
REDUCE = 2
COLOURS = 64


class Film:
    """`Program.run`'s `observe`: renders the env in force every `stride` policy steps."""

    def __init__(self) -> None:
        # SDL's offscreen driver, not its default probe of X11 / Wayland (which prints an
        # error on a headless machine), nor "dummy" (CI's usual): highway-env draws
        # nothing under it
        if os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":
            os.environ["SDL_VIDEODRIVER"] = "offscreen"
        self.frames: list[Image.Image] = []
        self.stride, self.steps, self.hz = STRIDE, 0, 5
        self.seconds = 0.0  # CPU s spent rendering: the episode's time leaves it out
        self.env: TownOptionEnv | None = None

    def __call__(self, env: TownOptionEnv) -> None:
        if self.steps % self.stride == 0:
            self._shoot(env)
            if len(self.frames) == MAX_FRAMES:
                self.frames, self.stride = self.frames[::2], 2 * self.stride
        self.steps += 1
        self.env = env

    def gif(self) -> bytes:
        """The GIF, looping, in real time, ending on the episode's last step (the last
        env's viewer is closed)."""
        if self.env is None:
            raise ValueError("no step filmed")
        if (self.steps - 1) % self.stride:
            self._shoot(self.env)
        self.env.close()
        buffer = io.BytesIO()
        self.frames[0].save(buffer, format="GIF", save_all=True,
                            append_images=self.frames[1:], loop=0, optimize=True,
                            duration=round(1000 * self.stride / self.hz))
        return buffer.getvalue()

    def _shoot(self, env: TownOptionEnv) -> None:
        started = time.process_time()
        env.render_mode = "rgb_array"  # the option envs are made without one
        image = env.render()
        assert image is not None
        self.frames.append(Image.fromarray(image).reduce(REDUCE).quantize(COLOURS))
        self.hz = int(env.config["policy_frequency"])
        self.seconds += time.process_time() - started
