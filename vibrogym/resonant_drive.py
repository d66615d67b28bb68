"""The resonant tray drive's API on :class:`vibrogym.Simulation` (a mixin).

With ``drive_model = "resonant"`` the vessel is a tray on springs driven by a force
F0 u sin(phi) and pushed back by the particles (kernel :mod:`vibrogym.dem.tray`).  This
module owns what a user sees of it: :meth:`ResonantDriveControls.set_drive_resonant` (duty,
frequency and angle on the smoothstep ramp of ``set_drive``) and the tray's outputs over the
last whole drive period -- amplitude, phase against the force, drive power, peak stroke --
and its state now.  SI units; angles in degrees where named ``*_deg``.
"""
from __future__ import annotations

import math

from . import validation as V
from .dem import layout as L
from .dem.drive import drive_phase, drive_values
from .dem.tray import tray_force, tray_schedule
from .drive_rules import DEFAULT_RAMP_TIME, MIN_STEPS_PER_PERIOD, check_angle_deg, check_duty

__all__ = ["ResonantDriveControls"]


class ResonantDriveControls:
    """The resonant drive's API (mixed into :class:`vibrogym.Simulation`: it works on the
    simulation's ``world``, ``scene``, ``time`` and ``dt``)."""

    @property
    def duty(self) -> float:
        """Resonant drive: the duty u (-) now (on its ramp); 0 with a kinematic drive."""
        if not self.scene.is_resonant:
            return 0.0
        return float(tray_schedule(self.time, self.world.drive)[0])

    @property
    def tray_amplitude(self) -> float:
        """Resonant drive: the tray's first-harmonic amplitude (m) along the drive line over
        the last whole drive period (a least-squares fit of s = a sin phi + b cos phi over the
        period's steps); NaN before the first period has ended."""
        return self._tray_output(L.DR_OUT_AMP)

    @property
    def tray_phase(self) -> float:
        """Resonant drive: lag (rad) of the tray's displacement behind the drive force
        F0 u sin(phi) over the last whole period: atan2(-b, a) of the fit (:attr:`tray_amplitude`);
        0 well below resonance, pi/2 at resonance, towards pi above.  NaN before the first."""
        return self._tray_output(L.DR_OUT_LAG)

    @property
    def drive_power(self) -> float:
        """Resonant drive: mean power (W) of the drive force on the tray, F0 u sin(phi) v,
        over the last whole period; NaN before the first."""
        return self._tray_output(L.DR_OUT_POWER)

    @property
    def tray_peak(self) -> float:
        """Resonant drive: largest |s| (m) over the last whole period (the stroke a striking
        limit compares with); NaN before the first."""
        return self._tray_output(L.DR_OUT_PEAK)

    @property
    def tray_state(self) -> dict:
        """Resonant drive: the tray now: ``displacement`` s (m) and ``velocity`` (m/s) along
        the drive line, ``force`` on it (N, drive + springs + damper + particles, at the last
        evaluation), ``energy`` (kinetic + spring, J), ``periods`` demodulated so far and
        ``period_end`` (s, end of the last one, -1 if none)."""
        self._require_resonant("tray_state")
        d = self.world.drive
        return {"displacement": float(d[L.DR_S]), "velocity": float(d[L.DR_V]),
                "force": float(d[L.DR_FORCE]), "energy": float(self.world.diag[L.D_E_TRAY]),
                "periods": int(d[L.DR_OUT_COUNT]), "period_end": float(d[L.DR_OUT_TIME])}

    def _tray_output(self, row: int) -> float:
        self._require_resonant("the tray's outputs")
        d = self.world.drive
        return float(d[row]) if d[L.DR_OUT_COUNT] > 0 else math.nan

    def _require_resonant(self, what: str) -> None:
        if not self.scene.is_resonant:
            raise ValueError(f"{what} exist only with drive_model = 'resonant' (scene "
                             f"'{self.scene.name}' has drive_model = '{self.scene.drive_model}')")

    # ------------------------------------------------------------ retuning
    def set_drive_resonant(self, duty: float, frequency: float, angle_deg: float | None = None,
                           ramp_time: float = DEFAULT_RAMP_TIME) -> None:
        """Retune a resonant tray's drive force F0 u sin(phi), phi' = 2 pi f: duty u in [0, 1],
        frequency f (Hz), drive angle of the tray's line to the floor (deg; None keeps it).

        Duty, frequency and angle follow the smoothstep ramp of :meth:`set_drive` over
        ``ramp_time`` seconds with accumulated phase, so the force is continuous; the tray's
        displacement and velocity are its own state (``vibrogym.dem.tray``) and always
        continuous.  Only for ``drive_model = "resonant"`` (else ``ValueError``).  The
        response comes back as :attr:`tray_amplitude`, :attr:`tray_phase`,
        :attr:`drive_power`, :attr:`tray_peak` (each over the last whole period) and
        :attr:`tray_state`.  The tray starts at rest at s = 0 when the simulation is built;
        :meth:`place` and :meth:`settle` keep its state (it rings with the bed).
        """
        self._require_resonant("set_drive_resonant()")
        u = check_duty("duty", duty)
        f_max = 1.0 / (MIN_STEPS_PER_PERIOD * self.dt)
        f = V.number("frequency", frequency,
                     f"a finite number in (0, {f_max:.4g}] Hz (at most 1 / ({MIN_STEPS_PER_PERIOD}"
                     f" dt) with dt = {self.dt:.3g} s)", lambda v: 0 < v <= f_max)
        drv = self.world.drive
        cur_u, cur_b, _rate = tray_schedule(self.time, drv)
        _a, cur_f, _b = drive_values(self.time, drv)
        beta = cur_b if angle_deg is None else math.radians(check_angle_deg("angle_deg", angle_deg))
        ramp = V.number("ramp_time", ramp_time, "a finite number >= 0 (s)", lambda v: v >= 0)
        w = self.world
        force_before = tray_force(self.time, drv, w.prm, w.diag)[0]
        phase = math.fmod(drive_phase(self.time, drv), 2.0 * math.pi)
        drv[L.DR_T0] = self.time
        drv[L.DR_TRAMP] = ramp
        drv[L.DR_PHASE0] = phase
        drv[L.DR_CYCLE] = math.floor(phase / (2.0 * math.pi))   # the period count re-based
        drv[L.DR_U0], drv[L.DR_U1] = (cur_u, u) if ramp > 0 else (u, u)
        drv[L.DR_F0], drv[L.DR_F1] = (cur_f, f) if ramp > 0 else (f, f)
        drv[L.DR_B0], drv[L.DR_B1] = (cur_b, beta) if ramp > 0 else (beta, beta)
        # the stored force on the tray takes the change of the schedule now (0 with a ramp;
        # a jump of duty or angle without one)
        drv[L.DR_FORCE] += tray_force(self.time, drv, w.prm, w.diag)[0] - force_before
        self._update_energy_tolerance()
