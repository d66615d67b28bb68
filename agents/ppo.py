"""PPO baseline (Stable-Baselines3) on the native vector env: ``train`` and ``evaluate``.

    python agents/ppo.py train --total-timesteps 100000 --num-envs 8 --out agents/models/ppo
    python agents/ppo.py evaluate --out agents/models/ppo --episodes 5 --json
    python agents/ppo.py train --seeds 0,1,2,3 --workers 2 --out runs/ppo   # one job per seed
    python agents/ppo.py train --seeds 0:15 --address tcp://scheduler:8786 --out runs/ppo

The general training program (PPO, SAC, TQC, RecurrentPPO, frame stacking, plant
splits, resumable checkpoints, learning curves) is ``agents/train.py``; this one stays
for the committed ``agents/models/ppo_*`` models and their commands.  Of the rl-zoo3
keys of the YAML it uses ``policy`` and ``normalize``; ``n_timesteps``, ``n_envs`` and
``env_kwargs`` are this program's flags instead.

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

Evaluation runs the saved model as a :class:`vibrogym.control.SB3Policy` (deterministic
actions, observations normalised with the saved statistics) in the one episode loop,
:func:`vibrogym.control.run_episode`, on the env of the model's training record
(``train.json``: env id and env kwargs) unless ``--env-id`` or an env flag given on the
command line overrides it (env flags override single kwargs, ``--env-kwargs`` is merged
in).  A missing or unreadable model or record is one line on stderr and exit status 2;
``--json`` prints one JSON object (null for an undefined number, never NaN).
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

from agents.cli_flags import add_dataclass_flags  # noqa: E402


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
    json: bool = False                                    # print one JSON object
    given: frozenset = field(default=frozenset(), compare=False, repr=False,
                             metadata={"cli": False})     # the flags given on the command line

    def env_config(self) -> dict:
        kw = dict(fidelity=self.fidelity, control_interval=self.control_interval)
        if self.n_particles:
            kw["n_particles"] = self.n_particles
        kw.update(self.env_kwargs)
        return kw


def parse_args(argv=None) -> PPOArgs:
    parser = argparse.ArgumentParser(description="PPO baseline for the vibrogym envs")
    parser.add_argument("command", choices=("train", "evaluate"))
    add_dataclass_flags(parser, PPOArgs, skip=("command",))
    given = vars(parser.parse_args(argv))
    return PPOArgs(**given, given=frozenset(given) - {"command"})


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
    for zoo_key in ("n_timesteps", "n_envs", "env_kwargs", "frame_stack"):
        hp.pop(zoo_key, None)       # rl-zoo3 keys of the file: this program's flags set them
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


class ModelError(ValueError):
    """A saved model, its statistics or its training record is missing or unreadable."""


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def load_record(model_dir) -> dict | None:
    """The training record ``train.json`` of ``model_dir`` (None if there is none)."""
    path = Path(model_dir) / "train.json"
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ModelError(f"cannot read the training record {path}: {_one_line(exc)}") from None
    if not isinstance(record, dict) or not isinstance(record.get("env_id"), str) \
            or not isinstance(record.get("env_kwargs", {}), dict):
        raise ModelError(f"the training record {path} is corrupt: it needs a string env_id "
                         "and a dict env_kwargs")
    return record


def load_model(model_dir):
    """The model saved in ``model_dir`` as a Controller, and its training record.

    Returns ``(policy, record)``: a :class:`vibrogym.control.SB3Policy` over ``model.zip``
    with ``vecnormalize.pkl`` when present, and :func:`load_record` (None without
    ``train.json``).  Raises :class:`ModelError` (one line) when a file is missing or
    unreadable.
    """
    import torch
    from stable_baselines3 import PPO

    from vibrogym.control import SB3Policy
    torch.set_num_threads(1)
    out = Path(model_dir)
    zip_path = out / "model.zip"
    if not zip_path.is_file():
        raise ModelError(f"no PPO model at {zip_path} (train one with `python agents/ppo.py "
                         f"train --out {out}`)")
    record = load_record(out)
    try:
        model = PPO.load(zip_path, device="cpu")
    except Exception as exc:    # noqa: BLE001 - SB3 raises anything on a bad zip
        raise ModelError(f"cannot load the PPO model {zip_path}: {_one_line(exc)}") from None
    norm = out / "vecnormalize.pkl"
    try:
        policy = SB3Policy(model, norm if norm.exists() else None)
    except Exception as exc:    # noqa: BLE001 - unpickling raises anything on a bad file
        raise ModelError(f"cannot load the VecNormalize statistics {norm}: "
                         f"{_one_line(exc)}") from None
    return policy, record


def evaluation_env(args: PPOArgs, record: dict | None) -> tuple[str, dict]:
    """(env id, env kwargs) of an evaluation: the training record's unless the command line
    overrides them (``args.given``)."""
    if record is None:
        if "env_id" not in args.given:
            raise ModelError(f"{Path(args.out) / 'train.json'} is missing: give --env-id and "
                             "the env flags the model was trained with")
        return args.env_id, args.env_config()
    env_id = args.env_id if "env_id" in args.given else record["env_id"]
    kw = dict(record.get("env_kwargs", {}))
    for name in ("fidelity", "control_interval", "n_particles"):
        if name in args.given:
            kw[name] = getattr(args, name)
    if kw.get("n_particles") == 0:               # 0 = the env's default
        kw.pop("n_particles")
    if "env_kwargs" in args.given:
        kw.update(args.env_kwargs)
    return env_id, kw


def evaluate(args: PPOArgs) -> dict:
    """Episodes of the saved model on its env (see the module docstring); a summary dict."""
    import gymnasium as gym
    import numpy as np

    import vibrogym  # noqa: F401
    from vibrogym.control import run_episode
    policy, record = load_model(args.out)
    env_id, kw = evaluation_env(args, record)
    env = gym.make(f"vibrogym:{env_id.split(':')[-1]}", **kw)
    setpoint_task = "setpoint" in env.unwrapped.obs_names
    keys = ("time", "conveying_velocity", "throughput") + (("setpoint",) if setpoint_task else ())
    returns, errors, throughputs = [], [], []
    for ep in range(args.episodes):
        e = run_episode(env, policy, seed=args.seed + ep, record=keys)
        returns.append(e.episode_return)
        throughputs.append(float(np.mean(e.info["throughput"])))
        if setpoint_task:
            late = e.info["time"] > 1.0
            err = np.abs(e.info["conveying_velocity"] - e.info["setpoint"]) / e.info["setpoint"]
            errors.append(float(np.mean(err[late])) if late.any() else None)
    env.close()
    known = [x for x in errors if x is not None]
    return {"env_id": env_id, "env_kwargs": kw,
            "trained_env_id": None if record is None else record["env_id"],
            "episodes": args.episodes, "mean_return": float(np.mean(returns)),
            "std_return": float(np.std(returns)), "throughput": float(np.mean(throughputs)),
            "tracking_error": float(np.mean(known)) if known else None,
            "tracking_error_std": float(np.std(known)) if known else None}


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
    from vibrogym.control import json_text
    args = parse_args(argv)
    try:
        if args.command == "train":
            result = train_many(args) if args.seeds else train(args)
        else:
            result = evaluate(args)
    except ValueError as exc:          # bad input or model (ModelError): one line, status 2
        print(f"ppo.py {args.command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if args.json:
        print(json_text(result))
    else:
        for row in result if isinstance(result, list) else [result]:
            print(", ".join(f"{k} = {v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
