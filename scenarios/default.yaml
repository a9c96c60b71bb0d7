# attsim embedded default scenario (DESIGN.md §5).
#
# This file is compiled into every attsim binary (core/CMakeLists.txt embeds it), so `attsim run`
# with no scenario runs it from any directory. It is also the SCHEMA: a scenario file may only
# use keys that appear here (plus the data-sheet alternates named below), with the same type and
# shape (number, bool, string, list of length 3 or 4, 3x3 matrix). A scenario file is laid over
# this one: maps merge key by key, a list replaces the default list whole.
#
# Conventions (DESIGN.md §2): quaternions are scalar-last [q1 q2 q3 q4], Hamilton product,
# q_ib maps body coordinates to inertial ones; keys named q_* must be unit norm within 1e-6
# (they are normalised on load). Direction vectors (axis_b, boresight_s, sun_direction_i,
# axis_i) may have any non-zero length and are normalised on load. Units are SI unless the key
# name says otherwise (_deg, _arcsec, _hz, _ppm).
#
# Adding a key for your component: add it here with its unit in a comment; add a range rule
# in core/scenario.cpp (kRangeRules) if it has one. Keys ending in _hz must be > 0 and keys
# starting with sigma_ must be >= 0 without further work.

run:
  duration: 600.0          # [s] simulation time to run
  clock: lockstep          # lockstep | realtime (DESIGN.md §4)
  seed: 1                  # [-] integer >= 0; every process derives its stream from it and its name
  lcm_url: ""              # LCM provider URL; "" = LCM's default ($LCM_DEFAULT_URL or udpm ttl=0)
  prefix: ""               # channel prefix, e.g. "SC1_" -> SC1_ATT_TRUTH
  step: 0.001              # [s] dynamics integration step; the truth period must be a multiple of it
  truth_rate_hz: 100       # [Hz] ATT_TRUTH output rate; no sensor or controller rate may exceed it
  lockstep_timeout: 30.0   # [s] wall time a lockstep run waits for a silent participant before failing
  checkpoint_interval: 10.0  # [s] simulation time between state checkpoints for restarts; 0 = off
  cpu_affinity: auto       # auto | none. auto (2+ CPUs): each spacecraft's dynamics, gyro and
                           #   controller share one CPU that no other attsim run has claimed, every
                           #   other process runs off it (README "Speed"); none: the OS places them

spacecraft:
  inertia: [[12, 0.3, -0.2], [0.3, 14, 0.1], [-0.2, 0.1, 9]]  # [kg m^2] body frame, about the CoM; symmetric positive definite
  initial:
    q_ib: [0, 0, 0, 1]                 # [-] initial attitude, body -> inertial
    omega_b: [0.01, -0.02, 0.005]      # [rad/s] initial body rate
  # Reaction wheels: a standard 4-wheel pyramid, each spin axis 54.7356° (= acos(1/sqrt 3)) from
  # body +z and at 45°, 135°, 225°, 315° in azimuth, i.e. axis_b = [±1, ±1, 1]/sqrt(3). Any 3 of the
  # 4 axes span 3-D, so one wheel may fail. `wheels: []` means an ideal body-torque actuator:
  # ACTUATOR_CMD.torque_b is applied directly. An item needs axis_b; its other keys default to the
  # values of the first wheel below.
  wheels:
    - {axis_b: [0.57735026918962584, 0.57735026918962584, 0.57735026918962584], inertia: 0.01, max_torque: 0.1, max_speed: 600, viscous_friction: 0}
    - {axis_b: [-0.57735026918962584, 0.57735026918962584, 0.57735026918962584], inertia: 0.01, max_torque: 0.1, max_speed: 600, viscous_friction: 0}
    - {axis_b: [-0.57735026918962584, -0.57735026918962584, 0.57735026918962584], inertia: 0.01, max_torque: 0.1, max_speed: 600, viscous_friction: 0}
    - {axis_b: [0.57735026918962584, -0.57735026918962584, 0.57735026918962584], inertia: 0.01, max_torque: 0.1, max_speed: 600, viscous_friction: 0}
    # axis_b [-] spin axis, body frame; inertia [kg m^2] about the spin axis; max_torque [N m];
    # max_speed [rad/s] (600 rad/s ≈ 5730 rpm); viscous_friction [N m s/rad] (torque = -c·speed)

orbit:
  altitude: 500e3          # [m] circular orbit altitude above the mean equatorial radius
  inclination_deg: 97.4    # [deg] (Sun-synchronous at 500 km)
  raan_deg: 0              # [deg] right ascension of the ascending node
  phase_deg: 270           # [deg] argument of latitude at t = 0. 270: the run starts over the
                           #   south, where the orbit's zenith is near inertial -z, so the star
                           #   tracker (boresight body -z, see q_bs) sees the sky in the default
                           #   run's detumble, slew and hold (inertial, body z kept along inertial z)
                           #   and in the nadir track (boresight at zenith). At phase 0 the Earth
                           #   entered its exclusion cone (limb + 20°) at 61 s and the hold
                           #   coasted on the gyro alone (status 2 from 61 s to 517 s). The Sun (+x inertial)
                           #   stays > 50° from the boresight throughout (exclusion 30°).
  mu: 3.986004418e14       # [m^3/s^2] Earth's gravitational parameter (IERS/WGS 84)

disturbances:
  gravity_gradient: true           # gravity-gradient torque from orbit and inertia
  constant_torque_b: [0, 0, 0]     # [N m] constant body-frame torque
  torque_noise_sigma: 0            # [N m/sqrt(Hz)] white torque noise density per body axis; 0 = off

sensors:
  # Rate gyro (Farrenkopf model, REFERENCES.md "Attitude models"). Spacecraft-grade values of the
  # textbook examples (Crassidis & Junkins): sigma_v = sqrt(10)·1e-7 rad/sqrt(s),
  # sigma_u = sqrt(10)·1e-10 rad/s^1.5, initial bias 0.1 deg/h = 4.8481e-7 rad/s.
  # Data-sheet alternates, each accepted INSTEAD of its SI key (giving both in one file is an
  # error; the resolved scenario holds the SI key):
  #   arw_deg_per_sqrt_hr -> arw, rrw_deg_per_hr_per_sqrt_hr -> rrw,
  #   bias_instability_deg_per_hr -> bias_instability, initial_bias_deg_per_hr -> initial_bias_b.
  gyro:
    rate_hz: 100                       # [Hz] sample rate
    arw: 3.1622776601683792e-7         # [rad/sqrt(s)] angle random walk sigma_v = sqrt(10)·1e-7
    rrw: 3.1622776601683795e-10        # [rad/s^1.5] rate random walk sigma_u = sqrt(10)·1e-10
    initial_bias_b: [4.8481368110953605e-7, -4.8481368110953605e-7, 4.8481368110953605e-7]  # [rad/s] ±0.1 deg/h
    scale_factor_ppm: [0, 0, 0]        # [ppm] scale factor error per gyro axis
    misalignment_rad: [0, 0, 0]        # [rad] small-angle rotation vector of the gyro triad w.r.t. body
    bias_instability: 0                # [rad/s] Gauss-Markov bias sigma (flicker floor); 0 = off
    bias_correlation_time: 300         # [s] Gauss-Markov correlation time of bias_instability
    quantization_rad: 0                # [rad] angle quantum of delta_theta; 0 = off
    max_rate: 0.5                      # [rad/s] measurement range per axis (≈ 28.6 deg/s); saturates beyond
  # Star tracker: typical sigma_cross 1–10", sigma_roll 5–10x larger, 1–10 Hz (REFERENCES.md).
  star_tracker:
    rate_hz: 5                         # [Hz] sample rate
    sigma_cross_arcsec: 5              # [arcsec] 1-sigma noise about the two cross-boresight axes
    sigma_roll_arcsec: 40              # [arcsec] 1-sigma noise about the boresight (roll)
    latency: 0.0                       # [s] exposure to publication delay
    q_bs: [1, 0, 0, 0]                 # [-] sensor -> body mounting quaternion: 180° about body x, so the
                                       #     boresight (sensor +z) looks along body -z, at zenith while nadir
                                       #     tracking points body +z down (along +z the Earth would blind it)
    boresight_s: [0, 0, 1]             # [-] boresight, sensor frame
    dropout_probability: 0.0           # [-] probability in [0, 1] that a sample is lost
    sun_exclusion_deg: 30              # [deg] no solution when the Sun is closer to the boresight; 0 = off
    earth_exclusion_deg: 20            # [deg] same for the Earth's limb; 0 = off
    sun_direction_i: [1, 0, 0]         # [-] direction to the Sun, inertial frame (fixed over a run)
    max_rate: 0.035                    # [rad/s] (≈ 2 deg/s) no solution above this body rate

controller:
  rate_hz: 20                          # [Hz] control rate (the estimator propagates on every gyro sample)
  estimator: mekf                      # mekf | truth (truth: use ATT_TRUTH, for debugging the control law)
  gains:
    natural_frequency: 0.5             # [rad/s] closed-loop omega_n; K_p = 2 omega_n^2 J, K_d = 2 zeta omega_n J
    damping: 0.9                       # [-] closed-loop zeta
    integral: 0                        # [rad/s] integral gain corner frequency; 0 = off
  limits:
    max_rate: 0.05                     # [rad/s] body-rate limit of slews (≈ 2.9 deg/s)
    max_torque: 0.1                    # [N m] body-torque limit per axis
  detumble:
    threshold: 0.002                   # [rad/s] |omega_b| below which detumble counts as done
    dwell: 5.0                         # [s] time |omega_b| must stay below threshold
  command_timeout: 0.5                 # [s] realtime watchdog: an older ACTUATOR_CMD is replaced by zero torque
  # Commands at simulation times, in time order. Items by verb:
  #   {at, verb: detumble} | {at, verb: idle}
  #   {at, verb: slew, q_ib}            q_ib required: target attitude
  #   {at, verb: hold[, q_ib]}          without q_ib: hold the attitude at time `at`
  #   {at, verb: track, reference: nadir}
  #   {at, verb: track, reference: spin, axis_i: [x, y, z], rate: 0.01}   rate [rad/s]
  # `at` [s] >= 0.
  schedule:
    - {at: 0, verb: detumble}
    - {at: 120, verb: slew, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}   # 90° about body z
    - {at: 400, verb: hold, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}
    - {at: 500, verb: track, reference: nadir}

# The processes `attsim run` starts. Any entry may be replaced by another program speaking the same
# messages, or disabled; new entries may be added (command required; the other keys default to
# restart: on-failure, enabled: true, max_restarts: 3).
#   command: [program, args...]; restart: on-failure | always | never;
#   max_restarts [-] integer >= 0, restarts allowed per run.
processes:
  dynamics: {command: [attsim-dynamics], restart: on-failure, enabled: true, max_restarts: 3}
  gyro: {command: [attsim-gyro], restart: on-failure, enabled: true, max_restarts: 3}
  star_tracker: {command: [attsim-star-tracker], restart: on-failure, enabled: true, max_restarts: 3}
  controller: {command: [attsim-controller], restart: on-failure, enabled: true, max_restarts: 3}
  logger: {command: [attsim-logger], restart: on-failure, enabled: true, max_restarts: 3}

# Several spacecraft in one run (README "Several spacecraft"). [] = one spacecraft on run.prefix.
# Each item gets its own copy of every process above except the logger (dynamics, gyro, star
# tracker, controller, any added entry) on the channel prefix run.prefix + prefix; the ONE logger
# records every spacecraft's channels, and its flow control holds back every spacecraft's dynamics.
# Item keys:
#   name: a-z, 0-9, _ and - (required, unique); processes are NAME.dynamics, ..., and RUN/NAME/
#         holds that spacecraft's resolved scenario.yaml (with run.prefix and run.seed set), its
#         process logs, checkpoints and report;
#   prefix: channel prefix after run.prefix (default: NAME in upper case + "_", e.g. SC1_);
#   overrides: a map of any scenario keys (the schema of this whole file), laid over this scenario
#              for this spacecraft only (maps merge key by key, a list replaces whole). Give SI keys
#              there, not data-sheet alternates; run.duration, run.clock, run.lcm_url, run.prefix
#              and run.cpu_affinity are the run's and may not be overridden.
# Seeds: spacecraft i (0-based) runs with run.seed + i unless its overrides set run.seed.
# Example (scenarios/two_spacecraft.yaml):
#   fleet:
#     - {name: sc1}
#     - {name: sc2, overrides: {spacecraft: {initial: {omega_b: [0.02, 0.01, -0.01]}}}}
fleet: []
