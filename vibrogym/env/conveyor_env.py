"""The Gymnasium environment ``VibroConveyor-v0``: control a vibratory conveyor's drive.

This module owns the single-env shell (:class:`VibroConveyorEnv`): arguments,
``reset`` and ``step``.  What the env computes -- options (:mod:`.config`), action
map, observation, reward, setpoint schedules and the per-episode scene
(:mod:`.task`), the drive and a resonant tray's stroke limiter (:mod:`.drive`), the
settled-pile cache (:mod:`.piles`) and frames (:mod:`.render`)
-- is shared with the native vector env; the physics is :class:`vibrogym.Simulation`.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .. import validation as V
from ..contact_params import scene_dt
from ..measurement import snapshot
from ..simulation import Simulation
from . import drive
from . import task as core
from .config import PHYSICAL_PARAMS, EnvConfig
from ..plant.sensors import SensorSuite
from .piles import PILES, donor_scene
from .plant_split import draw_plant
from .plugins import TASK_PLUGINS, plugin_config
from .render import FrameRenderer, HumanViewer
from .sensor_obs import SensorObserver, sensor_obs_names

__all__ = ["VibroConveyorEnv"]

_RESET_OPTIONS = PHYSICAL_PARAMS + ("setpoint", "schedule", "setpoint_schedule",
                                         "setpoint_step", "setpoint_step_time", "pile_index",
                                         "disturbances")


class VibroConveyorEnv(gym.Env):
    """Drive a vibratory conveyor (2D DEM of elliptic particles) by amplitude and frequency.

    ## Description

    A bed of elliptic-cylinder particles lies in a trough that vibrates along a
    line at the drive angle beta to the floor, X = a cos(beta) sin(phi),
    Y = a sin(beta) sin(phi), phi' = 2 pi f (eq. (1) of "Vibratory conveyance of
    granular materials"); the particles are conveyed at the velocity V_m of
    eq. (15).  Each step the agent sets the amplitude a and frequency f; the
    drive moves to them along a smooth ramp (position and velocity of the
    vessel stay continuous) and holds them for one control interval while the
    DEM advances (``Simulation.set_drive`` + ``Simulation.step``).

    Task ``"feed_rate"`` (``VibroFeedRate-v0``; scene ``feeder``, ``obs_mode="sensors"``,
    kwargs ``difficulty``, ``feed_rate``): a mass-flow setpoint under lot changes,
    blockages and tares, in :mod:`vibrogym.env.feed_rate` (docs/tasks.md).
    Task ``"surge"`` (``VibroSurge-v0``; scene ``surge``, ``obs_mode="sensors"``, kwargs
    ``difficulty``, ``task_options``): a steady output rate from random dumps into a finite
    hopper (spill, starvation), in :mod:`vibrogym.env.surge` (docs/tasks.md); task
    ``"surge_small_dumps"`` (``VibroSurge-v1``) is the same with dumps half the size, twice
    as often (:mod:`vibrogym.env.surge_small_dumps`).
    Tasks (``task``): ``"setpoint"`` (``VibroConveyor-v0``) -- make the
    conveying velocity track a setpoint with little drive effort, default on
    the shipped ``periodic`` bed (40 paper particles, a 10-diameter periodic
    trough segment, steady state without end effects); ``"throughput"``
    (``VibroConveyorThroughput-v0``) -- maximise the mass discharged per
    second from a recirculating trough (discharged particles are re-fed at
    the left end), default the paper scene (105 particles) on a 0.2 m trough.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``, mapped linearly:
    ``a = a_lo + (u0 + 1)/2 (a_hi - a_lo)``, ``f = f_lo + (u1 + 1)/2 (f_hi - f_lo)``
    with ``amplitude_range = (a_lo, a_hi)`` (default 0.02 .. 0.3 mm) and
    ``frequency_range = (f_lo, f_hi)`` (default 40 .. 120 Hz).  The paper's
    operating point a = 0.1 mm, f = 100 Hz is u = (-0.4286, 0.5).  Entries
    outside [-1, 1] are clipped and ``info["action_clipped"]`` is True; a
    non-finite entry raises ``ValueError``.  Drive limits: ``max_acceleration``
    (m/s^2, on the peak acceleration a (2 pi f)^2) and ``max_stroke`` (m, on the
    peak-to-peak stroke 2a) scale the amplitude down; ``info["drive_limited"]``
    and ``info["amplitude_requested"]`` report it.

    **Resonant tray** (a scene with ``drive_model = "resonant"``, e.g. ``scene="resonant"``):
    the first entry sets the duty instead, ``u = (u0 + 1)/2`` in [0, 1], the second the
    frequency as above; each step calls ``Simulation.set_drive_resonant(u, f, angle_deg,
    ramp_time)`` and the tray answers with its own amplitude (``info["amplitude"]``, the
    last whole period, 0 before the first).  The drive limits act on that measured
    response (a stroke limiter, ``vibrogym.env.drive.StrokeLimiter``): with cap =
    ``drive_rules.amplitude_cap(f, max_acceleration, max_stroke)`` the duty is bounded by
    cap / G(f), G the tray's steady amplitude per unit duty (the empty tray's response
    times a load factor learnt from the measured amplitude each interval), which in
    steady state is the duty scaled down by cap / A; the measured amplitude then
    approaches the cap from below within a few intervals.  ``info["duty"]`` (applied),
    ``info["duty_requested"]`` and ``info["drive_limited"]`` report it.

    ## Observation Space

    ``Box(-10, 10, (n,), float32)``; entries are scaled to about [-1, 1]
    (values are clipped to the box); ``env.unwrapped.obs_names`` names them.
    ``obs_mode`` picks the layout: ``"privileged"`` (default; n = 11, the pile
    statistics, quantities no plant measures) or ``"sensors"`` (what a plant
    measures, with instrument faults).  v_s = ``velocity_scale`` (0.2 m/s),
    r = semi-major axis, L = trough length, Q_s = ``throughput_scale``
    (default fill mass * v_s / L, 0.64 kg/s for the throughput default).

    **obs_mode = "privileged"**

    | Num | Name                | Observation                                                      | Scale              |
    |-----|---------------------|------------------------------------------------------------------|--------------------|
    | 0   | conveying_velocity  | V_m over the last interval, relative to the vessel (m/s)         | / v_s              |
    | 1   | setpoint            | setpoint task: setpoint for the next interval (m/s)              | / v_s              |
    |     | throughput          | throughput task: discharged mass per second, last interval (kg/s)| / Q_s              |
    | 2   | setpoint_error      | setpoint task: setpoint - V_m (m/s)                              | / v_s              |
    |     | mean_throughput     | throughput task: discharged mass per second since reset (kg/s)   | / Q_s              |
    | 3   | centroid_x          | pile centroid x from the vessel's left end (m; ~0 if periodic)   | 2 x / L - 1        |
    | 4   | centroid_y          | pile centroid height above the floor (m)                         | / (10 r)           |
    | 5   | spread_x            | spread of x, standard deviation (m)                              | 2 s / L            |
    | 6   | height              | pile height, highest particle top above the floor (m)            | / (20 r)           |
    | 7   | in_flight           | fraction of particles in flight (touching nothing)               | 2 p - 1            |
    | 8   | rms_speed           | kinetic energy as rms speed sqrt(2 KE / M), lab frame (m/s)      | / v_s              |
    | 9   | amplitude           | current amplitude (m; 0 at reset gives -1.14 by default)         | range -> [-1, 1]   |
    | 10  | frequency           | current frequency (Hz)                                           | range -> [-1, 1]   |

    "range -> [-1, 1]" is linear, 2 (a - a_lo) / (a_hi - a_lo) - 1 (f likewise).
    Entries 3-8 are 0 when no particle is left in the trough.

    **obs_mode = "sensors"** (defaults: k = 10 scale samples, n_b = 8 profile bins; n = 31
    for the setpoint task, 30 for the throughput task, which has no ``setpoint`` entry).
    Each instrument is read once per step through ``vibrogym.plant.sensors.Sensor``
    (Gaussian noise, delay in whole control intervals, quantisation, dropout: a lost
    reading repeats the last one and its ``valid_*`` flag is 0) with the settings of
    ``sensors`` (a ``vibrogym.plant.sensors.SensorSuite``; defaults in its docstring).
    M_f = fill mass, n_particles * m (kg); C = hopper capacity (particles).

    | Num          | Name                                 | Observation                                                          | Scale              |
    |--------------|--------------------------------------|----------------------------------------------------------------------|--------------------|
    | 0 .. k-1     | scale_history_0 .. scale_history_9   | the scale's last k transmitted samples, oldest first (kg; 0 without a scale) | / M_f       |
    | k            | laser_height                         | bed height under a laser at ``laser_x`` (default 2/3 L) (m)          | / (10 r)           |
    | k+1 .. k+n_b | profile_0 .. profile_7               | camera: highest particle top in n_b equal bins along the trough (m)  | / (10 r)           |
    | k+n_b+1      | surface_velocity                     | top layer's mean velocity along the trough, relative to the tray (m/s) | / v_s            |
    | k+n_b+2      | amplitude                            | accelerometer: tray amplitude (m)                                    | range -> [-1, 1]   |
    | k+n_b+3      | frequency                            | accelerometer: tray frequency (Hz)                                   | range -> [-1, 1]   |
    | k+n_b+4      | hopper_level                         | reservoir level (particles; 0 without a hopper)                      | / C                |
    | (+1)         | tray_phase                           | resonant drive only: tray's lag behind the drive force (rad)         | / pi               |
    | (+2)         | drive_power                          | resonant drive only: drive's mean power, last period (W)             | / P_s              |
    | next         | setpoint                             | setpoint task only: setpoint for the next interval (m/s)             | / v_s              |
    | next 7       | valid_scale .. valid_hopper_level    | 1 = fresh reading, 0 = dropped (held): scale, laser, profile, surface_velocity, amplitude, frequency, hopper_level | 1 / 0 |
    | next 2       | valid_tray_phase, valid_drive_power  | resonant drive only: the same for tray_phase and drive_power         | 1 / 0              |

    With a resonant tray (n = 35 / 34) ``amplitude`` is the tray's measured amplitude
    (``Simulation.tray_amplitude``), and ``tray_phase`` and ``drive_power`` are
    instruments of the same fault model (``SensorSuite.tray_phase``, ``.drive_power``);
    the three read 0 before the tray's first whole period.  P_s = F0^2 / (2 c), the empty
    tray's power at resonance and full duty (2.39 W for the default tray;
    ``vibrogym.plant.sensors.power_scale``).  ``obs_mode="privileged"`` is unchanged
    (n = 11; its ``amplitude`` is the measured one, 0 before the first period).

    The sensor noise comes from a Generator spawned from ``np_random`` at each reset: the
    same seed gives the same observations, single env and vector env alike.

    ## Rewards

    Effort ``E = (a f / (a_hi f_hi))^2`` (the vessel's squared peak speed,
    normalised, in [0, 1]).  Setpoint task:
    ``r = -|V_m - setpoint| / setpoint_scale - effort_weight E`` (setpoint_scale
    0.05 m/s, effort_weight 0.1), with the setpoint the agent observed when
    choosing the action.  Throughput task:
    ``r = Q / Q_s - effort_weight E`` with Q the discharged mass per second of
    the interval.  Both add the action-change cost ``- action_change_weight C`` with
    ``C = sum((du / 2)^2) / 2`` in [0, 1], du the change of the applied action from the
    previous step (0 by default: ``action_change_weight`` = 0).  The terms are in
    ``info`` as ``reward_tracking`` or ``reward_throughput``, ``reward_effort`` and
    ``reward_action_change``.

    ## Actuator

    ``action_rate_limit`` r (None = off): each action entry moves at most r (in action
    units) per step from the previously applied action (the episode starts from
    (-1, -1), the lowest drive); ``info["rate_limited"]`` says when it cut, and
    ``info["action_change"]`` is C.  The drive limits apply after it (for a resonant tray:
    the stroke limiter on the measured amplitude, see Action Space).

    ## Starting State

    A settled pile at rest with the vessel at rest (a = 0, f = f_lo), t = 0.
    Piles are settled once per physical configuration and pile index
    (``pile_cache_size`` piles per configuration, index drawn with
    ``np_random``) and cached for the process, so resets after the first are
    cheap.  Setpoint schedules (``setpoint_schedule`` or
    ``reset(options={"schedule": ...})``): ``"constant"`` (``setpoint``,
    0.04 m/s), ``"step"`` (``setpoint`` then ``setpoint_step``, 0.08 m/s, from
    ``setpoint_step_time`` = 2.5 s), ``"random"`` (uniform in
    ``setpoint_range`` = (0.01, 0.12) m/s, switching after each interval with
    probability control_interval / ``setpoint_switch_time`` (1 s)).  The setpoints a
    schedule uses must lie in ``setpoint_range`` (else ``ValueError``).  ``info["settled"]``
    says whether the episode's pile came to rest within the scene's ``settle_time_max``.

    ## Episode End

    Truncation after ``max_episode_steps`` = 100 steps (5 s simulated at the
    default 0.05 s interval), by the ``TimeLimit`` wrapper of ``gymnasium.make``.
    Termination when no particle is left in the trough nor in a hopper (possible only
    in a scene with an open end).  An unstable simulation raises
    ``vibrogym.SimulationUnstable`` (never a silent garbage state).

    ## Arguments

    ``gymnasium.make("vibrogym:VibroConveyor-v0", **kwargs)``:

    * ``task`` ("setpoint" | "throughput"), ``render_mode`` (None | "rgb_array" |
      "human"): ``render()`` returns the RGB frame (H, W, 3) uint8, or with "human" shows
      it in a live matplotlib window (``vibrogym.env.render.HumanViewer``; drawn after every
      ``reset`` and ``step``, at about real time; headless-safe: with a non-interactive
      backend such as ``MPLBACKEND=Agg`` nothing is shown) and returns None.
    * ``scene``: None (the task's default), a shipped scene name, a TOML path
      or a ``vibrogym.Scene``; the throughput task runs it with
      ``right_end = "recirculate"``.  ``scene_overrides``: dict of any Scene
      fields.  ``fidelity`` ("fast"): the numerical preset of ``envs/fidelity/``
      (``vibrogym.fidelity``): "fast" (the default: paper stiffness and friction
      regularisation, dt 8x paper, the cheapest setting with no flagged cell over the
      env's operating box; see docs/speed_accuracy.md) or "paper" (the scene's own
      stiffness, dt and friction regularisation: the reference), a path to a preset TOML file, or a
      ``vibrogym.fidelity.Fidelity``.  Fields given in ``scene_overrides`` win over
      the preset.
      ``stiffness_scale`` (None = the preset's): divides stiffness_pp and
      stiffness_pw instead of the preset's factor (the automatic dt grows by its
      square root).
    * Physical parameters (None = the scene's value), also per episode via
      ``reset(options=...)``: ``flat_ratio``, ``friction_pp``, ``friction_pw``,
      ``restitution_pp``, ``restitution_pw``, ``n_particles``,
      ``trough_angle_deg``.  ``randomize``: {name: (low, high) uniform
      (integers for n_particles) or [choices]}, drawn at every reset from
      ``np_random``; reset options win over draws, draws over kwargs.
    * Drive: ``control_interval`` (0.05 s), ``amplitude_range`` ((2e-5, 3e-4) m),
      ``frequency_range`` ((40, 120) Hz), ``angle_deg`` (30), ``ramp_time``
      (None = min(0.02 s, control_interval / 2)), ``max_acceleration``,
      ``max_stroke`` (None = no limit).
    * Task: ``setpoint``, ``setpoint_schedule``, ``setpoint_step``,
      ``setpoint_step_time``, ``setpoint_range``, ``setpoint_switch_time``,
      ``setpoint_scale``, ``velocity_scale``, ``throughput_scale``,
      ``effort_weight`` (see above); ``action_rate_limit``, ``action_change_weight``
      (see Actuator and Rewards).
    * ``pile_cache_size`` (4): settled piles per configuration;
      ``render_size`` ((640, 320)): (width, height) of rendered frames.
    * ``scale``: the discharge scale under an open right end (:mod:`vibrogym.plant.scale`,
      docs/plant.md): None (default) = ``vibrogym.plant.ScaleConfig()`` when the scene's
      ``right_end`` is "open" (drop 0.1 m, lag 0.05 s, noise 0.2 g, resolution 0.1 g,
      50 Hz), no scale otherwise; False = no scale; a ``ScaleConfig`` or a dict of its
      fields (a ``ValueError`` unless ``right_end`` is "open").  Its noise Generator is
      spawned from ``np_random`` at each reset.  ``env.unwrapped.tare_scale()`` empties it.
    * ``obs_mode`` ("privileged" | "sensors") and ``sensors`` (with "sensors" only: None =
      the default ``SensorSuite``, a ``SensorSuite``, or a dict of its fields where a
      sensor's entry may be a dict of ``SensorConfig`` fields merged into its default,
      e.g. ``sensors={"laser": {"noise_std": 1e-3, "dropout": 0.05}, "profile_bins": 4}``).

    ## Hopper

    A scene with ``left_end = "hopper"`` (e.g. ``scene="feeder"``: a hopper and gate at the
    left end, an open right end over the scale) is choke-fed from a reservoir
    (docs/hopper.md).  Its settled piles carry the reservoir (particles and insertion
    angles) and the active mask.  ``env.unwrapped.dump_into_hopper(n, overflow="raise")``
    puts n particles of new material into the reservoir (from the particle slots outside
    the plant: discharged ones; beyond the free capacity ``ValueError``, or with
    ``overflow="spill"`` the excess is refused; returns the count taken) and
    ``env.unwrapped.refill_hopper()`` fills it to capacity; both record a refill of the
    mass balance, the only change of its ``total``; their insertion angles come from a
    Generator spawned from ``np_random``.  With the throughput task a hopper scene keeps
    its open end (no recirculation).

    Reset options: the physical parameters above, ``setpoint``, ``schedule``
    (or ``setpoint_schedule``), ``setpoint_step``, ``setpoint_step_time``,
    ``pile_index`` and (feed_rate) ``disturbances``; they apply to that episode only.  Unknown or invalid
    keywords and options raise ``ValueError`` naming them.

    ## Info

    ``reset`` and every ``step`` give, besides the keys above:

    * ``mass_balance``: dict in kg -- ``hopper`` (the reservoir; 0 without one), ``trough`` (active
      particles), ``falling`` (discharged over an open end, not landed), ``scale``
      (landed since the last tare), ``removed`` (tared away, discharged with no scale, or
      lost over an open left end) and ``total``; the parts sum to ``total`` (particle
      counts times the particle mass), and ``total`` is the episode's particle count
      times the mass plus the hopper refills (dumps), the only change.  A recirculating end re-feeds
      particles at once: they stay in ``trough``.  ``mass_balance_counts``: the same in
      particles (integers, summing exactly).
    * ``hopper_level``: particles in the hopper reservoir (0 without one).
    * ``scale_reading`` (with a scale): the scale's held sample (kg) at the interval's end.
    * Each step also: ``time``, ``conveying_velocity``, ``throughput``, ``n_discharged``,
      ``amplitude``, ``frequency``, ``amplitude_requested``, ``acceleration``,
      ``action_clipped``, ``drive_limited``, ``effort``, ``n_active`` and the reward terms.
      A resonant tray has ``duty``, ``duty_requested``, ``tray_phase`` (rad) and
      ``drive_power`` (W) instead of ``amplitude_requested``; its ``amplitude`` (and so
      ``acceleration`` and the effort E) is the measured one.

    ## Vectorized environment

    ``gymnasium.make_vec("vibrogym:VibroConveyor-v0", num_envs=N, **kwargs)``
    gives :class:`vibrogym.env.vector_env.VibroConveyorVectorEnv` (the registered
    ``vector_entry_point``): N conveyors whose DEM advances in one batched
    compiled call per step (numba threads, one world each), sharing
    :mod:`vibrogym.env.task` with this class, so sub-env i with seed s + i is
    step for step this env with seed s + i.  ``autoreset_mode`` "next_step"
    (default) or "same_step"; truncation after ``max_episode_steps`` is done by
    the vector env.  :class:`vibrogym.env.sb3_adapter.SB3VecEnv` wraps it for
    Stable-Baselines3.

    ## Version History

    * v0: initial version.  ``VibroConveyorThroughput-v0`` (task ``"throughput"``) is kept
      for this one version only: its reward (discharged mass per second) is maximised by the
      corner of the action box.  ``VibroSurge-v0`` (task ``"surge"``,
      :mod:`vibrogym.env.surge`) replaces it: a steady output rate from random dumps into a
      finite hopper, where the mass balance fixes the mean output.
      ``VibroFeedRate-v0`` changed before its first benchmark release (issue 15): control
      interval 0.1 -> 0.05 s, 300 -> 600 steps (still 30 s), scene ``feeder`` -> ``feed_rate``
      (a 0.12 m trough); returns of the earlier build are not comparable.
      ``VibroResonantDrive-v0`` gained a load change within the episode before its first
      benchmark release (2026-12-17: a riding load toggled on the tray at medium and hard,
      ``task_options`` ``load_step`` / ``load_events``); returns of the earlier build are
      not comparable.  Later the same day, for the reference's seed spread (issue 15 gate 4):
      its random setpoints cycle through three bands of the range (``setpoint_strata=3``)
      and the stiffness drift only softens the springs (``drift_direction="down"``; the
      earlier build: plain uniform setpoints, drift of either sign -- both still available
      as ``task_options``); again not comparable with earlier returns.
    * v1 (``VibroDosing-v1`` only, 2026-12-18; task ``"dosing_line"``,
      :mod:`vibrogym.env.dosing_line`): the dosing plant of ``VibroDosing-v0`` scored as a
      filling line -- +1 per fill within the OIML R 61 tolerance, -1 per fill short beyond
      it, 0 per fill over it, over 120 s of back-to-back fills (2400 steps).  Under v0's
      penalty reward a random drive overfills every fill for its whole time-out, so no
      policy could score above S = 106.5 and a constant trickle scored 92 (docs/tasks.md).
      ``VibroDosing-v0`` is kept unchanged (its trajectories and returns are bit for bit
      those of the earlier build).
    * v1 (``VibroSurge-v1``, 2026-12-18; task ``"surge_small_dumps"``,
      :mod:`vibrogym.env.surge_small_dumps`): the surge plant of ``VibroSurge-v0`` with every
      difficulty level's dump sizes and intervals halved (medium: 5-20 particles every 1-2 s;
      the same mean inflow), for issue 15's gate 4: v0's reference, sized for its largest
      dump, cannot follow supply rates above 2 Q_nom and spills, which spread its returns
      (seed spread of J_ref 11.2 %).  Everything else is v0's; given v1's dumps, v0 runs the
      same episode step for step.  ``VibroSurge-v0`` is kept unchanged.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    def __init__(self, render_mode=None, *, task="setpoint", scene=None, fidelity="fast",
                 stiffness_scale=None, scene_overrides=None, randomize=None,
                 flat_ratio=None, friction_pp=None, friction_pw=None, restitution_pp=None,
                 restitution_pw=None, n_particles=None, trough_angle_deg=None,
                 pile_cache_size=4, render_size=(640, 320), scale=None, sensors=None,
                 **config):
        unknown = sorted(set(config) - set(EnvConfig.field_names()))
        if unknown:
            raise ValueError("unknown keyword argument(s) " + ", ".join(map(repr, unknown))
                             + " for VibroConveyorEnv; allowed: see its docstring (Arguments)")
        V.choice("render_mode", render_mode, (None,) + tuple(self.metadata["render_modes"]))
        self.cfg = EnvConfig(task=task, **config)
        self.fidelity = core.resolve_fidelity(fidelity, stiffness_scale)
        self.pile_cache_size = V.integer("pile_cache_size", pile_cache_size, "an integer >= 1",
                                         lambda v: v >= 1)
        nominal = core.base_scene(scene, self.cfg.task)
        if scene_overrides is not None:
            if not isinstance(scene_overrides, dict):
                V.invalid("scene_overrides", scene_overrides, "None or a dict of Scene fields")
            nominal = core.base_scene(nominal.replace(**scene_overrides), self.cfg.task)
        self.params = {k: v for k, v in dict(
            flat_ratio=flat_ratio, friction_pp=friction_pp, friction_pw=friction_pw,
            restitution_pp=restitution_pp, restitution_pw=restitution_pw,
            n_particles=n_particles, trough_angle_deg=trough_angle_deg).items() if v is not None}
        # the configured scene (kwargs applied, no randomisation): validates the kwargs now
        self._explicit = tuple(scene_overrides or ())      # fields the preset must not touch
        self.scene = core.episode_scene(nominal, self.params, self.fidelity, self._explicit)
        self.randomize = core.check_randomize(randomize, self.scene)
        if self.cfg.task in TASK_PLUGINS:    # the difficulty's scale (a dict changes it)
            scale = self.cfg.task_options.scale_config(scale)
        self.scale_config = core.resolve_scale(scale, self.scene)
        dt = scene_dt(self.scene)
        if self.cfg.control_interval < dt:
            V.invalid("control_interval", self.cfg.control_interval,
                      f">= the scene's time step dt = {dt:.3g} s")
        self._nominal = nominal
        self.scales = core.ObsScales.from_scene(self.cfg, self.scene)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        if self.cfg.obs_mode == "sensors":
            if hasattr(self.cfg.task_options, "sensor_suite"):   # the difficulty's sensors
                sensors = self.cfg.task_options.sensor_suite(sensors)
            self.sensor_suite = SensorSuite.from_spec(sensors)
            self.obs_names = sensor_obs_names(self.cfg.task, self.sensor_suite,
                                              self.scene.is_resonant)
        else:
            if sensors is not None:
                V.invalid("sensors", sensors, "None with obs_mode='privileged' (the sensor "
                          "suite is observed only with obs_mode='sensors')")
            self.sensor_suite = None
            self.obs_names = core.privileged_names(self.cfg.task)
        self.observation_space = spaces.Box(core.OBS_LOW, core.OBS_HIGH, (len(self.obs_names),),
                                            np.float32)
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=1.0 / self.cfg.control_interval)
        self.viewer = HumanViewer(self.metadata["render_fps"], "vibrogym") \
            if render_mode == "human" else None
        self.renderer = FrameRenderer(self.scene, render_size, self.cfg.velocity_scale,
                                      self.scale_config)
        self.sim: Simulation | None = None
        self.last_action = core.INITIAL_ACTION.copy()
        self.task = None
        self.scale = None            # the episode's DischargeScale (None without one)
        self.interval_velocity = 0.0  # V_m of the last interval (m/s; set by finish_step)
        self.ledger = None           # the episode's MassLedger
        self.observer = None         # the episode's SensorObserver (obs_mode="sensors")
        self.limiter = None          # the episode's StrokeLimiter (resonant drive)

    # ------------------------------------------------------------ episode
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        allowed = _RESET_OPTIONS + (plugin_config(self.cfg.task).RESET_OPTIONS
                                    if self.cfg.task in TASK_PLUGINS else ())
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError("unknown reset option(s) " + ", ".join(map(repr, unknown))
                             + "; allowed: " + ", ".join(allowed))
        params = {}
        if self.cfg.plant_split is not None:     # a plant of the split (own rng stream);
            # the env's explicit kwargs and scene_overrides win over its draws
            drawn = draw_plant(self.cfg.plant_split, self.scene.trough_angle_deg,
                               self.np_random.spawn(1)[0], self.cfg.task_options)
            params.update({k: v for k, v in drawn.items() if k not in self._explicit})
        params.update(self.params)
        params.update(core.draw_randomized(self.randomize, self.np_random))
        params.update({k: options[k] for k in PHYSICAL_PARAMS if k in options})
        try:
            scene = core.episode_scene(self._nominal, params, self.fidelity, self._explicit)
        except ValueError as exc:
            raise ValueError(f"reset options / randomize: {exc}") from None
        if "pile_index" in options:      # any pile; draws use the first pile_cache_size
            k = options["pile_index"]
            V.integer("reset option pile_index", k, "an integer >= 0 (drawn piles are "
                      f"0 .. {self.pile_cache_size - 1}; evaluation uses >= 100)",
                      lambda v: v >= 0)
        else:
            k = int(self.np_random.integers(self.pile_cache_size))
        self.task = core.make_task(self.cfg, self.np_random, options)
        relax = self.cfg.task == "throughput" or self.cfg.task in TASK_PLUGINS
        if self.cfg.plant_split is not None:     # the shape's pile at nominal friction/incline
            pile = PILES.get(donor_scene(scene, self.scene), int(k), relax=relax)
        else:
            pile = PILES.get(scene, int(k), donor=donor_scene(scene, self.scene), relax=relax)
        sim = Simulation(scene, seed=int(k), settle=False)
        pile.place_into(sim)
        if scene.is_resonant:    # the tray at rest, undriven; a new stroke limiter
            sim.set_drive_resonant(0.0, self.cfg.frequency_range[0], self.cfg.angle_deg,
                                   ramp_time=0.0)
            self.limiter = drive.StrokeLimiter(scene, self.cfg.control_interval)
        else:
            sim.set_drive(0.0, self.cfg.frequency_range[0], self.cfg.angle_deg, ramp_time=0.0)
        self.sim = sim
        self.last_action = core.INITIAL_ACTION.copy()   # applied action (rate limit, change cost)
        self.scale, self.ledger = core.make_plant(self.scale_config, sim, self.np_random)
        if scene.has_hopper:     # the env's dumps draw insertion angles from its own seed
            sim.hopper_rng = self.np_random.spawn(1)[0]
        self.pile_index = int(k)
        self._n_steps = max(1, int(round(self.cfg.control_interval / sim.dt)))
        self._mass_out = 0.0
        self._elapsed = 0.0
        if hasattr(self.task, "start"):          # task hooks: vibrogym.env.plugins
            self.task.start(self)
        if self.sensor_suite is not None:
            self.observer = SensorObserver(self.sensor_suite, self.cfg, self.scene,
                                           self.np_random.spawn(1)[0])
            obs = self._clip(self.observer.reset(sim, self.scale, self.task))
        else:
            obs = core.observation(self.cfg, self.scales, sim, 0.0, self.task, 0.0, 0.0)
        info = {"time": sim.time, "pile_index": self.pile_index, "dt": sim.dt,
                "settled": pile.settled,
                "steps_per_interval": self._n_steps,
                **{p: getattr(scene, p) for p in PHYSICAL_PARAMS},
                **core.plant_info(self.ledger, sim, self.scale)}
        if self.task is not None:
            info["setpoint"] = self.task.value
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        pending = self.begin_step(action)
        self.sim.step(self._n_steps)
        out = self.finish_step(pending)
        if self.render_mode == "human":
            self.render()
        return out

    @property
    def steps_per_interval(self) -> int:
        """DEM steps of one control interval (set at reset; depends on the episode's dt)."""
        return self._n_steps

    def begin_step(self, action):
        """First half of ``step``: map the action and retune the drive (no physics yet).

        The native vector env calls this for every sub-env, advances all
        simulations in one batched call, then calls :meth:`finish_step`.
        """
        if self.sim is None:
            raise RuntimeError("VibroConveyorEnv.step() called before reset()")
        cfg, sim = self.cfg, self.sim
        cmd = core.map_action(action, cfg, self.last_action, sim.scene.is_resonant)
        setpoint = None if self.task is None else self.task.value
        if hasattr(self.task, "before_step"):    # mid-episode events (feed_rate)
            self.task.before_step(self)
        before = snapshot(sim)
        cmd = drive.apply_drive(sim, cmd, cfg, self.limiter)
        return cmd, setpoint, before

    def finish_step(self, pending):
        """Second half of ``step``: measure the interval, reward and observe."""
        cmd, setpoint, before = pending
        self.last_action = cmd.action
        cfg, sim = self.cfg, self.sim
        cmd = drive.measured_command(sim, cmd)      # resonant: the tray's measured amplitude
        after = snapshot(sim)
        core.advance_plant(self.scale, sim, before.time)
        v_m, thr = core.interval_rates(before, after, sim.scene.particle_mass)
        span = after.time - before.time
        self._mass_out += thr * span
        self._elapsed += span
        self.interval_velocity = v_m             # V_m of this interval (m/s), for the task hooks
        if hasattr(self.task, "reward"):         # the task's own reward (feed_rate)
            rew, terms = self.task.reward(self, thr, setpoint, cmd, span)
        else:
            rew, terms = core.reward(cfg, self.scales, v_m, thr, setpoint, cmd)
        if self.task is not None:
            self.task.advance()
        if self.observer is not None:
            obs = self._clip(self.observer.read(sim, self.scale, self.task))
        else:
            obs = core.observation(cfg, self.scales, sim, v_m, self.task, thr,
                                   self._mass_out / self._elapsed)
        n_active = int(after.active.sum())
        info = {"time": after.time, "conveying_velocity": v_m, "throughput": thr,
                "n_discharged": after.n_discharged - before.n_discharged,
                **drive.drive_info(sim, cmd), "action_clipped": cmd.action_clipped,
                "rate_limited": cmd.rate_limited, "action_change": cmd.action_change,
                "effort": core.effort(cmd.amplitude, cmd.frequency, cfg), "n_active": n_active,
                **terms, **core.plant_info(self.ledger, sim, self.scale)}
        if setpoint is not None:
            info["setpoint"] = setpoint
        terminated = (n_active == 0 and sim.hopper_level == 0
                      and getattr(self.task, "ends_when_empty", True))
        if getattr(self.task, "terminated", False):     # a plugin task's own end (e.g. striking)
            terminated = True
        return obs, rew, terminated, False, info

    @staticmethod
    def _clip(obs) -> np.ndarray:
        return np.clip(np.nan_to_num(obs), core.OBS_LOW, core.OBS_HIGH).astype(np.float32)

    # ------------------------------------------------------------- hopper
    def _hopper_sim(self, what: str) -> Simulation:
        if self.sim is None:
            raise RuntimeError(f"VibroConveyorEnv.{what}() called before reset()")
        if not self.sim.scene.has_hopper:
            raise RuntimeError(f"VibroConveyorEnv.{what}(): this env's scene "
                               f"'{self.sim.scene.name}' has no hopper (left_end = 'hopper', "
                               "e.g. scene='feeder')")
        return self.sim

    def dump_into_hopper(self, n: int, overflow: str = "raise") -> int:
        """Dump ``n`` particles of new material into the hopper now; returns those taken.

        :meth:`vibrogym.Simulation.dump_into_hopper` (the particles come from the slots
        outside the plant -- discharged ones -- and the excess over the free capacity
        raises ``ValueError`` or, with ``overflow="spill"``, is refused); the mass balance
        records them as a refill (:meth:`vibrogym.plant.MassLedger.refill`), the only
        change of ``info["mass_balance"]["total"]``."""
        taken = self._hopper_sim("dump_into_hopper").dump_into_hopper(n, overflow)
        self.ledger.refill(taken)
        return taken

    def refill_hopper(self) -> int:
        """Fill the hopper to capacity from the particle slots outside the plant (as many as
        there are); returns how many went in (a refill of the mass balance)."""
        taken = self._hopper_sim("refill_hopper").refill_hopper()
        self.ledger.refill(taken)
        return taken

    def plant_info(self) -> dict:
        """The plant's info keys now (``mass_balance``, ``mass_balance_counts``,
        ``hopper_level``, ``scale_reading``): e.g. right after a dump or a tare."""
        if self.sim is None:
            raise RuntimeError("VibroConveyorEnv.plant_info() called before reset()")
        return core.plant_info(self.ledger, self.sim, self.scale)

    def tare_scale(self) -> float:
        """Empty the discharge scale now (:meth:`vibrogym.plant.DischargeScale.tare`);
        returns the mass removed (kg; it moves to ``mass_balance["removed"]``)."""
        if self.sim is None:
            raise RuntimeError("VibroConveyorEnv.tare_scale() called before reset()")
        if self.scale is None:
            raise RuntimeError("VibroConveyorEnv.tare_scale(): this env has no discharge scale "
                               "(a scale needs scene right_end = 'open'; see the scale argument)")
        return self.scale.tare()

    # ------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("VibroConveyorEnv.render() called without a render_mode; "
                            'make the env with render_mode="rgb_array" or "human"')
            return None
        if self.sim is None:
            raise RuntimeError("VibroConveyorEnv.render() called before reset()")
        frame = self.renderer.frame(self.sim, self.scale)
        if self.render_mode == "human":
            self.viewer.show(frame)
            return None
        return frame

    def close(self):
        if self.viewer is not None:
            self.viewer.close()
        self.sim = None
