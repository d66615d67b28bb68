"""Lagged differences of chosen observation entries: a strided history for learners.

This module owns the *history features* a learner may see besides the env's observation:
for named entries c (``env.unwrapped.obs_names``) and lags k (control intervals),

    h[c, k] = obs_t[c] - obs_{t-k}[c]

appended to the observation, entries outer, lags inner.  It is frame stacking (issue 16's
"a history of observations") made cheap for slow dynamics: VecFrameStack over the 6 s
a surge supply estimate needs would stack 60 full observations (1800 inputs), while the
mass balance the estimate rests on,

    Q_in ~ (C m dL + M_f dS) / (k dt)      (hopper level L / C, scale reading S / M_f),

is linear in two entries' differences over one lag.  The learner still has to find the
relation; nothing here tells it the plant's masses or which lag is right.

Before the first k intervals of an episode the missing past is the reset observation
(h = 0 until then).  Training (:class:`HistoryEnv`, a wrapper) and evaluation (the
controllers of ``agents/residual.py``) share :class:`LagDeltas`, so they compute the same
features from the same observations.  Units: those of the observation entries (each one
normalised as the env's docstring says), lags in control intervals.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["LagDeltas", "HistoryEnv", "history_spec"]


def _names(value, field: str) -> tuple:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not value \
            or not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"{field} = {value!r} is invalid: observation entry names "
                         "(env.unwrapped.obs_names), a list or a comma-separated string")
    return tuple(value)


def _lags(value, field: str) -> tuple:
    given = value
    if isinstance(value, str):
        try:
            value = [int(v) for v in value.split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"{field} = {value!r} is invalid: integers >= 1 (control "
                             "intervals), a list or a comma-separated string") from None
    ok = isinstance(value, (list, tuple)) and value and all(
        isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in value)
    if not ok or len(set(value)) != len(value):
        raise ValueError(f"{field} = {given!r} is invalid: distinct integers >= 1 (control "
                         "intervals), a list or a comma-separated string")
    return tuple(int(v) for v in value)


def history_spec(channels, lags) -> dict | None:
    """The JSON record of a history ({"channels": [...], "lags": [...]}), or None when both
    are empty; ``ValueError`` naming the field when one is bad or only one is given."""
    if not channels and not lags:
        return None
    if not channels or not lags:
        raise ValueError(f"history_channels = {channels!r} and history_lags = {lags!r} are "
                         "invalid together: give both (entries and lags) or neither")
    return {"channels": list(_names(channels, "history_channels")),
            "lags": list(_lags(lags, "history_lags"))}


class LagDeltas:
    """The features h[c, k] (module docstring) of the entries ``channels`` at ``lags``.
    :meth:`bind` resolves the names on an env's ``obs_names``; :meth:`reset` starts an
    episode; each call ``self(obs)`` records ``obs`` and returns its features (float32)."""

    def __init__(self, channels, lags):
        spec = history_spec(channels, lags)
        if spec is None:
            raise ValueError("LagDeltas needs channels and lags")
        self.channels, self.lags = tuple(spec["channels"]), tuple(spec["lags"])
        self.size = len(self.channels) * len(self.lags)
        self.index = None
        self.ring = np.zeros((max(self.lags) + 1, len(self.channels)), np.float64)
        self.head = 0

    def bind(self, obs_names) -> "LagDeltas":
        names = list(obs_names)
        missing = [c for c in self.channels if c not in names]
        if missing:
            raise ValueError(f"history_channels = {list(self.channels)!r} is invalid: "
                             f"{', '.join(missing)} not among this env's obs_names "
                             f"({', '.join(names)})")
        self.index = np.array([names.index(c) for c in self.channels])
        return self

    def reset(self, obs) -> None:
        if self.index is None:
            raise RuntimeError("LagDeltas.bind(obs_names) before reset")
        self.ring[:] = np.asarray(obs, np.float64).ravel()[self.index]
        self.head = 0

    def __call__(self, obs) -> np.ndarray:
        now = np.asarray(obs, np.float64).ravel()[self.index]
        n = len(self.ring)
        self.head = (self.head + 1) % n
        self.ring[self.head] = now
        past = self.ring[[(self.head - k) % n for k in self.lags]]     # (lags, channels)
        return (now[None, :] - past).T.ravel().astype(np.float32)

    def record(self) -> dict:
        return {"channels": list(self.channels), "lags": list(self.lags)}

    def __repr__(self) -> str:
        return f"LagDeltas({','.join(self.channels)} at {','.join(map(str, self.lags))})"


def extended_box(box: gym.spaces.Box, size: int) -> gym.spaces.Box:
    """``box`` with ``size`` unbounded entries appended (the features' space)."""
    low = np.concatenate([np.asarray(box.low, np.float32).ravel(),
                          np.full(size, -np.inf, np.float32)])
    high = np.concatenate([np.asarray(box.high, np.float32).ravel(),
                           np.full(size, np.inf, np.float32)])
    return gym.spaces.Box(low, high, dtype=np.float32)


class HistoryEnv(gym.Wrapper):
    """``env`` (e.g. an ``agents.residual.ResidualEnv``) with the features of ``history``
    (a :class:`LagDeltas`, bound here on ``env.unwrapped.obs_names``) appended to its
    observation.  The named entries must be the first ones of ``env``'s observation, as
    they are in the raw env and in a residual env (which appends a_base)."""

    def __init__(self, env: gym.Env, history: LagDeltas):
        super().__init__(env)
        self.history = history.bind(env.unwrapped.obs_names)
        self.observation_space = extended_box(env.observation_space, history.size)

    def _observe(self, obs):
        return np.concatenate([np.asarray(obs, np.float32).ravel(), self.history(obs)])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.history.reset(obs)
        return self._observe(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._observe(obs), reward, terminated, truncated, info
