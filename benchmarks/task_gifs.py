"""A short GIF per task: its reference controller at work, for docs/tasks.md.

    python benchmarks/task_gifs.py --task VibroFeedRate-v0      # docs/tasks_VibroFeedRate-v0.gif
    python benchmarks/task_gifs.py --all                        # every id of the registry
    python benchmarks/task_gifs.py --task VibroConveyor-v0 --quick --out /tmp   # smoke (tests)

Each GIF is one episode of the task's reference (``agents/task_controllers``; the random
policy for a task without one) at ``difficulty="medium"`` where the task has levels, on the
nominal plant, reset with seed 0: ``--warmup`` s are run without frames (the feeder's
start-up, while no material reaches the scale), then ``--seconds`` s are recorded from the
env's own ``render_mode="rgb_array"`` frames (``--width`` px wide, half as high), every
``round(1 / (fps * control_interval))``-th step, so the GIF plays in real time at about
``--fps`` frames per second.  A caption line gives the time and the step's reward.  Frames
share one adaptive palette of 64 colours (PIL); the GIFs stay well under 1 MB.
``--quick``: the task's tiny ``smoke_kwargs`` and 3 frames.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

import vibrogym  # noqa: E402,F401
from agents import task_controllers as TC  # noqa: E402
from vibrogym.benchmark import random_policy  # noqa: E402
from vibrogym.control import as_controller  # noqa: E402
from vibrogym.env.plugins import TASK_PLUGINS  # noqa: E402

OUT = ROOT / "docs"
# seconds run before recording (the feeder's first material reaches the scale after 2-3 s)
WARMUP = {"VibroFeedRate-v0": 3.0}
CAPTION_PX = 12


def gif_path(out: Path, env_id: str) -> Path:
    return Path(out) / f"tasks_{env_id}.gif"


def record(env_id: str, seconds: float, warmup: float, fps: float, width: int,
           quick: bool = False) -> tuple[list, float]:
    """The RGB frames (with caption) of one reference episode, and the GIF frame period (s)."""
    kwargs = TC.smoke_kwargs(env_id) if quick else {}
    if gym.spec(env_id).kwargs.get("task") in TASK_PLUGINS:
        kwargs["difficulty"] = "medium"
    kwargs.pop("max_episode_steps", None)
    env = gym.make(env_id, render_mode="rgb_array", render_size=(width, width // 2),
                   max_episode_steps=10 ** 6, **kwargs)
    try:
        ctrl = TC.make_controller(env_id, "reference", kwargs.get("difficulty"), None)
    except (NotImplementedError, ValueError):
        ctrl = random_policy(seed=0)
    ctrl = as_controller(ctrl)
    dt = env.unwrapped.cfg.control_interval
    every = max(1, int(round(1.0 / (fps * dt))))
    n_warm = 0 if quick else int(round(warmup / dt))
    n_rec = 3 * every if quick else int(round(seconds / dt))
    obs, info = env.reset(seed=0)
    ctrl.reset(obs, info, env)
    frames = []
    for k in range(n_warm + n_rec):
        obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
        if k >= n_warm and (k - n_warm) % every == 0:
            frames.append(caption(env.render(), f"{env_id}  t = {info['time']:.1f} s  "
                                                 f"r = {r:+.3f}"))
        if term or trunc:
            break
    env.close()
    return frames, every * dt


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """The frame with a white caption strip above it."""
    h, w, _ = frame.shape
    img = Image.new("RGB", (w, h + CAPTION_PX + 4), (255, 255, 255))
    img.paste(Image.fromarray(frame), (0, CAPTION_PX + 4))
    ImageDraw.Draw(img).text((4, 2), text, fill=(0, 0, 0))
    return np.asarray(img)


def write_gif(frames: list, period_s: float, path: Path) -> int:
    """Write ``frames`` as a looping GIF (one 64-colour palette); returns its size in bytes."""
    images = [Image.fromarray(f) for f in frames]
    palette = images[len(images) // 2].quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    quant = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    path.parent.mkdir(parents=True, exist_ok=True)
    quant[0].save(path, save_all=True, append_images=quant[1:], loop=0, optimize=True,
                  duration=int(round(1000 * period_s)))
    return path.stat().st_size


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--task", action="append", help="env id (repeatable)")
    g.add_argument("--all", action="store_true", help="every id of agents/task_controllers")
    p.add_argument("--seconds", type=float, default=4.0, help="recorded simulated time (s)")
    p.add_argument("--warmup", type=float, default=None,
                   help="simulated time before recording (s; default per task: "
                        + ", ".join(f"{k} {v:g}" for k, v in WARMUP.items()) + ", else 0)")
    p.add_argument("--fps", type=float, default=10.0, help="GIF frames per second (about)")
    p.add_argument("--width", type=int, default=320, help="frame width (px)")
    p.add_argument("--out", default=str(OUT), help="output folder (default docs/)")
    p.add_argument("--quick", action="store_true", help="tiny task, 3 frames (tests)")
    args = p.parse_args(argv)
    ids = list(TC.registered()) if args.all else args.task
    for env_id in ids:
        if env_id not in gym.registry:
            p.error(f"--task {env_id!r} is not a registered env id")
        t0 = time.perf_counter()
        warmup = WARMUP.get(env_id, 0.0) if args.warmup is None else args.warmup
        frames, period = record(env_id, args.seconds, warmup, args.fps, args.width, args.quick)
        path = gif_path(Path(args.out), env_id)
        size = write_gif(frames, period, path)
        print(f"{path}: {len(frames)} frames, {period:.2f} s each, {size / 1024:.0f} KiB, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
