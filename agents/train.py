"""One training program for the learners: PPO, SAC, TQC and RecurrentPPO on any vibrogym task.

    python agents/train.py --algo sac --env-id VibroFeedRate-v0 --difficulty medium \\
        --timesteps 200000 --checkpoint-every 20000 --out runs/feed_rate/sac
    python agents/train.py --algo tqc --use-sde --seeds 0:2 --workers 2 --out runs/conv/tqc
    python agents/train.py --algo ppo --frame-stack 4 --learning-rate 1e-4 --n-steps 256 ...

This module owns the training protocol of issue 16:

* **Algorithms** (:data:`agents.learned.ALGOS`): ``ppo``, ``sac``, ``tqc`` (sb3-contrib),
  ``recurrentppo`` (sb3-contrib, ``MlpLstmPolicy``); gSDE with ``--use-sde``.
* **Hyperparameters** come from ``agents/hyperparams/<algo>.yml`` (``--hyperparams``), in
  the rl-zoo3 format: one entry per env id (or ``default``) with the zoo's keys
  ``policy``, ``n_timesteps``, ``n_envs``, ``normalize`` (VecNormalize: bool, dict or the
  zoo's string), ``frame_stack``, ``env_kwargs`` and ``policy_kwargs`` (dict or the zoo's
  ``"dict(...)"`` string), every other key an argument of the algorithm's constructor
  (``lin_<x>`` is the zoo's linear schedule).  **Every** constructor argument of the four
  algorithms is also a flag (``--learning-rate 1e-4``, ``--policy-kwargs '{"net_arch":
  [64, 64]}'``; values are JSON, else strings; booleans are ``--use-sde`` /
  ``--no-use-sde``), and so is each zoo key (``--timesteps``, ``--num-envs``,
  ``--normalize``, ``--frame-stack``, ``--policy``, ``--env-kwargs``): a flag wins over
  the file.  Asking an algorithm for an argument it does not take is a ``ValueError``.
* **Env**: ``gymnasium.make_vec(env_id, num_envs, autoreset_mode="same_step", **env_kwargs,
  plant_split=, difficulty=)`` through :class:`vibrogym.env.sb3_adapter.SB3VecEnv`
  (one batched DEM call per step), then ``VecMonitor`` (``monitor.csv``), ``VecNormalize``
  and ``VecFrameStack`` in rl-zoo3's order.  Training uses ``plant_split="train"`` (the
  default of ``--plant-split``) and reset seeds below 10 000 (SB3 seeds the sub-envs
  ``seed + i``), so the evaluation seeds of :mod:`vibrogym.benchmark` never occur.
* **Learning curve**: every ``--eval-every`` env steps (default: a tenth of the run) and
  at the end, :func:`vibrogym.benchmark.evaluate` of the current policy (deterministic,
  frozen normalisation) on ``--eval-episodes`` validation episodes of the *training*
  split (evaluation seed 1: reset seeds 11 000 + k, never the test splits); each point
  records env steps, training wall time (evaluation excluded), mean return, its spread
  and the score when a reference is registered.  The best point's policy is saved in
  ``OUT/best/`` (model selection never sees test_interp / test_extrap).
* **Checkpoints** every ``--checkpoint-every`` env steps into ``OUT/checkpoints/<steps>/``
  (model, VecNormalize, replay buffer of SAC / TQC); ``OUT/checkpoints/last.json`` (written
  last, atomically) names the newest complete one with the curve so far.  A rerun with the
  same ``--out`` resumes from it (``--no-resume`` starts over); a finished run (its
  ``train.json`` says ``done`` at ``>= --timesteps`` env steps) is not rerun.  A resumed
  run is not bit-identical to an uninterrupted one (the envs restart their episodes).
* **Outputs** in ``OUT``: ``model.zip`` + ``vecnormalize.pkl`` (final), ``best/`` (same
  files), ``train.json`` (the record: algo, env id, difficulty, plant split, env kwargs,
  seed, the resolved hyperparameters, env steps, wall time, learning curve, resumes,
  library versions); load any of them with :func:`agents.learned.load_learner`.
* **Residual learners**: ``--residual reference`` trains a correction on top of the task's
  reference controller (``agents/residual.py``): the drive is clip(a_ref + scale a), scale
  = ``--residual-scale``, the observation has a_ref appended; the training envs are then
  single envs in SB3's ``DummyVecEnv`` (each with its own reference), and the saved model
  loads as the composed controller.  ``--zero-init`` (the layer of the action mean starts
  at zero, any algo: the untrained residual is exactly the reference, and the learning
  curve gets a point at 0 steps) and ``--critic-burn-in N`` (SAC / TQC: for N env steps
  after ``learning_starts`` only the critics learn) are residual policy learning's start-up (Silver et al. 2018);
  with ``--use-sde-at-warmup`` the warm-up transitions are the base's own actions plus
  the gSDE noise of the zero policy, not uniform residuals.  ``--interlock``: the composed
  drive passes the base's protective limits last (the resonant drive's over-stroke cut and
  slew limit), in training and in the saved model's controller.
  ``--history-channels a,b --history-lags 10,30,60``: the residual also observes the
  named entries' differences over those lags (``agents/history.py``: a strided history
  for slow dynamics, e.g. a surge supply rate from the hopper level and the scale).
* **Scale-out**: ``--seeds`` (``0,1,2`` or ``0:4``) trains one job per seed into
  ``OUT/seed_<k>`` on the Dask engine (:mod:`vibrogym.studies.engine`): ``--workers N``
  single-thread local processes (default all cores, 0 = one after the other in this
  process) or the scheduler at ``--address``.

Torch runs on one thread (``torch.set_num_threads(1)``), on the CPU.  Needs the ``rl``
extra (stable-baselines3, sb3-contrib, torch, pyyaml).
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import os
import pickle
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:          # `python agents/train.py` from the repo root
    sys.path.insert(0, str(HERE.parent))

from agents.cli_flags import add_dataclass_flags  # noqa: E402
from agents.learned import ALGOS, LearnedPolicy, algo_class  # noqa: E402

__all__ = ["TrainArgs", "parse_args", "hyperparameter_names", "load_zoo_entry", "resolve",
           "train", "train_job", "train_many", "out_dir", "share_repo_path", "main", "VALIDATION_SEED", "ZOO_KEYS"]

VALIDATION_SEED = 1          # evaluate(..., seed=1): reset seeds 11000 + k, train split
ZOO_KEYS = ("policy", "n_timesteps", "n_envs", "normalize", "frame_stack", "env_kwargs")
# constructor arguments that are not hyperparameters (set by the program) or not data
NOT_HYPERPARAMETERS = {"self", "policy", "env", "seed", "device", "verbose", "tensorboard_log",
                       "_init_setup_model", "action_noise", "replay_buffer_class",
                       "rollout_buffer_class"}
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
# the off-policy start-up options (recorded in a run's settings only when set)
COMMISSIONING = ("zero_init", "critic_burn_in", "interlock")


@dataclass
class TrainArgs:
    """The program's own arguments (each one a ``--flag``); ``hp``: hyperparameter flags."""
    algo: str = "ppo"                       # ppo | sac | tqc | recurrentppo
    env_id: str = "VibroConveyor-v0"
    difficulty: str = ""                    # "" = the YAML's env_kwargs, else the env's default
    plant_split: str = ""                   # "" = the YAML's env_kwargs, else "train"
    timesteps: int = 0                      # env steps; 0 = the YAML's n_timesteps
    seed: int = 0
    seeds: str = ""                         # one job per seed (0,1,2 or 0:4) into OUT/seed_<k>
    workers: int = -1                       # --seeds: -1 = all cores, 0 = in this process
    address: str = ""                       # --seeds: a Dask scheduler (tcp://host:port)
    num_envs: int = 0                       # 0 = the YAML's n_envs (else 8)
    frame_stack: int = 0                    # 0 = the YAML's frame_stack (else 1 = none)
    residual: str = ""                      # "" | "reference": learn a correction on top of
                                            # the task's reference (agents/residual.py)
    residual_scale: float = 0.25            # the residual's authority (fraction of the range)
    zero_init: bool = False                 # the layer of the action mean starts at 0, so
                                            # the untrained residual is exactly 0
    interlock: bool = False                 # residual: the drive passes the base's
                                            # interlock last (agents/residual.py)
    history_channels: str = ""              # residual: observation entries whose lagged
                                            # differences are appended (agents/history.py),
                                            # e.g. hopper_level,scale_history_9
    history_lags: str = ""                  # their lags in control intervals, e.g. 10,30,60
    critic_burn_in: int = 0                 # sac / tqc: env steps after learning_starts with
                                            # the actor and entropy coefficient held
    policy: str = ""                        # "" = the YAML's (else the algo's default)
    normalize: str = ""                     # JSON: true / false / VecNormalize kwargs; "" = YAML's
    hyperparams: str = ""                   # "" = agents/hyperparams/<algo>.yml
    env_kwargs: dict = field(default_factory=dict)   # merged over the YAML's env_kwargs
    out: str = ""                           # "" = runs/<env id>/<algo>/seed_<seed>
    checkpoint_every: int = 0               # env steps between checkpoints; 0 = none
    resume: bool = True                     # continue from OUT/checkpoints/last.json
    eval_every: int = 0                     # env steps between curve points; 0 = timesteps / 10
    eval_episodes: int = 2                  # validation episodes per curve point
    tensorboard: str = ""                   # log dir; "" = none
    progress: bool = False
    json: bool = False                      # print the record(s) as JSON
    hp: dict = field(default_factory=dict, metadata={"cli": False})
    given: frozenset = field(default=frozenset(), compare=False, repr=False,
                             metadata={"cli": False})


# ------------------------------------------------------------------ flags
def hyperparameter_names() -> dict[str, tuple[set, object]]:
    """name -> (algos that take it, a default) over the constructors of :data:`ALGOS`."""
    names: dict[str, tuple[set, object]] = {}
    for algo in ALGOS:
        for p in inspect.signature(algo_class(algo).__init__).parameters.values():
            if p.name in NOT_HYPERPARAMETERS or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                continue
            algos, default = names.get(p.name, (set(), p.default))
            algos.add(algo)
            names[p.name] = (algos, default)
    return names


def flag_value(text: str):
    """A flag's value: JSON if it parses, else the string (``auto``, ``lin_3e-4``)."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_args(argv=None) -> TrainArgs:
    parser = argparse.ArgumentParser(description="train a learner on a vibrogym task",
                                     epilog="hyperparameter flags: any constructor argument "
                                            "of the algorithm (JSON values)")
    add_dataclass_flags(parser, TrainArgs)
    own = {f.name for f in dataclasses.fields(TrainArgs)}
    hp_names = hyperparameter_names()
    group = parser.add_argument_group("hyperparameters (override the YAML)")
    for name, (algos, default) in sorted(hp_names.items()):
        if name in own:
            continue
        flag = "--" + name.replace("_", "-")
        helptext = ", ".join(sorted(algos))
        if isinstance(default, bool):
            group.add_argument(flag, dest="hp_" + name, action=argparse.BooleanOptionalAction,
                               default=argparse.SUPPRESS, help=helptext)
        else:
            group.add_argument(flag, dest="hp_" + name, type=flag_value,
                               default=argparse.SUPPRESS, help=helptext)
    given = vars(parser.parse_args(argv))
    hp = {k[3:]: given.pop(k) for k in list(given) if k.startswith("hp_")}
    args = TrainArgs(**given, hp=hp, given=frozenset(given) | {f"hp.{k}" for k in hp})
    if args.algo not in ALGOS:
        raise ValueError(f"algo = {args.algo!r} is invalid: one of {', '.join(ALGOS)}")
    wrong = sorted(k for k in hp if args.algo not in hp_names[k][0])
    if wrong:
        raise ValueError(f"hyperparameter flag(s) {', '.join('--' + k.replace('_', '-') for k in wrong)}"
                         f" are invalid for algo = {args.algo!r}: {algo_class(args.algo).__name__} "
                         "does not take them")
    return args


# ------------------------------------------------------------- hyperparams
def _zoo_literal(key: str, text: str):
    """The value of an rl-zoo3 string (``"dict(net_arch=[64, 64])"``, ``"{'a': 1}"``):
    literals and ``dict(...)`` calls only (no eval)."""
    def value(node):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "dict" and not node.args:
            return {kw.arg: value(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Dict):
            return {value(k): value(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, (ast.List, ast.Tuple)):
            seq = [value(v) for v in node.elts]
            return seq if isinstance(node, ast.List) else tuple(seq)
        return ast.literal_eval(node)
    try:
        return value(ast.parse(text, mode="eval").body)
    except (SyntaxError, ValueError) as exc:
        raise ValueError(f"hyperparameter {key} = {text!r} is invalid: a literal or dict(...) "
                         f"of literals ({exc})") from None


def load_zoo_entry(path, env_id: str) -> dict:
    """The entry of ``env_id`` (or ``default``) in the rl-zoo3 YAML file ``path``."""
    import yaml
    path = Path(path)
    try:
        table = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"hyperparams = {str(path)!r} is invalid: cannot read it ({exc})") \
            from None
    key = env_id.split(":")[-1]
    if not isinstance(table, dict) or (key not in table and "default" not in table):
        raise ValueError(f"hyperparams file {path} has no entry {key!r} and no 'default'; has "
                         f"{sorted(table) if isinstance(table, dict) else 'nothing'}")
    return dict(table[key] if key in table else table["default"])


def resolve(args: TrainArgs) -> dict:
    """The run's configuration: the YAML entry with the flags over it (see the module
    docstring).  Keys: policy, timesteps, num_envs, normalize (dict or None), frame_stack,
    env_kwargs, difficulty, plant_split, kwargs (the algorithm's), hyperparams (as given)."""
    path = args.hyperparams or str(HERE / "hyperparams" / f"{args.algo}.yml")
    entry = load_zoo_entry(path, args.env_id)
    for bad in ("env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs"):
        if bad in entry:
            raise ValueError(f"hyperparams {path}: key {bad!r} of rl-zoo3 is not supported by "
                             "agents/train.py")
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_KEYS}
    kwargs.update(args.hp)
    hp_names = hyperparameter_names()
    unknown = sorted(k for k in kwargs if k not in hp_names or args.algo not in hp_names[k][0])
    if unknown:
        raise ValueError(f"hyperparams {path} [{args.env_id}]: {', '.join(unknown)} are not "
                         f"arguments of {algo_class(args.algo).__name__}")
    given_hp = dict(kwargs)
    for key in ("policy_kwargs", "replay_buffer_kwargs", "rollout_buffer_kwargs"):
        if isinstance(kwargs.get(key), str):
            kwargs[key] = _zoo_literal(key, kwargs[key])
    for key in SCHEDULE_KEYS:
        if isinstance(kwargs.get(key), str):
            kind, _, start = kwargs[key].partition("_")
            if kind != "lin":
                raise ValueError(f"{key} = {kwargs[key]!r} is invalid: a number or 'lin_<x>'")
            from stable_baselines3.common.utils import LinearSchedule
            kwargs[key] = LinearSchedule(float(start), 0.0, 1.0)
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    norm = flag_value(args.normalize) if args.normalize else entry.get("normalize", False)
    if isinstance(norm, str):
        norm = _zoo_literal("normalize", norm)
    if norm is True:
        norm = {}
    if norm is not False and not isinstance(norm, dict):
        raise ValueError(f"normalize = {norm!r} is invalid: true, false or VecNormalize kwargs")
    env_kwargs = dict(entry.get("env_kwargs") or {})
    env_kwargs.update(args.env_kwargs)
    difficulty = args.difficulty or env_kwargs.pop("difficulty", None)
    plant_split = args.plant_split or env_kwargs.pop("plant_split", None) or "train"
    env_kwargs.pop("difficulty", None)
    env_kwargs.pop("plant_split", None)
    timesteps = args.timesteps or int(entry.get("n_timesteps", 0))
    if timesteps < 1:
        raise ValueError("timesteps = 0 is invalid: give --timesteps or n_timesteps in "
                         f"{path} [{args.env_id}]")
    frame_stack = args.frame_stack or int(entry.get("frame_stack", 1) or 1)
    return {"policy": args.policy or entry.get("policy", ALGOS[args.algo][2]),
            "timesteps": int(timesteps),
            "num_envs": int(args.num_envs or entry.get("n_envs", 8)),
            "normalize": None if norm is False else dict(norm),
            "frame_stack": max(1, int(frame_stack)),
            "env_kwargs": env_kwargs, "difficulty": difficulty, "plant_split": plant_split,
            "kwargs": kwargs, "hyperparams": given_hp, "hyperparams_file": str(path)}


# -------------------------------------------------------------------- env
def _make_venv(args: TrainArgs, cfg: dict, monitor: Path):
    """The training envs: the native vector env, or with ``--residual`` one
    :class:`agents.residual.ResidualEnv` per env in SB3's ``DummyVecEnv`` (each around a
    single env with its own base controller)."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import vibrogym  # noqa: F401  (registers the ids)
    from vibrogym.env.sb3_adapter import SB3VecEnv
    tasks = {"plant_split": cfg["plant_split"]}
    if cfg["difficulty"]:
        tasks["difficulty"] = cfg["difficulty"]
    env_id = f"vibrogym:{args.env_id.split(':')[-1]}"
    if args.residual:
        from agents.history import HistoryEnv, LagDeltas, history_spec
        from agents.residual import ResidualEnv, base_controller

        spec = history_spec(args.history_channels, args.history_lags)

        def one():
            base = base_controller(args.env_id, args.residual, cfg["difficulty"],
                                   cfg["plant_split"])
            env = ResidualEnv(gym.make(env_id, **cfg["env_kwargs"], **tasks), base,
                              args.residual_scale, interlock=args.interlock)
            return env if spec is None else HistoryEnv(env, LagDeltas(**spec))
        return VecMonitor(DummyVecEnv([one] * cfg["num_envs"]), filename=str(monitor))
    vec = gym.make_vec(env_id, num_envs=cfg["num_envs"], autoreset_mode="same_step",
                       **cfg["env_kwargs"], **tasks)
    return VecMonitor(SB3VecEnv(vec), filename=str(monitor))


def _validation_policy(args: TrainArgs, cfg: dict, model, norm):
    """The model as the Controller its validation episodes run (residual: on a fresh base)."""
    policy = LearnedPolicy(model, _frozen_copy(norm), cfg["frame_stack"],
                           recurrent=args.algo == "recurrentppo")
    if not args.residual:
        return policy
    from agents.history import LagDeltas, history_spec
    from agents.residual import ResidualController, base_controller
    spec = history_spec(args.history_channels, args.history_lags)
    return ResidualController(policy, base_controller(args.env_id, args.residual,
                                                      cfg["difficulty"], cfg["plant_split"]),
                              args.residual_scale, interlock=args.interlock,
                              history=None if spec is None else LagDeltas(**spec))


def _wrap(venv, cfg: dict, norm_path: Path | None = None):
    """VecNormalize (fresh, or loaded from ``norm_path``) then VecFrameStack."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize
    norm = None
    if cfg["normalize"] is not None:
        if norm_path is not None:
            norm = VecNormalize.load(str(norm_path), venv)
        else:
            opts = dict(cfg["normalize"])
            opts.setdefault("gamma", cfg["kwargs"].get("gamma", 0.99))
            norm = VecNormalize(venv, **opts)
        venv = norm
    if cfg["frame_stack"] > 1:
        venv = VecFrameStack(venv, cfg["frame_stack"])
    return venv, norm


# ---------------------------------------------------------------- callback
def _atomic_json(path: Path, data) -> None:
    from vibrogym.control import json_text
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json_text(data))
    os.replace(tmp, path)


def _frozen_copy(norm):
    """A copy of a VecNormalize's statistics without its env (its pickle drops the env)."""
    return None if norm is None else pickle.loads(pickle.dumps(norm))


def _curve_callback(args: TrainArgs, cfg: dict, out: Path, state: dict, norm):
    from stable_baselines3.common.callbacks import BaseCallback

    from vibrogym.benchmark import evaluate

    class Curve(BaseCallback):
        """Learning-curve points, best model and checkpoints (see the module docstring)."""

        def __init__(self):
            super().__init__()
            self.t0 = time.perf_counter()
            self.wall0 = state["wall_s"]
            self.eval_wall = 0.0
            self.every = args.eval_every or max(1, cfg["timesteps"] // 10)
            self.next_eval = (state["env_steps"] // self.every + 1) * self.every
            ck = args.checkpoint_every
            self.next_ckpt = (state["env_steps"] // ck + 1) * ck if ck else None

        def wall(self) -> float:
            return self.wall0 + time.perf_counter() - self.t0 - self.eval_wall

        def point(self) -> None:
            steps = int(self.model.num_timesteps)
            if state["curve"] and state["curve"][-1]["env_steps"] == steps:
                return
            t = time.perf_counter()
            policy = _validation_policy(args, cfg, self.model, norm)
            res = evaluate(args.env_id, policy, difficulty=cfg["difficulty"],
                           plant_split=cfg["plant_split"], episodes=args.eval_episodes,
                           seed=VALIDATION_SEED, env_kwargs=cfg["env_kwargs"] or None)
            pt = {"env_steps": steps, "wall_s": self.wall(), "mean_return": res.mean_return,
                  "std_return": res.std_return, "score": res.score, "action_tv": res.action_tv,
                  "at_bounds": res.at_bounds}
            state["curve"].append(pt)
            if state["best"] is None or res.mean_return > state["best"]["mean_return"]:
                state["best"] = pt
                best = out / "best"
                best.mkdir(exist_ok=True)
                self.model.save(best / "model.zip")
                if norm is not None:
                    norm.save(str(best / "vecnormalize.pkl"))
            self.eval_wall += time.perf_counter() - t
            state["eval_wall_s"] += time.perf_counter() - t

        def checkpoint(self) -> None:
            steps = int(self.model.num_timesteps)
            root = out / "checkpoints"
            here = root / str(steps)
            here.mkdir(parents=True, exist_ok=True)
            self.model.save(here / "model.zip")
            if norm is not None:
                norm.save(str(here / "vecnormalize.pkl"))
            if hasattr(self.model, "save_replay_buffer"):
                self.model.save_replay_buffer(here / "replay_buffer.pkl")
            state.update(env_steps=steps, wall_s=self.wall())
            _atomic_json(root / "last.json", dict(state, dir=str(steps)))
            for old in root.iterdir():
                if old.is_dir() and old.name != str(steps):
                    shutil.rmtree(old, ignore_errors=True)

        def _on_training_start(self) -> None:
            if args.zero_init and not state["curve"]:
                self.point()        # the untrained policy: with zero_init the base itself

        def _on_step(self) -> bool:
            n = self.num_timesteps
            if n >= self.next_eval:
                self.point()
                self.next_eval = (n // self.every + 1) * self.every
            if self.next_ckpt is not None and n >= self.next_ckpt:
                self.checkpoint()
                self.next_ckpt = (n // args.checkpoint_every + 1) * args.checkpoint_every
            return True

    return Curve()


def zero_actor_output(model) -> None:
    """Set the layer that gives the mean of the action distribution to zero: the actor's
    ``mu`` of SAC / TQC (the deterministic policy then outputs tanh(0) = 0 everywhere) or
    the ``action_net`` of PPO / RecurrentPPO (the Gaussian's mean is 0; its spread is the
    policy's ``log_std``).  An untrained residual is then exactly its base controller (the
    zero-initialised residual of Silver et al. 2018, arXiv:1812.06298)."""
    import torch
    if hasattr(model, "actor"):
        mu = model.actor.mu
        layer = mu[0] if isinstance(mu, torch.nn.Sequential) else mu
    else:
        layer = model.policy.action_net
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


def _burn_in_callback(args: TrainArgs, learning_starts: int):
    """Critic burn-in (SAC / TQC): until ``learning_starts + critic_burn_in`` env steps
    only the critics learn -- the actor's parameters take no gradient and the entropy
    coefficient is put back to its start value at every env step (so it moves by at most
    one training call's steps) --, so the policy leaves its start (with
    ``zero_init``: the base controller) only once the critic has learnt the value of the
    actions around it (the burn-in of residual policy learning, Silver et al. 2018; the
    critic's "cold start" of residual RL)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class BurnIn(BaseCallback):
        def __init__(self):
            super().__init__()
            self.until = learning_starts + args.critic_burn_in
            self.frozen = None
            self.log_ent0 = None

        def _set(self, frozen: bool) -> None:
            for p in self.model.actor.parameters():
                p.requires_grad_(not frozen)
            self.frozen = frozen

        def _on_training_start(self) -> None:
            coef = getattr(self.model, "log_ent_coef", None)
            self.log_ent0 = None if coef is None else coef.detach().clone()
            self._set(self.model.num_timesteps < self.until)

        def _on_step(self) -> bool:
            if self.frozen:
                if self.log_ent0 is not None:
                    with __import__("torch").no_grad():
                        self.model.log_ent_coef.copy_(self.log_ent0)
                if self.model.num_timesteps >= self.until:
                    self._set(False)
            return True

    return BurnIn()


def _check_commissioning(args: TrainArgs) -> None:
    if args.interlock and not args.residual:
        raise ValueError("interlock = True is invalid without residual: the interlock sits "
                         "after a residual's composed drive (agents/residual.py)")
    from agents.history import history_spec
    if history_spec(args.history_channels, args.history_lags) and not args.residual:
        raise ValueError("history_channels = "
                         f"{args.history_channels!r} is invalid without residual: the "
                         "history features are built for the residual's single envs "
                         "(agents/history.py); stack frames with --frame-stack otherwise")
    if args.critic_burn_in and args.algo not in ("sac", "tqc"):
        raise ValueError(f"critic_burn_in is invalid for algo = {args.algo!r}: an option of "
                         "the off-policy actor-critics sac and tqc (PPO's critic learns "
                         "from the rollouts of the policy it judges)")
    if isinstance(args.critic_burn_in, bool) or not isinstance(args.critic_burn_in, int) \
            or args.critic_burn_in < 0:
        raise ValueError(f"critic_burn_in = {args.critic_burn_in!r} is invalid: an integer "
                         ">= 0 (env steps after learning_starts)")


# ------------------------------------------------------------------ train
def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for pkg in ("stable_baselines3", "sb3_contrib", "torch", "gymnasium"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def out_dir(args: TrainArgs) -> Path:
    return Path(args.out) if args.out else \
        HERE.parent / "runs" / args.env_id.split(":")[-1] / args.algo / f"seed_{args.seed}"


def run_settings(args: TrainArgs, cfg: dict) -> dict:
    """What a run's model depends on besides its budget (JSON-normalised): a finished run
    or a checkpoint with other settings is not reused under the same ``--out``."""
    from vibrogym.control import json_text
    return json.loads(json_text({
        "algo": args.algo, "env_id": args.env_id.split(":")[-1], "policy": cfg["policy"],
        "difficulty": cfg["difficulty"], "plant_split": cfg["plant_split"],
        "env_kwargs": cfg["env_kwargs"], "num_envs": cfg["num_envs"],
        "frame_stack": cfg["frame_stack"], "normalize": cfg["normalize"],
        "hyperparams": cfg["hyperparams"], "residual": args.residual or None,
        "residual_scale": args.residual_scale if args.residual else None,
        **{k: getattr(args, k) for k in COMMISSIONING if getattr(args, k)},
        **({"history": _history(args)} if _history(args) else {})}))


def _history(args: TrainArgs) -> dict | None:
    from agents.history import history_spec
    return history_spec(args.history_channels, args.history_lags)


def _same_settings(saved, settings: dict, where: Path) -> None:
    """Refuse to reuse ``where`` (a record or checkpoint) made with other settings; records
    written before settings were stored (``saved`` None) are taken as they are."""
    if saved is None or saved == settings:
        return
    diff = sorted(k for k in set(saved) | set(settings) if saved.get(k) != settings.get(k))
    raise ValueError(f"{where} was made with other settings ({', '.join(diff)}: "
                     f"{ {k: saved.get(k) for k in diff} } there, "
                     f"{ {k: settings.get(k) for k in diff} } now): give another --out, "
                     "or --no-resume to start over")


def train(args: TrainArgs) -> dict:
    """Train one (algo, env, seed) into ``OUT`` (resuming when it can); the record."""
    import torch
    torch.set_num_threads(1)
    _check_commissioning(args)
    cls = algo_class(args.algo)
    cfg = resolve(args)
    out = out_dir(args)
    out.mkdir(parents=True, exist_ok=True)
    record_path = out / "train.json"
    settings = run_settings(args, cfg)
    if args.resume and record_path.exists():
        old = json.loads(record_path.read_text())
        if old.get("done") and old.get("env_steps", 0) >= cfg["timesteps"] \
                and old.get("algo") == args.algo:
            _same_settings(old.get("settings"), settings, record_path)
            return dict(old, skipped=True)
    last = out / "checkpoints" / "last.json"
    resume = args.resume and last.exists()
    state = {"env_steps": 0, "wall_s": 0.0, "eval_wall_s": 0.0, "curve": [], "best": None,
             "resumes": []}
    if resume:
        saved = json.loads(last.read_text())
        _same_settings(saved.get("settings"), settings, last)
        state.update({k: saved[k] for k in state})
        state["resumes"].append(state["env_steps"])
    state["settings"] = settings
    segment = len(state["resumes"])
    monitor = out / ("monitor.csv" if segment == 0 else f"resume{segment}.monitor.csv")
    venv = _make_venv(args, cfg, monitor)
    ckpt = out / "checkpoints" / saved["dir"] if resume else None
    venv, norm = _wrap(venv, cfg, ckpt / "vecnormalize.pkl"
                       if ckpt is not None and (ckpt / "vecnormalize.pkl").exists() else None)
    if resume:
        model = cls.load(ckpt / "model.zip", env=venv, device="cpu",
                         tensorboard_log=args.tensorboard or None)
        if hasattr(model, "load_replay_buffer") and (ckpt / "replay_buffer.pkl").exists():
            model.load_replay_buffer(ckpt / "replay_buffer.pkl")
    else:
        model = cls(cfg["policy"], venv, seed=args.seed, verbose=0, device="cpu",
                    tensorboard_log=args.tensorboard or None, **cfg["kwargs"])
        if args.zero_init:
            zero_actor_output(model)
    callback = _curve_callback(args, cfg, out, state, norm)
    callbacks = callback
    if args.critic_burn_in:
        from stable_baselines3.common.callbacks import CallbackList
        callbacks = CallbackList([callback, _burn_in_callback(args, model.learning_starts)])
    remaining = cfg["timesteps"] - int(model.num_timesteps)
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=callbacks,
                        reset_num_timesteps=not resume, progress_bar=args.progress)
        else:
            callback.init_callback(model)
        callback.point()                                # the curve's last point
        wall = callback.wall()
        model.save(out / "model.zip")
        if norm is not None:
            norm.save(str(out / "vecnormalize.pkl"))
        if args.checkpoint_every:
            callback.checkpoint()
    finally:
        venv.close()
    record = {"algo": args.algo, "env_id": args.env_id.split(":")[-1],
              "difficulty": cfg["difficulty"], "plant_split": cfg["plant_split"],
              "env_kwargs": cfg["env_kwargs"], "seed": args.seed, "policy": cfg["policy"],
              "num_envs": cfg["num_envs"], "frame_stack": cfg["frame_stack"],
              "residual": args.residual or None,
              "residual_scale": args.residual_scale if args.residual else None,
              "zero_init": args.zero_init, "critic_burn_in": args.critic_burn_in,
              "interlock": args.interlock, "history": _history(args),
              "normalize": cfg["normalize"], "hyperparams": cfg["hyperparams"],
              "hyperparams_file": cfg["hyperparams_file"], "timesteps": cfg["timesteps"],
              "env_steps": int(model.num_timesteps), "wall_s": wall,
              "eval_wall_s": state["eval_wall_s"], "env_steps_per_s":
                  int(model.num_timesteps) / wall if wall > 0 else None,
              "eval_every": callback.every, "eval_episodes": args.eval_episodes,
              "validation": {"plant_split": cfg["plant_split"], "seed": VALIDATION_SEED},
              "learning_curve": state["curve"], "best": state["best"],
              "resumes": state["resumes"], "settings": settings, "versions": _versions(),
              "done": True}
    _atomic_json(record_path, record)
    return record


def share_repo_path() -> None:
    """Put this checkout on ``PYTHONPATH`` so local Dask workers (started after this, with
    this environment) import ``agents``; a remote scheduler's workers need it themselves."""
    root = str(HERE.parent)
    parts = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if root not in parts:
        os.environ["PYTHONPATH"] = os.pathsep.join([root] + parts)


def train_job(args: TrainArgs) -> dict:
    """One training job on a Dask worker (numba kept to the worker's one thread)."""
    from vibrogym.studies.engine import limit_numba_threads
    limit_numba_threads()
    return train(args)


def train_many(args: TrainArgs) -> list[dict]:
    """One job per seed of ``args.seeds`` into ``OUT/seed_<k>`` (see the module docstring)."""
    from vibrogym.studies.sweep import parse_seeds
    seeds = parse_seeds(args.seeds)
    root = Path(args.out) if args.out else HERE.parent / "runs" / args.env_id.split(":")[-1] \
        / args.algo
    jobs = [dataclasses.replace(args, seed=k, seeds="", progress=False,
                                out=str(root / f"seed_{k}")) for k in seeds]
    if args.workers == 0 and not args.address:
        return [train(job) for job in jobs]
    from vibrogym.studies.engine import dask_client, default_workers
    share_repo_path()
    n = min(len(jobs), default_workers() if args.workers < 0 else args.workers)
    with dask_client(max(1, n), args.address or None) as client:
        futures = client.map(train_job, jobs, pure=False)
        return [f.result() for f in futures]


def main(argv=None) -> int:
    from vibrogym.control import json_text
    try:
        args = parse_args(argv)
        result = train_many(args) if args.seeds else train(args)
    except ValueError as exc:
        print(f"train.py: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    rows = result if isinstance(result, list) else [result]
    if args.json:
        print(json_text(result))
    else:
        for r in rows:
            print(f"{r['algo']} {r['env_id']} seed {r['seed']}: {r['env_steps']} env steps, "
                  f"{r['wall_s']:.1f} s, best validation return "
                  f"{(r['best'] or {}).get('mean_return')}" + (" (done before)"
                                                               if r.get("skipped") else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
