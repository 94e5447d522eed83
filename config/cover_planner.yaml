# Example parameters for the three nodes (SI units: rad, s, V, N m).
# ros2 run cover_planner planner --ros-args --params-file config/cover_planner.yaml
planner:
  ros__parameters:
    joint_name: cover_joint
    open_position: 2.0943951023931953   # 120 deg
    closed_position: 0.0
    min_position: -0.05                 # the travel: rest positions and plans stay within
    max_position: 2.144395102393195     # 120 deg + 0.05 rad
    duration: 0.2
    method: optimal                     # optimal | search | paper_b
    b: 0.302
    max_velocity: 0.0                   # 0 = no limit
    max_acceleration: 0.0
    max_jerk: 0.0
    max_voltage: 0.0
    max_torque: 0.0
    motor_gain: 1.70                    # K1 (rad/(V s)) and Tm (s) of the motor the
    motor_time_constant: 0.0184         # voltage and torque limits hold for
    min_time: false                     # true: shortest move within Table I torque and 24 V
    sample_period: 0.0                  # 0 = points at the phase boundaries only
    mode_frequency: 0.0                 # Hz; 0 = rigid. Example mode (not the paper's): 30.0
    mode_damping: 0.02
    mode_lever: 0.3                     # m
    max_residual_vibration: 5.0e-6      # m, over the band below
    frequency_tolerance: 0.1            # band (1 -+ 0.1) mode_frequency
    goal_tolerance: 0.001
    rest_velocity: 0.05
    state_timeout: 0.5

controller:
  ros__parameters:
    joint_name: cover_joint
    rate_hz: 1000.0
    kp: 324.6753246753247               # V/rad     poles of 92.4/(s(s+54.4)) + PID at -100 (triple)
    ki: 10822.510822510822              # V/(rad s)
    kd: 2.658008658008658               # V s/rad
    max_voltage: 24.0
    feedforward: true
    derivative: velocity                # velocity | difference (eq. 29 as printed)
    motor_gain: 1.70
    motor_time_constant: 0.0184
    motor_learning: true                # fit K1 and Tm while moving (doc/robustness.md)
    motor_learning_bound: 0.3
    motor_learning_precision: 0.002
    motor_learning_takeover: 0.05
    predict_feedback: true
    feedback_timeout: 0.03
    path_tolerance: 0.1
    goal_tolerance: 0.00017
    goal_time: 0.5
    start_tolerance: 0.02
    min_position: -0.05                 # the travel: trajectories that leave it are refused
    max_position: 2.144395102393195
    thread_priority: 50                 # SCHED_FIFO of the 1 kHz loop; 0 = ordinary
    command_lead: 0.003                 # s: each period's voltage applies at grid + this
    fitted_command_lead: 0.008          # s: the lead once motor_learning confirmed the motor
    idle_rate_hz: 20.0                  # at rest; 0 = full rate always

sim:
  ros__parameters:
    joint_name: cover_joint
    motor_gain: 1.70
    motor_time_constant: 0.0184
    inertia: 0.0035442
    damping: 0.00007403
    load_gain: 0.0
    load_torque: 0.0
    initial_position: 0.0
    rate_hz: 1000.0
    max_voltage: 24.0
    command_timeout: 0.1
    max_command_lead: 0.5               # s: commands stamped farther ahead are dropped
    idle_rate_hz: 20.0                  # at rest; 0 = rate_hz always
    position_noise: 0.0
    noise_seed: 1
    time_mode: realtime                 # realtime | simulated
    step_timeout: 0.05
    thread_priority: 50                 # SCHED_FIFO of the realtime loop; 0 = ordinary
    mode_frequency: 0.0                 # Hz; 0 = rigid cover. Example mode: 30.0
    mode_damping: 0.02
    mode_lever: 0.3                     # m
