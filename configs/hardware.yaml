# deadbeat: the paper's robot on MuJoCo, sensed and driven as a robot is (issue 31): the controller
# reads encoders and an IMU at 1 kHz through an observer and a delay line, its motors saturate and
# lag, and the floor has rubber's grip (mujoco.friction 1.0 instead of 10). The swing (control.phase_a
# / phase_b, nominal.push_off) is the one `deadbeat design --objective push-rate` finds under the
# rigid plant's friction cone at 1.0 (configs/robust.yaml with simulation.friction: 1.0 and the
# stones below; --speed -1.1148 --budget-torque 933 --points 4096 --refine 6): the swing whose gait
# step falls least often under 16 N s pushes (once in 298 steps on the rigid plant). It replaced the
# margins' design under a cone of 0.9 (robust.yaml's own swing needs 1.06 and slips), which walked
# 2.5x fewer steps per fall under 16 N s here; measurements quoted below without a date were taken on
# that swing (docs/hardware.md). The map, the classifier and the decisions are fitted on MuJoCo's
# own steps under this hardware, so they learn where the foot slips. Everything else is
# robust-mujoco.yaml's. Angles in rad, rates in rad/s, lengths in m, masses in kg, times in s,
# torques in N m.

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
  simulator: mujoco         # fast (compiled, default) | reference (scipy, the ground truth) | mujoco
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
  swing_guard: true         # off the 1-D section, check the decision on the compiled model from the
                            #   state read; a step that would scuff (swing_too_short) is placed
                            #   further (not in the paper): on the swing before a foot placement below
                            #   0.36 scuffs after a forward push; docs/hardware-pushes.md, "The swing guard"
  sections: null            # decisions within the step (not in the paper): times after
                            #   mid-stance (s) at which the swing may be re-planned on that section's
                            #   own map (deadbeat fit fits them); the study's five stay once per step;
                            #   off: on MuJoCo here they saved no fall (docs/hardware-pushes.md, "Decisions
                            #   within phase A on MuJoCo")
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
  stone_foot_placement: [0.36, 0.42]
  seed: 0

robustness:                 # deadbeat robustness (not in the paper): walks under disturbances
  controllers: [deadbeat, partial, exact, linear, nominal, robust]
  push: [4.0, 8.0, 12.0, 16.0]      # N s, std of a horizontal impulse on the torso, once per step
  push_height: 0.5                  # m above the hip (the torso's COM)
  sensor: [0.05, 0.1, 0.2, 0.3]     # rad/s, std of the noise on the measured mid-stance speed
  mismatch: [0.05, 0.1, 0.2, 0.3]   # plant masses and COM offsets scaled by U(1 - m, 1 + m)
  mismatch_push: 4.0                # N s, the pushes a mismatched walk also meets
  walks: auto                       # per controller, disturbance and magnitude (auto: 20; 4 on MuJoCo)
  max_steps: auto                   # a walk that lasts this long is censored (auto: 100; 20 on MuJoCo)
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

mujoco:                     # MuJoCo's contact (docs/mujoco.md); the rest at its defaults
  friction: 1.0             # rubber soles on dry concrete or lab flooring: about 0.6-1.0; legged
                            #   robot simulators commonly use 1 (the default 10 stands in for the
                            #   rigid plants' pinned stance foot)
  push_pulse: 0.01          # s: a robustness push as a 10 ms force pulse, the rigid plants' impulse
                            #   as MuJoCo takes it (docs/robust-walking.md; 1 ms by default)

hardware:                   # sensors, clock and motors between MuJoCo and the controller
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
  push_cutoff: 0.0          # Hz: the observer's band on a tick past push_gate std of the encoder's
  push_gate: 6.0            #   noise (a push); off: on this floor it gave nothing, at 40 Hz it took
                            #   the map past 0.5 %; on friction 10 the sensors alone took `robust` from
                            #   250 to 335 steps per fall at 16 N s (docs/hardware-pushes.md, "On a floor with grip")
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
