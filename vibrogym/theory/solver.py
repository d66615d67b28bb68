"""Piecewise-analytic solver of one rigid block on a vibrating trough (for ``theory``).

Owns the regime integration (stick, forward / backward slip, flight), event location
(sampling + brentq) and impacts; ``vibrogym.theory`` wraps it into the public API.
See ``vibrogym.theory`` for the model.  SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .. import validation as V
from ..drive_rules import check_angle_deg

STICK, FORWARD, BACKWARD, FLIGHT = 0, 1, 2, 3
MODE_NAMES = ("stick", "forward slip", "backward slip", "flight")
GRID_PER_PERIOD = 512          # uniform event-sampling cells per period
FIRST_SAMPLE = 1e-9            # first event sample after a segment start, in periods
ROOT_XTOL = 1e-14              # event-time tolerance, in periods
MAX_ORBIT = 8                  # longest periodic orbit (in drive periods) recognised
MAX_EVENTS_PER_PERIOD = 20000  # guard against a degenerate event cascade


# ----------------------------------------------------------------------------- helpers
def _one_minus_cos(h):
    return 2.0 * np.sin(0.5 * h) ** 2


def _h_minus_sin(h):
    """h - sin(h) without cancellation for small h."""
    h = np.asarray(h, dtype=float)
    h2 = h * h
    series = h * h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0 * (1.0 - h2 / 110.0))))
    return np.where(np.abs(h) < 0.1, series, h - np.sin(h))


@dataclass(frozen=True)
class _Params:
    w: float
    T: float
    gt: float          # g sin(alpha)
    gn: float          # g cos(alpha)
    ax: float          # a w^2 cos(beta)
    ay: float          # a w^2 sin(beta)
    mu: float
    e: float
    v_thr: float       # chattering threshold on the rebound velocity (m/s)

    def coeffs(self, mode):
        """(A_t, B_t, A_n, B_n): relative accelerations A + B sin(phi) along / normal."""
        if mode == FORWARD:
            return -self.gt - self.mu * self.gn, self.ax + self.mu * self.ay, 0.0, 0.0
        if mode == BACKWARD:
            return -self.gt + self.mu * self.gn, self.ax - self.mu * self.ay, 0.0, 0.0
        if mode == FLIGHT:
            return -self.gt, self.ax, -self.gn, self.ay
        return 0.0, 0.0, 0.0, 0.0

    def normal(self, phi):
        """N/m in contact (m/s^2)."""
        return self.gn - self.ay * np.sin(phi)

    def friction_needed(self, phi):
        """F_t/m that keeps the block stuck (m/s^2)."""
        return self.gt - self.ax * np.sin(phi)


def _vel(tau, v0, a, b, w, phi0):
    h = w * tau
    return v0 + a * tau + (b / w) * (math.sin(phi0) * np.sin(h) + math.cos(phi0) * _one_minus_cos(h))


def segment_position(tau, x0, v0, a, b, w, phi0):
    """Position (m) after ``tau`` s of a segment with acceleration a + b sin(w t + phi0)."""
    h = w * tau
    return (x0 + v0 * tau + 0.5 * a * tau * tau
            + (b / (w * w)) * (math.sin(phi0) * _one_minus_cos(h) + math.cos(phi0) * _h_minus_sin(h)))


def block_params(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg, gravity,
                 chatter_threshold):
    """Validated solver parameters of one block (SI; ``ValueError`` naming a bad argument)."""
    check_angle_deg("angle_deg", angle_deg)
    for name, val, ok, allowed in (
            ("amplitude", amplitude, lambda v: v >= 0, "a finite number >= 0 (m)"),
            ("frequency", frequency, lambda v: v > 0, "a finite number > 0 (Hz)"),
            ("mu", mu, lambda v: v >= 0, "a finite number >= 0"),
            ("restitution", restitution, lambda v: 0 <= v < 1, "a finite number in [0, 1)"),
            ("trough_angle_deg", trough_angle_deg, lambda v: abs(v) < 90,
             "a finite number in (-90, 90) (deg)"),
            ("gravity", gravity, lambda v: v > 0, "a finite number > 0 (m/s^2)"),
            ("chatter_threshold", chatter_threshold, lambda v: 0 < v < 1,
             "a finite number in (0, 1)")):
        V.number(name, val, allowed, ok)
    w = 2.0 * math.pi * frequency
    al, be = math.radians(trough_angle_deg), math.radians(angle_deg)
    aw2 = amplitude * w * w
    v_scale = max(amplitude * w, gravity / w)
    return _Params(w, 1.0 / frequency, gravity * math.sin(al), gravity * math.cos(al),
                   aw2 * math.cos(be), aw2 * math.sin(be), float(mu), float(restitution),
                   chatter_threshold * v_scale)


# ------------------------------------------------------------------ piecewise solver
class BlockSolver:
    """Event-driven integration of the rigid block; state relative to the trough."""

    def __init__(self, p: _Params, phase: float, u: float, v: float):
        self.p = p
        self.k = 0                       # current period index
        self.s = (phase % (2.0 * math.pi)) / p.w   # time within the period (s)
        self.x = 0.0                     # relative displacement along the floor (m)
        self.u = float(u)
        self.y = 0.0
        self.v = 0.0
        self.n_impacts = 0
        self.log = None                  # list of (t, kind, x, u, y, v) when recording
        if v > 0.0:
            self.mode, self.v = FLIGHT, float(v)
        else:
            self.mode = self._contact_mode(p.w * self.s, self.u)
        geo = np.geomspace(FIRST_SAMPLE, 1.0 / GRID_PER_PERIOD, 14)[:-1]
        self._grid = np.concatenate([geo, np.arange(1, GRID_PER_PERIOD + 1) / GRID_PER_PERIOD]) * p.T

    def _contact_mode(self, phi, u):
        """Mode of a block on the floor (y = v = 0) with relative tangential velocity u."""
        p = self.p
        n = float(p.normal(phi))
        if n <= 0.0:
            self.v = 0.0
            return FLIGHT
        if u > 0.0:
            return FORWARD
        if u < 0.0:
            return BACKWARD
        need = float(p.friction_needed(phi))
        if need > p.mu * n:        # friction cannot hold the block back: it lags behind
            return BACKWARD
        if need < -p.mu * n:
            return FORWARD
        return STICK

    def _event_functions(self, phi0):
        """(function of tau, kind) pairs whose negative sign marks the event."""
        p, mode = self.p, self.mode
        w = p.w
        if mode == FLIGHT:
            _, _, an, bn = p.coeffs(FLIGHT)
            y0, v0 = self.y, self.v
            return [(lambda t: segment_position(t, y0, v0, an, bn, w, phi0), "land")]
        fns = [(lambda t: p.normal(phi0 + w * t), "liftoff")]
        if mode == STICK:
            fns.append((lambda t: p.mu * p.normal(phi0 + w * t) - p.friction_needed(phi0 + w * t),
                        "slip_backward"))
            fns.append((lambda t: p.mu * p.normal(phi0 + w * t) + p.friction_needed(phi0 + w * t),
                        "slip_forward"))
        else:
            at, bt, _, _ = p.coeffs(mode)
            sgn, u0 = (1.0 if mode == FORWARD else -1.0), self.u
            fns.append((lambda t: sgn * _vel(t, u0, at, bt, w, phi0), "halt"))
        return fns

    def _find_event(self, span):
        """Earliest event in (0, span]: (tau, kind) or (span, None)."""
        phi0 = self.p.w * self.s
        grid = self._grid[self._grid < span]
        grid = np.append(grid, span)
        best_idx, hits = len(grid), []
        for fn, kind in self._event_functions(phi0):
            vals = np.asarray(fn(grid), dtype=float)
            neg = np.flatnonzero(vals < 0.0)
            if neg.size == 0:
                continue
            idx = int(neg[0])
            if idx < best_idx:
                best_idx, hits = idx, [(fn, kind)]
            elif idx == best_idx:
                hits.append((fn, kind))
        if not hits:
            return span, None
        if best_idx == 0:
            return float(grid[0]), hits[0][1]
        lo, hi = float(grid[best_idx - 1]), float(grid[best_idx])
        xtol = ROOT_XTOL * self.p.T
        roots = [(brentq(lambda t: float(fn(t)), lo, hi, xtol=xtol, rtol=1e-15), kind)
                 for fn, kind in hits]
        tau, kind = min(roots)
        # step onto the far side of the root so the new regime starts on its own side
        return min(hi, tau + xtol), kind

    def _advance(self, tau):
        p = self.p
        phi0 = p.w * self.s
        at, bt, an, bn = p.coeffs(self.mode)
        if self.mode != STICK:
            self.x = float(segment_position(tau, self.x, self.u, at, bt, p.w, phi0))
            self.u = float(_vel(tau, self.u, at, bt, p.w, phi0))
        if self.mode == FLIGHT:
            self.y = float(segment_position(tau, self.y, self.v, an, bn, p.w, phi0))
            self.v = float(_vel(tau, self.v, an, bn, p.w, phi0))
        self.s += tau

    def _transition(self, kind):
        p = self.p
        phi = p.w * self.s
        if kind == "liftoff":
            self.mode, self.y, self.v = FLIGHT, 0.0, 0.0
        elif kind == "slip_backward":
            self.mode, self.u = BACKWARD, 0.0
        elif kind == "slip_forward":
            self.mode, self.u = FORWARD, 0.0
        elif kind == "halt":
            self.u = 0.0
            self.mode = self._contact_mode(phi, 0.0)
        elif kind == "land":
            self.n_impacts += 1
            vn = min(self.v, 0.0)
            impulse = (1.0 + p.e) * -vn              # normal impulse per unit mass
            if abs(self.u) <= p.mu * impulse:
                self.u = 0.0
            else:
                self.u -= math.copysign(p.mu * impulse, self.u)
            self.y = 0.0
            rebound = -p.e * vn
            if rebound > p.v_thr:
                self.mode, self.v = FLIGHT, rebound
            else:                                    # chattering has accumulated: contact
                self.v = 0.0
                self.mode = self._contact_mode(phi, self.u)

    def run(self, n_periods: int):
        """Integrate ``n_periods`` whole periods from the start; per-period records."""
        p = self.p
        disp = np.zeros(n_periods)
        section = np.zeros((n_periods, 4))       # mode, u, y, v at each period end
        times = np.zeros((n_periods, 4))          # time spent in each mode per period
        impacts = np.zeros(n_periods, dtype=np.int64)
        for k in range(n_periods):
            x_start, imp_start, events = self.x, self.n_impacts, 0
            while True:
                span = p.T - self.s
                if span <= FIRST_SAMPLE * p.T:
                    if span > 0.0:
                        times[k, self.mode] += span
                        self._advance(span)
                    break
                tau, kind = self._find_event(span)
                times[k, self.mode] += tau
                self._advance(tau)
                if kind is None:
                    break
                self._transition(kind)
                if self.log is not None:
                    self.log.append(((k + self.s / p.T) * p.T, kind, MODE_NAMES[self.mode],
                                     self.x, self.u, self.y, self.v))
                events += 1
                if events > MAX_EVENTS_PER_PERIOD:
                    raise RuntimeError(f"more than {MAX_EVENTS_PER_PERIOD} events in period {k}: "
                                       "degenerate event cascade")
            self.s = 0.0
            disp[k] = self.x - x_start
            section[k] = (self.mode, self.u, self.y, self.v)
            impacts[k] = self.n_impacts - imp_start
        return disp, section, times, impacts
