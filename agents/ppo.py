"""PPO baseline (Stable-Baselines3) on the native vector env: ``train`` and ``evaluate``.

    python agents/ppo.py train --total-timesteps 100000 --num-envs 8 --out agents/models/ppo
    python agents/ppo.py evaluate --out agents/models/ppo --episodes 5
    python agents/ppo.py train --seeds 0,1,2,3 --workers 2 --out runs/ppo   # one job per seed
    python agents/ppo.py train --seeds 0:15 --address tcp://scheduler:8786 --out runs/ppo

Every field of :class:`PPOArgs` is a CLI flag.  Training runs on
``gymnasium.make_vec(env_id, num_envs, autoreset_mode="same_step")`` through
:class:`vibrogym.env.sb3_adapter.SB3VecEnv` (one batched DEM call per step for all
envs), with VecNormalize of observations and rewards as the YAML says, on the CPU
with ``torch.set_num_threads(1)``; checkpoints and the final model are saved
together with the VecNormalize statistics; ``monitor.csv`` (SB3 VecMonitor: episode
reward, length, wall time) is the learning curve.  Needs the ``rl`` extra.

Scale-out: ``--seeds`` (a list or FIRST:LAST) trains one job per seed, into
``OUT/seed_<k>``, on the distributed engine of ``vibrogym sweep`` (a local Dask
cluster of ``--workers`` single-thread processes, or the scheduler at ``--address``):
a user who outgrows one machine changes one flag.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:          # `python agents/ppo.py` from the repo root
    sys.path.insert(0, str(HERE.parent))


@dataclass
class PPOArgs:
    """Arguments of ``agents/ppo.py`` (each one a ``--flag``)."""
    command: str = "train"                                # train | evaluate
    env_id: str = "VibroConveyor-v0"
    num_envs: int = 8
    total_timesteps: int = 100_000
    seed: int = 0
    hyperparams: str = str(HERE / "hyperparams" / "ppo.yml")
    out: str = str(HERE / "models" / "ppo_setpoint")      # model dir: model.zip, vecnormalize.pkl
    fidelity: str = "fast"                                # env kwarg: fidelity preset
    n_particles: int = 0                                  # env kwarg; 0 = the env's default
    control_interval: float = 0.05                        # env kwarg (s)
    checkpoint_every: int = 0                             # env-steps between checkpoints; 0 = none
    tensorboard: str = ""                                 # log dir; empty = no TensorBoard
    episodes: int = 5                                     # evaluate: episodes
    progress: bool = True
    env_kwargs: dict = field(default_factory=dict)        # extra env kwargs (JSON on the CLI)
    seeds: str = ""                                       # train: one job per seed (0,1 or 0:7)
    workers: int = 0                                      # local Dask workers for --seeds (0 = all cores)
    address: str = ""                                     # Dask scheduler for --seeds

    def env_config(self) -> dict:
        kw = dict(fidelity=self.fidelity, control_interval=self.control_interval)
        if self.n_particles:
            kw["n_particles"] = self.n_particles
        kw.update(self.env_kwargs)
        return kw


def parse_args(argv=None) -> PPOArgs:
    parser = argparse.ArgumentParser(description="PPO baseline for the vibrogym envs")
    parser.add_argument("command", choices=("train", "evaluate"))
    for f in dataclasses.fields(PPOArgs):
        if f.name == "command":
            continue
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if f.type in ("bool", bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default)
        elif f.type in ("dict", dict):
            parser.add_argument(flag, type=json.loads, default=default, help="JSON object")
        else:
            kind = {"int": int, "float": float, "str": str}[f.type if isinstance(f.type, str)
                                                          else f.type.__name__]
            parser.add_argument(flag, type=kind, default=default)
    return PPOArgs(**vars(parser.parse_args(argv)))


def load_hyperparams(path: str, env_id: str) -> dict:
    import yaml
    with open(path) as fh:
        table = yaml.safe_load(fh)
    key = env_id.split(":")[-1]
    if key not in table:
        raise ValueError(f"hyperparams file {path} has no entry {key!r}; has {sorted(table)}")
    return dict(table[key])


def _vec_env(args: PPOArgs):
    import gymnasium as gym

    import vibrogym  # noqa: F401
    from vibrogym.env.sb3_adapter import SB3VecEnv
    return SB3VecEnv(gym.make_vec(f"vibrogym:{args.env_id.split(':')[-1]}",
                                  num_envs=args.num_envs, autoreset_mode="same_step",
                                  **args.env_config()))


def train(args: PPOArgs) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(1)
    hp = load_hyperparams(args.hyperparams, args.env_id)
    norm = hp.pop("normalize", None)
    policy = hp.pop("policy", "MlpPolicy")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    venv = VecMonitor(_vec_env(args), filename=str(out / "monitor.csv"))
    if norm:
        venv = VecNormalize(venv, gamma=hp.get("gamma", 0.99), **norm)
    model = PPO(policy, venv, seed=args.seed, verbose=0, device="cpu",
                tensorboard_log=args.tensorboard or None, **hp)
    callbacks = []
    if args.checkpoint_every:
        callbacks.append(CheckpointCallback(max(1, args.checkpoint_every // args.num_envs),
                                            str(out / "checkpoints"), name_prefix="ppo",
                                            save_vecnormalize=True))
    try:
        import rich  # noqa: F401  (SB3's progress bar needs rich and tqdm)
        progress = args.progress
    except ImportError:
        progress = False
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.total_timesteps, callback=callbacks or None,
                progress_bar=progress)
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    if norm:
        venv.save(str(out / "vecnormalize.pkl"))
    summary = {"env_id": args.env_id, "total_timesteps": args.total_timesteps,
               "num_envs": args.num_envs, "wall_time_s": wall, "env_kwargs": args.env_config(),
               "seed": args.seed}
    (out / "train.json").write_text(json.dumps(summary, indent=1))
    venv.close()
    return summary


def evaluate(args: PPOArgs) -> dict:
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    import vibrogym  # noqa: F401
    torch.set_num_threads(1)
    out = Path(args.out)
    model = PPO.load(out / "model.zip", device="cpu")
    stats = None
    if (out / "vecnormalize.pkl").exists():
        stats = VecNormalize.load(str(out / "vecnormalize.pkl"), _vec_env(
            dataclasses.replace(args, num_envs=1)))
        stats.training = False
        stats.norm_reward = False
    env = gym.make(f"vibrogym:{args.env_id.split(':')[-1]}", **args.env_config())
    returns, errors = [], []
    for ep in range(args.episodes):
        obs, info = env.reset(seed=args.seed + ep)
        done, ret, err = False, 0.0, []
        while not done:
            o = stats.normalize_obs(obs[None]) if stats is not None else obs[None]
            action, _ = model.predict(o, deterministic=True)
            obs, r, term, trunc, info = env.step(action[0])
            ret += r
            if "setpoint" in info and info["time"] > 1.0:
                err.append(abs(info["conveying_velocity"] - info["setpoint"]) / info["setpoint"])
            done = term or trunc
        returns.append(ret)
        errors.append(float(np.mean(err)) if err else float("nan"))
    return {"episodes": args.episodes, "mean_return": float(np.mean(returns)),
            "std_return": float(np.std(returns)), "tracking_error": float(np.nanmean(errors)),
            "tracking_error_std": float(np.nanstd(errors))}


def _train_job(args: PPOArgs) -> dict:
    """One training job on a Dask worker (numba kept to the worker's one thread)."""
    from vibrogym.studies.engine import limit_numba_threads
    limit_numba_threads()
    return train(args)


def train_many(args: PPOArgs) -> list[dict]:
    """One training job per seed of ``args.seeds``, into ``OUT/seed_<k>``, on a local Dask
    cluster (``workers``) or the scheduler at ``address``."""
    from vibrogym.studies.engine import dask_client, default_workers
    from vibrogym.studies.sweep import parse_seeds
    seeds = parse_seeds(args.seeds)
    jobs = [dataclasses.replace(args, seed=k, seeds="", progress=False,
                                out=str(Path(args.out) / f"seed_{k}")) for k in seeds]
    n = min(len(jobs), args.workers or default_workers())
    with dask_client(n, args.address or None) as client:
        futures = client.map(_train_job, jobs, pure=False)
        return [f.result() for f in futures]


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.command == "train":
        result = train_many(args) if args.seeds else train(args)
    else:
        result = evaluate(args)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
