"""Exceptions raised by vibrogym.

This module owns :class:`SimulationUnstable`, the error a simulation raises
when its state stops being trustworthy (non-finite values, an overlap beyond a
safe fraction of the minor semi-axis, energy growing without a source).  Bad
*input* (an invalid scene field, an unknown scene name, a malformed file) is
reported with the built-in :class:`ValueError` before any simulation starts.
"""

from __future__ import annotations

__all__ = ["SimulationUnstable", "PileNotSettledWarning"]


def _fmt_s(value: float | None) -> str:
    return "unknown" if value is None else f"{value:.6g} s"


class SimulationUnstable(RuntimeError):
    """The simulation became unstable; never return its state as a result.

    Attributes
    ----------
    message : str
        The caller's short description.
    time : float
        Simulated time at which the instability was detected (s).
    particle : int or None
        Index of the offending particle, or None when no single one is to blame.
    dt_used : float
        Time step in use (s).
    dt_safe : float or None
        Time step that would be safe for this scene, as estimated by the
        stability guard (s); None when no estimate is available.
    reason : str
        Machine-readable cause, e.g. ``"non-finite state"``, ``"overlap"``,
        ``"energy growth"``.
    """

    def __init__(self, message: str, *, time: float, particle: int | None,
                 dt_used: float, dt_safe: float | None, reason: str) -> None:
        self.message = str(message)
        self.time = float(time)
        self.particle = None if particle is None else int(particle)
        self.dt_used = float(dt_used)
        self.dt_safe = None if dt_safe is None else float(dt_safe)
        self.reason = str(reason)
        who = "no single particle" if self.particle is None else f"particle {self.particle}"
        super().__init__(
            f"{self.message} [reason: {self.reason}; time t = {self.time:.6g} s; {who}; "
            f"dt used = {_fmt_s(self.dt_used)}; safe dt = {_fmt_s(self.dt_safe)}]"
        )

    def __reduce__(self):
        # Keyword-only constructor: teach pickle (multiprocessing sweeps) to rebuild it.
        kwargs = dict(time=self.time, particle=self.particle, dt_used=self.dt_used,
                      dt_safe=self.dt_safe, reason=self.reason)
        return (_rebuild, (self.message, kwargs))


def _rebuild(message: str, kwargs: dict) -> SimulationUnstable:
    return SimulationUnstable(message, **kwargs)


class PileNotSettledWarning(RuntimeWarning):
    """A pile did not come to rest within its scene's ``settle_time_max``.

    Issued by :meth:`vibrogym.Simulation.settle`, which also sets ``Simulation.settled``
    to False (the envs report it as ``info["settled"]``).  Disks on a periodic floor, for
    example, have no rolling resistance and may keep creeping; filter this category to
    silence it: ``warnings.simplefilter("ignore", vibrogym.PileNotSettledWarning)``.
    """
