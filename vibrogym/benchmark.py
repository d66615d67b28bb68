"""Evaluation of a policy on a vibrogym task: returns, physical metrics and the score.

This module owns the benchmark's evaluation protocol (DESIGN.md, "Plant and task
contract"; ``vibrogym evaluate`` is its CLI):

* :func:`evaluate` -- ``episodes`` episodes of ``env_id`` under a policy (a
  :class:`vibrogym.control.Controller`, an SB3 model or a callable obs -> action, through
  :func:`vibrogym.control.as_controller`) with :func:`vibrogym.control.run_episode`, on
  fixed evaluation seeds, giving an :class:`EvaluationResult`.
* Evaluation seeds: episode k (0-based) of ``evaluate(..., seed=s)`` resets the env with
  ``seed = 10_000 + 1000 s + k`` (:func:`evaluation_seeds`; k < 1000).  Training uses
  seeds 0 .. 9999 by convention, so evaluation seeds never meet training seeds.  Reset
  options per episode come from :data:`RESET_OPTIONS` (``env_id -> callable(k) ->
  dict | None``): a task that keeps held-out piles registers e.g. ``lambda k:
  {"pile_index": 100 + k}`` there.  The current envs register none: their pile index is
  drawn by the env from the evaluation seed out of its ``pile_cache_size`` cached piles,
  the same piles training sees.
* :data:`METRICS` -- ``env_id -> callable(episode) -> dict`` of the task's physical
  metrics (task authors add theirs with :func:`register_metrics`, naming the info keys
  the episode must record); :data:`REFERENCES` -- ``(env_id, difficulty, plant_split) ->
  (J_ref, J_random)``, the returns of the task's classical reference controller and of
  the random policy under this protocol on the env's default configuration (no
  ``env_kwargs``), from which the score is
  ``100 (J - J_random) / (J_ref - J_random)``.
* Drive quality of every policy on every task (:func:`action_metrics`, fields
  ``action_tv`` / ``at_bounds`` of :class:`EvaluationResult`): the action's total
  variation per episode and the share of intervals at the action bounds, from the env's
  Box action space, so bang-bang policies are visible.
* :func:`random_policy`, :func:`constant_policy` -- the policies behind J_random and the
  best constant policy.
* Statistics over scores (:func:`iqm`, :func:`bootstrap_ci`) are in
  :mod:`vibrogym.benchmark_stats`.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import gymnasium as gym
from importlib import import_module

import numpy as np

from .benchmark_stats import bootstrap_ci, iqm
from .control import Episode, as_controller, run_episode
from .jsonout import json_text
from .validation import choice, integer, invalid, is_real_number

__all__ = ["evaluate", "EvaluationResult", "evaluation_seeds", "score", "random_policy",
           "constant_policy", "RandomPolicy", "ConstantPolicy", "register_metrics", "METRICS",
           "REFERENCES", "RESET_OPTIONS", "DIFFICULTIES", "PLANT_SPLITS", "EVAL_SEED_BASE",
           "iqm", "bootstrap_ci", "action_metrics", "AT_BOUNDS_TOLERANCE"]

DIFFICULTIES = ("easy", "medium", "hard")
PLANT_SPLITS = ("train", "test_interp", "test_extrap")
AT_BOUNDS_TOLERANCE = 0.01      # share of the action range: "at a bound" (tanh-squashed too)
EVAL_SEED_BASE = 10_000          # training seeds are 0 .. EVAL_SEED_BASE - 1 by convention
SEEDS_PER_EVAL = 1000            # episodes of one evaluation seed: k < 1000

METRICS: dict[str, Callable[[Episode], dict]] = {}
REFERENCES: dict[tuple[str, str | None, str | None], tuple[float, float]] = {
    # default configuration, 50 episodes on seeds 10000 .. 10049 (evaluate(..., episodes=50));
    # J_ref: agents/pi_controller.PIController(kc=1.12e-3, tau_i=0.056, frequency=100.0), the
    # SIMC gains of docs/agents.md; J_random: random_policy(seed=0).  Spread over episodes
    # (sd): 1.16 and 3.93.  Command: docs/evaluate.md ("Reference returns").
    ("VibroConveyor-v0", None, None): (-7.382, -43.45),
}
RESET_OPTIONS: dict[str, Callable[[int], dict | None]] = {}


# ------------------------------------------------------------------ policies
class RandomPolicy:
    """Uniform random actions in the env's Box action space.

    The action space is read from ``env`` (given or, when None, the env of each
    ``reset``).  Evaluation calls :meth:`seed_episode` with each episode's seed, so the
    actions depend only on (``seed``, episode seed): the same evaluation repeats exactly.
    Outside :func:`evaluate` the stream continues across episodes from ``seed``.
    """

    def __init__(self, env=None, seed: int = 0):
        self.seed = integer("seed", seed, "a non-negative integer", lambda v: v >= 0)
        self.space = None if env is None else self._box(env)
        self.rng = np.random.default_rng(self.seed)

    @staticmethod
    def _box(env):
        space = getattr(env, "action_space", env)
        if not isinstance(space, gym.spaces.Box) or not space.is_bounded():
            invalid("env", env, "an env (or space) whose action space is a bounded Box")
        return space

    def seed_episode(self, episode_seed: int) -> None:
        self.rng = np.random.default_rng([self.seed, int(episode_seed)])

    def reset(self, obs, info, env) -> None:
        if env is not None:
            self.space = self._box(env)

    def act(self, obs, info):
        s = self.space
        return self.rng.uniform(s.low, s.high).astype(s.dtype)

    def __repr__(self) -> str:
        return f"RandomPolicy(seed={self.seed})"


class ConstantPolicy:
    """The same action every step (e.g. the best constant drive)."""

    def __init__(self, action):
        a = np.asarray(action, dtype=np.float32)
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
            invalid("action", action, "a non-empty 1-D sequence of finite numbers")
        self.action = a

    def check_env(self, env) -> None:
        shape = getattr(env.action_space, "shape", None)
        if shape is not None and tuple(shape) != self.action.shape:
            invalid("constant action", self.action.tolist(),
                    f"of the env's action shape {tuple(shape)}")

    def reset(self, obs, info, env) -> None:
        pass

    def act(self, obs, info):
        return self.action.copy()

    def __repr__(self) -> str:
        return "ConstantPolicy([" + ", ".join(f"{v:.6g}" for v in self.action) + "])"


def random_policy(env=None, seed: int = 0) -> RandomPolicy:
    """A :class:`RandomPolicy` over ``env``'s action space (None: the evaluated env's)."""
    return RandomPolicy(env, seed)


def constant_policy(action) -> ConstantPolicy:
    """A :class:`ConstantPolicy` that always returns ``action``."""
    return ConstantPolicy(action)


# ------------------------------------------------------------------- metrics
def register_metrics(env_id: str, record: Iterable[str] = ()):
    """Decorator: ``fn(episode) -> dict`` becomes ``METRICS[env_id]``; ``record`` names
    the per-step info keys the episode must keep (``episode.info[key]``)."""
    def deco(fn):
        fn.record = tuple(record)
        METRICS[env_id] = fn
        return fn
    return deco


def drive_metrics(episode: Episode, low: float = -1.0, high: float = 1.0) -> dict:
    """Drive use under the tasks' metric names: ``drive_total_variation`` (sum over steps of
    the L1 change of the applied action, clipped to [low, high], in action units) and
    ``share_at_bounds`` (fraction of intervals with an action entry within 1e-6 of a
    bound): :func:`action_metrics` with a zero-width bound band."""
    m = action_metrics(episode, low, high, tolerance=1e-6 / (high - low))
    return {"drive_total_variation": m["action_tv"] * 0.5 * (high - low),
            "share_at_bounds": m["at_bounds"]}


def action_metrics(episode: Episode, low, high, tolerance: float = AT_BOUNDS_TOLERANCE) -> dict:
    """Drive quality of one episode on a Box action space [low, high] (arrays or numbers).

    ``action_tv``: the total variation of the applied action, sum over steps of the L1
    norm of its change, each entry clipped to its bounds and scaled to [-1, 1] (so 2 =
    one entry swinging from bound to bound once); ``at_bounds``: the share of intervals
    with at least one entry within ``tolerance`` x (high - low) of a bound (1 % by default,
    so a tanh-squashed policy at 0.99 counts as saturated).
    """
    u = np.asarray(episode.actions, dtype=float).reshape(episode.steps, -1)
    lo = np.broadcast_to(np.asarray(low, dtype=float).ravel(), u.shape[1:])
    hi = np.broadcast_to(np.asarray(high, dtype=float).ravel(), u.shape[1:])
    span = np.where(hi > lo, hi - lo, 1.0)
    z = 2.0 * (np.clip(u, lo, hi) - lo) / span - 1.0
    tv = float(np.abs(np.diff(z, axis=0)).sum()) if episode.steps > 1 else 0.0
    at = np.any((z <= -1.0 + 2 * tolerance) | (z >= 1.0 - 2 * tolerance), axis=1)
    return {"action_tv": tv, "at_bounds": float(at.mean()) if episode.steps else float("nan")}


@register_metrics("VibroConveyor-v0", record=("conveying_velocity", "setpoint"))
def setpoint_metrics(episode: Episode) -> dict:
    """``tracking_error`` = mean |V_m - setpoint| (m/s) over the intervals, and the drive use."""
    err = np.abs(episode.info["conveying_velocity"] - episode.info["setpoint"])
    return {"tracking_error": float(err.mean()), **drive_metrics(episode)}


@register_metrics("VibroConveyorThroughput-v0", record=("throughput",))
def throughput_metrics(episode: Episode) -> dict:
    """``mean_throughput`` = mean discharged mass per second (kg/s), and the drive use."""
    return {"mean_throughput": float(np.mean(episode.info["throughput"])),
            **drive_metrics(episode)}


# --------------------------------------------------------------------- score
def score(mean_return: float, reference) -> float:
    """``100 (J - J_random) / (J_ref - J_random)`` with ``reference = (J_ref, J_random)``."""
    j_ref, j_rand = _reference(reference)
    return 100.0 * (float(mean_return) - j_rand) / (j_ref - j_rand)


def _reference(reference) -> tuple[float, float]:
    allowed = "a pair (J_ref, J_random) of finite numbers with J_ref != J_random"
    try:
        j_ref, j_rand = reference
    except (TypeError, ValueError):
        invalid("reference", reference, allowed)
    if not (is_real_number(j_ref) and is_real_number(j_rand)) or j_ref == j_rand:
        invalid("reference", reference, allowed)
    return float(j_ref), float(j_rand)


def evaluation_seeds(seed: int, episodes: int, start: int = 0) -> list[int]:
    """The reset seeds of :func:`evaluate`: ``10_000 + 1000 seed + k`` for the episodes
    k = start .. start + episodes - 1 (k < 1000)."""
    seed = integer("seed", seed, "a non-negative integer", lambda v: v >= 0)
    start = integer("start", start, f"an integer in [0, {SEEDS_PER_EVAL - 1}]",
                    lambda v: 0 <= v < SEEDS_PER_EVAL)
    episodes = integer("episodes", episodes, f"an integer in [1, {SEEDS_PER_EVAL - start}] "
                       f"(start + episodes <= {SEEDS_PER_EVAL})",
                       lambda v: 1 <= v <= SEEDS_PER_EVAL - start)
    return [EVAL_SEED_BASE + SEEDS_PER_EVAL * seed + k for k in range(start, start + episodes)]


# ---------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class EvaluationResult:
    """What :func:`evaluate` measured.

    ``returns`` / ``lengths`` / ``seeds`` / ``episode_metrics``: per episode;
    ``mean_return``, ``std_return`` (population std, ddof 0); ``metrics``: the mean over
    episodes of each physical metric (:data:`METRICS`; empty when the env has none);
    ``reference``: (J_ref, J_random) or None; ``score``: 100 (J - J_random) / (J_ref -
    J_random) with J = ``mean_return``, None without a reference.  Drive quality
    (:func:`action_metrics`): ``action_tv`` / ``at_bounds`` the means over episodes,
    ``episode_action_tv`` / ``episode_at_bounds`` per episode.
    """
    env_id: str
    difficulty: str | None
    plant_split: str | None
    episodes: int
    seed: int
    seeds: tuple
    returns: tuple
    lengths: tuple
    mean_return: float
    std_return: float
    metrics: dict
    episode_metrics: tuple
    reference: tuple | None
    score: float | None
    policy: str
    env_kwargs: dict
    wall_time_s: float
    action_tv: float = float("nan")
    at_bounds: float = float("nan")
    episode_action_tv: tuple = ()
    episode_at_bounds: tuple = ()

    def to_dict(self) -> dict:
        """JSON-safe plain data (through :func:`vibrogym.jsonout.json_text`: NaN -> None)."""
        import json
        return json.loads(json_text(asdict(self)))


def _bare_id(env_id: str) -> str:
    return env_id.split(":", 1)[1] if ":" in env_id else env_id


def _make_env(env_id: str, kwargs: dict, tasks: dict):
    try:
        return gym.make(env_id, **kwargs, **tasks)
    except (TypeError, ValueError) as exc:
        refused = [k for k in tasks if k in str(exc)]
        if refused:
            raise ValueError(
                f"{env_id} does not take " + " / ".join(f"{k}={tasks[k]!r}" for k in refused)
                + f" (it has no {' or '.join(refused)} levels; leave "
                + ("it" if len(refused) == 1 else "them") + f" None): {exc}") from None
        raise


def evaluate(env_id: str, policy, difficulty: str | None = None, plant_split: str | None = None,
             episodes: int = 10, seed: int = 0, env_kwargs: dict | None = None,
             progress: bool = False, reference=None, start: int = 0) -> EvaluationResult:
    """Evaluate ``policy`` on ``episodes`` episodes of ``env_id``.

    ``policy``: a Controller, an SB3 model or a callable obs -> action (:func:`as_controller`);
    a controller with ``seed_episode(seed)`` (e.g. :func:`random_policy`) is given each
    episode's seed first.  The env is made once, ``gymnasium.make(env_id, **env_kwargs)``,
    plus ``difficulty`` / ``plant_split`` only when given (an env that refuses them gives a
    ``ValueError``).  Episode k resets with seed ``10_000 + 1000 seed + k`` and the options
    ``RESET_OPTIONS[env_id](k)`` if registered.  ``start``: the first episode index k (default
    0): ``evaluate(..., start=s, episodes=n)`` runs episodes s .. s + n - 1 of the same
    sequence, so evaluations in batches (``benchmarks/tasks_report.py``) concatenate to the
    one of all their episodes.  ``reference``: (J_ref, J_random) for the
    score, overriding ``REFERENCES[env_id, difficulty, plant_split]``, which is used only
    when ``env_kwargs`` is empty (the references were measured on the default
    configuration: other kwargs give ``score=None`` unless ``reference`` is given).  ``progress``: a tqdm
    bar over episodes on stderr.
    """
    if not isinstance(env_id, str):
        invalid("env_id", env_id, "a registered Gymnasium env id")
    seeds = evaluation_seeds(seed, episodes, start)
    if difficulty is not None:
        choice("difficulty", difficulty, DIFFICULTIES)
    if plant_split is not None:
        choice("plant_split", plant_split, PLANT_SPLITS)
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        invalid("env_kwargs", env_kwargs, "None or a dict of gymnasium.make keywords")
    kwargs = dict(env_kwargs or {})
    for k in ("difficulty", "plant_split"):
        if k in kwargs:
            invalid("env_kwargs", kwargs, f"without {k!r} (use the {k} argument)")
    bare = _bare_id(env_id)
    if bare not in gym.registry:
        invalid("env_id", env_id, "a registered Gymnasium env id (vibrogym's: "
                + ", ".join(k for k in gym.registry if k.startswith("Vibro")) + ")")
    # registered references hold for the env's default configuration only
    ref = reference if reference is not None else \
        (None if kwargs else REFERENCES.get((bare, difficulty, plant_split)))
    ref = None if ref is None else _reference(ref)
    ctrl = as_controller(policy)
    metric_fn = METRICS.get(bare)
    record = getattr(metric_fn, "record", ())
    options_fn = RESET_OPTIONS.get(bare)
    tasks = {k: v for k, v in (("difficulty", difficulty), ("plant_split", plant_split))
             if v is not None}

    t0 = time.perf_counter()
    env = _make_env(env_id, kwargs, tasks)
    try:
        box = env.action_space if isinstance(env.action_space, gym.spaces.Box) else None
        check = getattr(ctrl, "check_env", None)
        if callable(check):
            check(env)
        bar = None
        if progress:
            from tqdm.auto import tqdm
            bar = tqdm(total=len(seeds), desc=f"evaluate {bare}", unit="episode")
        eps = []
        for k, s in enumerate(seeds, start=int(start)):
            if callable(getattr(ctrl, "seed_episode", None)):
                ctrl.seed_episode(s)
            options = options_fn(k) if options_fn is not None else None
            eps.append(run_episode(env, ctrl, seed=s, options=options, record=record))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(ret=f"{eps[-1].episode_return:.3g}")
        if bar is not None:
            bar.close()
    finally:
        env.close()
    wall = time.perf_counter() - t0

    returns = np.array([e.episode_return for e in eps])
    per = tuple(metric_fn(e) for e in eps) if metric_fn is not None else ()
    means = {key: float(np.mean([m[key] for m in per])) for key in (per[0] if per else {})}
    mean_ret = float(returns.mean())
    drive = [action_metrics(e, box.low, box.high) if box is not None else
             {"action_tv": float("nan"), "at_bounds": float("nan")} for e in eps]
    return EvaluationResult(
        env_id=bare, difficulty=difficulty, plant_split=plant_split, episodes=len(eps),
        seed=int(seed), seeds=tuple(seeds), returns=tuple(map(float, returns)),
        lengths=tuple(e.steps for e in eps), mean_return=mean_ret,
        std_return=float(returns.std()), metrics=means, episode_metrics=per,
        reference=ref, score=None if ref is None else score(mean_ret, ref),
        policy=repr(ctrl), env_kwargs=kwargs, wall_time_s=wall,
        action_tv=float(np.mean([d["action_tv"] for d in drive])),
        at_bounds=float(np.mean([d["at_bounds"] for d in drive])),
        episode_action_tv=tuple(d["action_tv"] for d in drive),
        episode_at_bounds=tuple(d["at_bounds"] for d in drive))


# the plugin tasks' entries (issue 15), from their modules' ENV_ID, METRIC_RECORD,
# episode_metrics and REFERENCE ((J_ref, J_random) at medium on test_interp, or None); every
# task evaluates on the held-out piles 100 + k % 4 (training draws 0 .. pile_cache_size - 1).
# Imported last: the task modules use the helpers above.
def held_out_piles(k: int) -> dict:
    """Reset options of evaluation episode k: a pile never drawn in training."""
    return {"pile_index": 100 + k % 4}


def _register_plugin_tasks() -> None:
    from .env.plugins import TASK_PLUGINS
    for path in TASK_PLUGINS.values():
        mod = import_module(path.split(":")[0])
        register_metrics(mod.ENV_ID, record=mod.METRIC_RECORD)(mod.episode_metrics)
        RESET_OPTIONS[mod.ENV_ID] = held_out_piles
        if mod.REFERENCE is not None:
            REFERENCES[(mod.ENV_ID, "medium", "test_interp")] = tuple(mod.REFERENCE)


_register_plugin_tasks()
