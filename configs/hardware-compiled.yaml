# deadbeat: configs/hardware.yaml's robot, swing (since 2026-12-25 the push-rate design; the numbers
# below were measured on the one before it), hardware and fit on the compiled rigid plant instead
# of MuJoCo (issue 31): all of eq. 2 integrated at a fixed timestep (mujoco.timestep, 0.25 ms) under
# the torques the motors hold (sim/fast/hwloop.py), on a friction cone of 1.0 in place of MuJoCo's
# floor of the same friction: where the ground force leaves the cone the stance foot slides, and a
# slide past 5 mm within a phase is `slip`, MuJoCo's rule (simulation.max_slip; with the cone alone
# one instant off it was `slip`, and robust fell every 36 steps under 8 N s where here it walks
# 4,687 per fall, on the same seed). A push is the rigid plants' impulse. Everything else, and each
# value's source, is configs/hardware.yaml's (docs/hardware.md, "On the compiled computed-torque
# plant"), but for the swing guard, which stays off: here `robust` decides a state off the 1-D
# section by root finding on the compiled model itself (robustness.robust_outside_fit), and the
# study ran without it.

model:                      # section 2, Figure 1b
  g: 9.81
  torso: {mass: 50.0, com: 0.5, inertia: 10.0, length: 1.0}
  thigh: {mass: 7.0, com: 0.25, inertia: 5.0, length: 0.5}
  calf: {mass: 5.0, com: 0.25, inertia: 2.0, length: 0.5}

control:                    # sections 3.2 and 4.1
  kp: 100.0
  kd: null                  # null: 2 sqrt(kp), critical damping
  tracking: computed-torque # ideal (the paper's eq. 8 model) | computed-torque (literal full model)
  reference_start: matched  # matched: quintics start at the phase-start rates | rest (model notes)
  torque_limit: null        # N m per joint, computed torques saturate (computed-torque + reference sim)
  phase_a:                  # mid-stance -> foot-strike; the swing-thigh target is the foot placement
    duration: 0.2152
    torso: 0.0372
    stance_knee: -0.1368
    swing_knee: 0.0698
  phase_b:                  # foot-strike -> mid-stance
    duration: 0.3000
    torso: 0.0519
    swing_thigh: 0.3355
    stance_knee: -0.0949
    swing_knee: -0.8273

nominal:                    # section 4.1
  foot_placement: 0.375     # alpha_0 (rad)
  push_off: 0.243386        # I_0 as a fraction of M sqrt(g L): -1.1148 rad/s periodic on the rigid plant
  mid_stance_speed: -1.1148 # the gait search's start

simulation:                 # one step (section 2.3) and failure detection (section 4.2)
  simulator: fast           # fast (compiled, default) | reference (scipy, the ground truth) | mujoco
  friction: 1.0             # the rigid plant's friction cone (rubber on dry concrete: 0.6-1.0)
  max_slip: 0.005           # m: the stance foot slides on the cone; a slide past this in a phase is
                            #   slip (mujoco.max_slip's 5 mm, the same rule)
  method: DOP853            # the fast simulator integrates with DOP853 only; others need reference
  rtol: 1.0e-10             # both simulators
  atol: 1.0e-10
  max_step: 0.002           # s; caps the step so swing-foot dips of a few ms are seen
  max_phase_time: 2.0       # s; a phase longer than this is a time-out failure
  min_swing_time: 0.2       # s; foot-strike earlier than this is "swing too short"

gait:                       # eq. 16 and the Poincare Jacobian
  speed_bracket: [-1.5, -0.7]
  push_off_bracket: [0.0, 1.0]
  jacobian_step: 0.01      # rad/s: above the sensors' quantisation (at 1e-5 the difference quotient is
                            #   0.31, at 1e-4 0.52, at 1e-2 0.73: quantised readings make the map
                            #   steppy at small scales)
  xtol: 1.0e-12
  animation_steps: 4

sample:                     # section 4.2
  design: sobol             # grid | random | lhs | sobol | points | adaptive
  speed: [-1.5, -0.7]
  foot_placement: [0.25, 0.5]  # narrower than robust.yaml's [0.2, 0.6] and [0, 1]: on this floor the
  push_off: [0.05, 0.65]    #   rest of that box slips or lifts (559 of its 4,096 steps were valid)
  grid_step: [0.1, 0.05, 0.1]   # 9 x 9 x 11 = 891 points
  n: 4096                   # for random, lhs, sobol
  seed: 0
  chunk_size: 32
  budget: 200               # adaptive: total simulations, seed included
  seed_points: 16           # adaptive: Sobol seed
  batch_size: 16            # adaptive: rows per batch (keeps --jobs workers busy)
  refit_every: 2            # adaptive: GP hyperparameters re-optimised every N batches
  candidates: 2048          # adaptive: random candidates per batch
  boundary_fraction: 0.25   # adaptive: share of a batch on the classifier's boundary
  valid_region: margins     # adaptive: margins (each step's ground forces, swing time) | svm (pass/fail)

fit:                        # sections 3.4 and 4.2, eq. 11
  test_fraction: 0.25
  seed: 0
  kernel: matern52          # rbf | matern52 (matern52 chosen by measurement, see README)
  gp_target: energy         # energy: GP on y^2 - F_affine^2 | speed: GP on y - F_affine (the paper)
  restarts: 3               # the GP on ~2,400 valid steps (10 restarts: the same scenario errors)
  classifier: svm           # svm: valid-region classifier on all samples (valid and failed) | none

controller:                 # sections 3.5-3.6, eqs. 12-15
  kind: fit                 # fit (data-driven) | exact (root finding on the simulator; slow baseline)
  refinement: fixed-gain    # fixed-gain (the paper's) | secant | none
  one_sided_rule: predicted # predicted: |F(s, a0, I0)| > |ref| means too fast | measured: |s| > |ref| (as printed)
  gain: 0.5                 # lambda
  tolerance: 0.001          # epsilon (rad/s)
  max_iterations: 50
  valid_probability: [0.9, 0.5]  # margins on the classifier's P(valid): the answer must pass 0.9, or
                                 # 0.5 where 0.9 cannot reach the target; [0]: classifier off
  adapt: false              # learn from the robot's own steps: an online GP correction of the fit
  adapt_window: 30          #   over the last N steps (bounded memory and time per update),
  adapt_sigma: 0.05         #   prior std of the correction (rad/s)
  adapt_noise: 1.0e-4       #   and its observation noise (rad/s)
  filter: none              # none | kalman: decide on a Kalman estimate of the speed (not in the paper)
  sensor_noise: 0.1         #   the measurement's std (rad/s)
  process_noise: 0.1        #   the model's std beyond the GP's own variance (rad/s)
  choose: one-sided         # one-sided (eqs. 12-13) | max-margin: of the controls that reach the
                            #   target, those with the largest failure margins (not in the paper)
  two_step: false           # where one step cannot reach the reference, two (not in the paper)
  sections: null            # decisions within the step (not in the paper): times after
                            #   mid-stance (s) at which the swing may be re-planned on that section's
                            #   own map (deadbeat fit fits them); the study's five stay once per step
  filter_gate: null         # a validation gate (e.g. 3 std: a measurement beyond it is a push, trusted
                            #   alone) measured no better at 16 N s and worse at sensor noise 0.3
  outside_fit: extrapolate  # (robust decides by root finding on the model outside the fit's speeds:
                            #   robustness.robust_outside_fit)
  rescue:                   # after the foot-strike (not in the paper): at these times (s after the
                            #   strike) the rest of phase B may turn into a recovery from a backward
                            #   push, on each section's maps (deadbeat fit fits them)
    sections: null          # off: on this floor it cost steps (docs/hardware-pushes.md)
    torso: 0.248            # the recovery posture: leaning forward, the swing thigh far ahead,
    swing_thigh: 0.818      #   the stance knee bent, the swing calf folded (searched by
    stance_knee: -0.6       #   bench/rescue_design.py for the largest backward push survived
    swing_knee: -1.333      #   after the strike, the next step walking on, within 933 N m)
    duration: 0.289
    back: 0.0
    samples: 1000

# plant:                    # the simulated robot, when it differs from model: (not in the paper);
#   torso: {com: 0.6}       # the keys of model:, any subset, the rest taken from model:

scenarios:                  # sections 4.3-4.5
  reference_speed: -1.09
  perturbation_speeds: [-0.9, -1.3]
  perturbation_steps: 10
  tracking_steps: 25
  tracking_amplitude: 0.08
  tracking_period: 10.0
  stones: 25
  stone_foot_placement: [0.36, 0.40]  # (0.42 at most on MuJoCo; at 0.41 the rigid cone of 1.0 slips)
  seed: 0

robustness:                 # deadbeat robustness (not in the paper): walks under disturbances
  controllers: [deadbeat, partial, exact, linear, nominal, robust]
  push: [4.0, 8.0, 12.0, 16.0]      # N s, std of a horizontal impulse on the torso, once per step
  push_height: 0.5                  # m above the hip (the torso's COM)
  sensor: [0.05, 0.1, 0.2, 0.3]     # rad/s, std of the noise on the measured mid-stance speed
  mismatch: [0.05, 0.1, 0.2, 0.3]   # plant masses and COM offsets scaled by U(1 - m, 1 + m)
  mismatch_push: 4.0                # N s, the pushes a mismatched walk also meets
  walks: auto                       # per controller, disturbance and magnitude (auto: 20; 4 on MuJoCo or under hardware:)
  max_steps: auto                   # a walk that lasts this long is censored (auto: 100; 20 on MuJoCo or under hardware:)
  partial_gain: 0.5                 # partial asks for s* + k (s - s*)
  robust_filter: kalman             # robust: deadbeat with controller.sections and these parts
  robust_choose: max-margin         #   switched on; its filter's noises are controller.sensor_noise and process_noise.
                                    #   max-margin (the controls of the deadbeat family farthest inside the
                                    #   classifier's valid region): on this friction-1 floor the one-sided choice
                                    #   slows a fast step by foot placement alone, to the edge where the foot
                                    #   slides (8 N s: 92 steps per fall one-sided, 145 max-margin; docs/hardware-pushes.md)
  robust_two_step: true
  markov_speed: [-2.4, -0.3]        # rad/s, the Markov chain's range (outside it: a fall)
  markov_bins: 84
  markov_samples: 6                 # per bin, then markov_budget more where the walker lives
  markov_budget: 1500
  basin_speed: [-2.5, -0.3]         # rad/s, start speeds of the recovery basins
  basin_points: 45
  basin_steps: 5                    # the N of the N-step basin
  seed: 0

hardware:                   # sensors, clock and motors between the plant and the controller
  control_rate: 1000.0      # Hz: ATRIAS (Hubicki et al., IEEE RAM 2018); Cassie's loop is 2 kHz
  latency: 0.001            # s from measurement to torque: one period of the 1 kHz loop (assumed;
                            #   sim-to-real studies randomise 10-50 ms for low-rate policies,
                            #   Haarnoja et al., arXiv 2304.13653)
  encoder_resolution: 5.0e-5  # rad at the joint: 8,192 counts per motor turn before a 16-25:1
                            #   gear (Cassie's MuJoCo model, cassie-mujoco-sim; dairlib cassie_encoder.h)
  encoder_noise: 2.0e-4     # rad: Cassie's joint-encoder noise (same sources)
  rate_cutoff: 10.0         # Hz: the joints' observer bandwidth, chosen by measurement: RMS error of
                            #   the estimated mid-stance speed over 12 steps 0.0040 / 0.0021 / 0.0040
                            #   / 0.022 / 0.088 rad/s at 5 / 10 / 20 / 50 / 100 Hz (docs/hardware.md)
  imu_noise: 1.0e-3         # rad, torso pitch from the IMU's attitude estimate (assumed: no public
                            #   value for Cassie's; a 0.06 degree white noise)
  gyro_noise: 5.0e-4        # rad/s: Cassie's gyro (same sources as the encoders)
  gyro_bias_drift: 1.0e-4   # rad/s per sqrt(s), the gyro bias's random walk (assumed; a MEMS gyro)
  pitch_filter: 1.0         # Hz: the torso's pitch from a complementary filter (the gyro integrated,
                            #   the IMU's pitch below 1 Hz; Mahony et al. 2008), as attitude
                            #   estimators do; the scenarios' map error RMS 0.31-0.34 % with the
                            #   pitch as read, 0.22-0.25 % at 1 Hz (0.5 and 2 Hz alike; docs/hardware.md)
  torque_limit: [933.0, 933.0]  # N m at each hip and knee: 1.2x the paper gait's peak joint torque
                            #   (778 N m; the scale of a large research biped, not of 32 kg Cassie)
  motor_time_constant: 0.001  # s, first-order torque lag of a current-controlled motor (assumed)
  seed: 31
  predict: true             # the controller's side: its estimate carried over the 2 ms of latency and
                            #   motor lag (a Smith predictor); off, robust fell every 667 steps at
                            #   8 N s here instead of 4,692 (docs/hardware-pushes.md)
