# coman_daemon configuration.  Every key is validated at start (the error names the key);
# `coman_daemon --print-config` shows the effective configuration after command-line
# overrides.  Paths are relative to this file.

robot_config: coman.yaml          # models and actuator parameters
gains: gains.yaml                 # controller gains (A, B, C per phase)

hal: sim                          # sim | robot | idle   (--hal)
sim:
  plant: reduced                  # reduced | contact    (--plant)
  realtime: false                 # pace to the wall clock (--realtime on|off)
  initial_phase: DS

rate_hz: 1000                     # control rate, 100 .. 5000 (--rate)
controller: A                     # A (PDD) | B (PPDD) | C (PD)  (--controller)
feedforward: exact                # exact (eqs. C1-C2) | gravity (Fig. 7 G_ff at q_d) | none, or
                                  # terms joined by + (docs/controllers.md)  (--feedforward)
initial_mode: hold                # idle | hold | balance | walk

lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"   # TTL 0: never leaves this host (--lcm-url)
  auth_key_file: ""               # HMAC-SHA256 key (>= 16 bytes) commands must be signed with; for a
                                  # bridge on a network with other users ("" = none; --auth-key-file)
  status_rate_hz: 50
  channels:
    state: COMAN_STATE            # joint_state_t, every tick
    ft: COMAN_FT                  # force_torque_t, every tick
    command: COMAN_VOLTAGE        # voltage_command_t, every tick
    status: COMAN_STATUS          # controller_status_t, status_rate_hz
    operator: COMAN_COMMAND       # operator_command_t (in)
    reference: COMAN_REFERENCE    # joint_reference_t (in)
    gains: COMAN_GAINS            # gains_update_t (in)
    gains_ack: COMAN_GAINS_ACK    # gains_ack_t (out)
    robot_sensors: COMAN_ROBOT_SENSORS   # robot HAL: joint_state_t from the robot (in)
    robot_ft: COMAN_ROBOT_FT             # robot HAL: force_torque_t from the robot (in)
    robot_command: COMAN_ROBOT_VOLTAGE   # robot HAL: voltage_command_t to the robot (out)
    walk: COMAN_WALK              # walk_state_t, every tick: reference, phase, CoM, CoP

limits:
  voltage: 24.0                   # V, saturation per drive
  slew_v_per_tick: 1.0            # V, largest change of a drive's voltage per tick
  soft_stop_margin: 0.05          # rad, inside the URDF limits where the soft stop acts
  soft_stop_gain: 200.0           # V/rad, pushing back beyond the margin (out-pulls the stiffest position gain in use)
  max_link_velocity: 60.0         # rad/s, a faster reading is implausible (a sensor fault); a
                                  # freed swing ankle whips to ~15 rad/s in the reduced plant
  # Faults that stop the robot (-> safe, latched until reset; docs/daemon.md):
  joint_limit_tolerance: 0.05     # rad past a URDF joint limit
  max_link_acceleration: 8000.0   # rad/s^2 implied by two consecutive frames' velocities (0: off)
  max_velocity_mismatch: 2.5      # rad/s between the velocity readings and the position change of
                                  # two consecutive frames (trapezoid rule), link or motor (0: off)
  max_ft_force: 2000.0            # N, any force component of a foot FT sensor
  max_ft_torque: 200.0            # Nm, any torque component

gain_bounds:                      # gains file and gains_update_t: refused outside [min, max]
  K_m1: [0.0, 400.0]              # V/rad (must also be > 0)
  K_m2: [0.0, 20.0]               # V s/rad (must also be > 0)
  K_j1: [-400.0, 400.0]           # V/rad
  K_j2: [-20.0, 20.0]             # V s/rad

watchdog:
  command_timeout: 1.0            # s without operator command / reference -> hold
  damp_after: 2.0                 # s further -> damp (safe)
  sensor_timeout: 0.005           # s without a fresh sensor frame (robot HAL) -> safe
  safe_damping: 0.0               # V s/rad of motor-velocity damping in safe mode (0: 0 V)

realtime:
  priority: 80                    # SCHED_FIFO priority when allowed
  cpu: 1                          # CPU affinity of the loop thread (-1: none)
  io_cpu: 0                       # CPU affinity of the I/O thread (-1: none), not the loop's
  max_cpu_latency_us: -1          # paced runs: PM QoS CPU wake-up latency held while running
                                  # (/dev/cpu_dma_latency; 0: no deep idle, as cyclictest does; -1:
                                  # none). 0 on a dedicated robot PC; on a shared VM it costs
                                  # deadline misses (docs/performance.md)
  wakeup_spin_us: 90              # paced on the loop's clock: spin (instead of sleeping) the last
                                  # N us before each deadline, so the core is busy, not idle, when
                                  # it comes; costs up to N us of CPU per period (0: sleep to it;
                                  # under half the period: at most 99 at 5 kHz; docs/performance.md)
  pacing: frames                  # robot HAL: frames (each tick starts on the robot's sensor frame,
                                  # the command goes out at once) | clock (the loop's own 1 kHz)
  require: false                  # --require-rt: refuse to start without SCHED_FIFO/mlockall

robot_hal:                        # hal: robot, the LCM robot bridge (docs/robot_contract.md)
  lockstep: false                 # wait for each sensor frame and answer it once, no wall clock:
                                  # an outside simulator is the robot (--lockstep; coman sim-robot)
  lockstep_timeout: 10.0          # s without a frame in lockstep: the robot is gone (DRIVER_ROBOT_SILENT)
  calibration:                    # subtracted from the robot's raw readings, in the bridge only
                                  # (docs/bringup.md measures them); drive order LA LK LH RH RK RA
    link_offset: [0, 0, 0, 0, 0, 0]     # rad, link encoder reading at the true zero
    motor_offset: [0, 0, 0, 0, 0, 0]    # rad (link side), motor encoder reading at the true zero
    ft_bias_left: [0, 0, 0, 0, 0, 0]    # N N N Nm Nm Nm, left foot sensor with the foot unloaded
    ft_bias_right: [0, 0, 0, 0, 0, 0]   # the same, right foot

log:
  path: ""                        # LCM event log of what the daemon publishes and receives
                                  # ("" = none; --log FILE; docs/daemon.md)
  max_bytes: 2147483648           # bytes (2 GiB): logging stops there, control goes on
                                  # (--log-max-bytes); at least 65536

walk:                             # phase switching (paper Fig. 6) and eqs. (24)-(27)
  switch_on: auto                 # schedule: at the trajectory's t_d; forces: on the FT sensors
                                  # within a window; auto: forces on the contact plant and the
                                  # robot, schedule on the reduced plant (no contacts to sense)
  unload_fraction: 0.03           # DS -> SS when the lifting foot carries less than this x weight (lift-off)
  load_fraction: 0.06             # SS -> DS when the swing foot carries more (touchdown; hysteresis;
                                  # docs/daemon.md "Walking": 0.2 / 0.3 were weight-transfer levels the
                                  # plan itself reaches only after the window)
  early_window: 0.05              # s before t_d a force-driven switch may happen
  max_switch_delay: 0.05          # s after t_d (the bound t_s of eq. 26); later switches are forced
  alpha_cop: 0.5                  # alpha_CoP of eq. (27)
  bumpless_transfer: true         # the controller-output jump at a switch as a decaying
                                  # offset; false: the raw jump reaches the motors (the paper's
                                  # robot; --bumpless off)
  bumpless_time_constant: auto    # s, the offset's decay (optional); auto: 0.015 with FT
                                  # switching and the CoP layer (50 ms delayed touchdowns so that
                                  # 3/1/3 of A/B/C's 10 lift-offs were forced, docs/daemon.md),
                                  # else 0.05
  switch_instant: first           # first: the first tick of the window the schedule / FT sensors
                                  # and eq. (27) allow; least_jump: the first such tick whose raw
                                  # controller jump is within switch_jump_target (the window's end
                                  # still forces it; --switch-instant; docs/controllers.md)
  switch_jump_target: 1.2         # V, least_jump's bound: the top of the paper's 0.8-1.2 V band
  ds_law: auto                    # the double-support law's legs: paper (the lumped DS model,
                                  # eqs. 11-12: both drives of a joint toward the legs' mean),
                                  # per_leg (each leg toward its own reference), auto: per_leg with
                                  # the CoP layer (cop_feedback.ds_legs), paper without (--ds-law)
  ds_feedforward: paper           # the DS feed-forward's load split: paper (the DS model: half on
                                  # each leg throughout), whole_body (the load moves from the old
                                  # support foot to the new over the DS, so it meets the SS models'
                                  # at both switches; --ds-feedforward; docs/controllers.md)
  gain_blend: 0.0                 # s: the DS law's gains blended with the single supports' over
                                  # this long at each end of a double support, so the gain part of
                                  # the switch jump is zero (--gain-blend; docs/controllers.md); 0: off

cop_feedback:                     # CoP / ZMP feedback above the joint controllers (docs/daemon.md)
  enabled: auto                   # auto: on with free feet (contact plant, robot), off on the
                                  # reduced plant; on | off (--no-cop-feedback: the paper's
                                  # pure joint tracking)
  ds_legs: true                   # double support with the feet apart: each leg's reference and
                                  # measurement through its own drives (false: the lumped DS law)
  balance_cop_x: 0.0              # m, desired CoP in balance, ahead of the ankles (paper: 0)
  balance_ankle_admittance: 40.0  # rad/s of lean per m of CoP error, standing
  k_dcm: 2.0                      # 1/s, DCM error decay rate (Englsberger 2015)
  ankle_admittance: 4.0           # rad/s of lean per m of CoP error, walking
  ankle_leak_time: 1.0            # s, walking: the lean returns to the plan (0: never)
  max_lean: 0.12                  # rad, bound of the lean of the legs in contact
  hip_gain: 20.0                  # rad/s of trunk pitch per m of CoP beyond the polygon (hip strategy)
  hip_leak_time: 0.5              # s, the trunk returns upright
  max_trunk: 0.3                  # rad, bound of the trunk pitch offset
  min_margin: 0.01                # m, the CoP command never nearer the sole's edge (eq. 27 may ask more)
  # Standing, the hip strategy through angular momentum (cop_feedback.hpp part 4; 0: the law above)
  balance_hip_accel_gain: 1000.0  # rad/s^2 of trunk acceleration per m of CMP offset (m g / I_trunk)
  balance_hip_return_time: 0.3    # s, the trunk's critically damped return upright
  balance_max_trunk_accel: 200.0  # rad/s^2
  balance_hip_edge_excess: 0.02   # m of CMP offset wanted while the CoP sits on an edge (foot rolling)
  # Balance: one recovery step when the capture point leaves the polygon (docs/daemon.md)
  recovery_step: true             # step (LSS on the left foot, the right foot swings); false: in place
  step_trigger_margin: -0.02      # m, the capture point this far beyond the polygon's edge (< 0: before it;
                                  # the flat-foot estimate reads ~18 mm low once the foot rolls)
  step_time: 0.3                  # s, the swing
  step_min_length: 0.18           # m, ankle to ankle
  step_max_length: 0.2            # m
  step_height: 0.03               # m, the swing foot's lift (at a third of the swing)
  step_pin_time: 0.1              # s, and the measured CoP on that edge (within 5 mm) this long (0: off;
                                  # the 0.2 m/s shove pins the toe for at most 84 ms in place)
  step_max_rate: 5.0              # rad/s, the swing stretched so that no drive's reference is faster
                                  # (no-load speed at 24 V: K_VT V / D = 5.8 rad/s; 0: off)
  step_knee_lift: 0.6             # rad, > 0: the lift made by the swing knee bending this much more
                                  # at mid-swing (step_height unused; touchdown ~0.34 s after the
                                  # trigger instead of ~0.5 s); 0: step_height's lift in z
  step_stance_layer: false        # after the step: false, the landed stance on the joint references
                                  # alone; true, the CoP layer back on (its one lean for both legs
                                  # suits the feet together: 12 of 27 shoves of 50-70 N stood, 25 without)
  com_offset_time: 0.2            # s, walking: the plant's CoM offset from the model, from the CoP
                                  # standing before the first lift-off, then held (0: off)
  swing_foot_gain: 5.0            # 1/s, walking: the swing sole kept at its planned pose through the
                                  # swing leg's references (integral action; 0: off)
  max_swing_foot_offset: 0.1      # rad, its bound
  # Walking, double support: the foot-force difference control (Kajita et al. 2010; load_split.hpp):
  # f_right - f_left to the split of the planned ZMP between the ankles, through the legs'
  # vertical references (the right sole dz/2 down, the left dz/2 up), so that the foot that
  # lifts is unloaded by the switching window (docs/daemon.md "Walking")
  load_split_gain: 0.0012         # m/(N s) of dz rate per N of force-difference error (0: off)
  load_split_leak_time: 0.0       # s, dz returns to 0 (0: no leak)
  max_load_split_offset: 0.012    # m, bound of |dz| (0.02-0.03: walks fall)
