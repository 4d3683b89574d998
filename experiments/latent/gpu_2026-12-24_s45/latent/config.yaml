task: latent-style-go1
device: cuda
seed: 0
resume: /tmp/latent_style_logs.cUAB/resume_from.pt
log_root: /tmp/latent_style_logs.cUAB
run_name: gpu
distributed: false
time_limit_s: 180.0
eval_steps: 0
checkpoint: null
policy: checkpoint
steps: 500
video: null
record: null
record_encoding: json
env:
  num_envs: 4096
  robot:
    name: go1
    model_package: envpool_assets_mujoco_large
    model_file: mujoco/playground/assets/mujoco_menagerie/unitree_go1/go1.xml
    license_file: mujoco/playground/assets/mujoco_menagerie/unitree_go1/LICENSE
    joint_names:
    - FR_hip_joint
    - FR_thigh_joint
    - FR_calf_joint
    - FL_hip_joint
    - FL_thigh_joint
    - FL_calf_joint
    - RR_hip_joint
    - RR_thigh_joint
    - RR_calf_joint
    - RL_hip_joint
    - RL_thigh_joint
    - RL_calf_joint
    base_body: trunk
    imu_site: imu
    foot_bodies:
    - FR_calf
    - FL_calf
    - RR_calf
    - RL_calf
    allowed_contact_bodies:
    - FR_calf
    - FL_calf
    - RR_calf
    - RL_calf
    init_base_height: 0.288
    default_joint_pos:
      .*_hip_joint: 0.0
      .*_thigh_joint: 0.9
      .*_calf_joint: -1.8
    kp:
      .*: 25.0
    kd:
      .*: 0.6
    torque_limit:
      .*_calf_joint: 35.55
      .*: 23.7
    velocity_limit:
      .*_calf_joint: 20.06
      .*: 30.1
    action_scale: 0.25
    nconmax: 56
    njmax: 208
    spec_edit: null
    sources:
      model: MuJoCo Menagerie unitree_go1/go1.xml (envpool-assets-mujoco-large 0.4.0),
        BSD-3-Clause
      physics: unchanged from the file (no spec_edit)
      default_joint_pos: 'Menagerie go1.xml keyframe ''home'': (0, 0.9, -1.8) rad'
      init_base_height: 'forward kinematics of the default pose: foot spheres touch
        z=0 at trunk height 0.28781 m'
      kp/kd: "legged_gym A1 / walk-these-ways Go1 PD (20, 0.5), upper end 25 N\xB7\
        m/rad, 0.6 N\xB7m\xB7s/rad"
      torque_limit: "go1.xml actuator forcerange: 23.7 N\xB7m (abduction, thigh),\
        \ 35.55 N\xB7m (calf)"
      velocity_limit: 'Unitree go1 URDF (unitree_ros go1_description): 30.1 rad/s
        hip/thigh; calf 30.1/1.5 = 20.06 rad/s (mjlab go1_constants)'
      nconmax/njmax: 2x the peak contacts/rows measured standing, collapsing and falling
        (table in assets/go1.py)
    calibration: null
  scene:
    timestep: 0.004
    solver_iterations: null
    solver_ls_iterations: null
    fixed_base: false
    base_pos: null
    base_quat:
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    imu_sensors: false
    render_size:
    - 640
    - 480
  terrain:
    type: plane
    friction: 1.0
    size: 0.0
  actuator:
    type: dc_motor
    max_delay_steps: 0
    delay_steps:
    - 0
    - 0
    motor_strength:
    - 1.0
    - 1.0
    no_load_speed_scale: 1.5
  decimation: 5
  episode_length_s: 5.0
  actions:
    scale: null
    clip: 100.0
  commands:
    lin_vel_x:
    - -0.6
    - 1.0
    lin_vel_y:
    - -0.4
    - 0.4
    ang_vel_z:
    - -1.0
    - 1.0
    resampling_time_s:
    - 4.0
    - 6.0
    standing_fraction: 0.0
    style_file: /work/main/experiments/latent/style_go1.pt
    planning_interval_s: 0.48
    planner_k: 8
    planner_temperature: 1.0
    planner_fraction: 0.25
    planner_batch: 0.1
    library_hold_s:
    - 2.0
    - 4.0
    gait_weights:
      pace: 1.5
      trot: 0.5
    motion_weights: {}
    forced_style: ''
    start_from_data: 0.5
    start_with_history: true
    start_data: /work/main/experiments/latent/data/train
    motion_prior:
      enabled: false
      frames: 2
      hidden:
      - 512
      - 256
      learning_rate: 0.0001
      updates_per_iteration: 8
      batch_size: 4096
      gradient_penalty: 5.0
      buffer_steps: 24
    prior_data: /work/main/experiments/latent/data/train
  command_class: tasks.latent_style.command:LatentStyleCommand
  observations:
    policy:
      terms:
        base_lin_vel:
          func: legged_lab.mdp.observations:base_lin_vel
          params: {}
          scale: 2.0
          clip: null
          noise: 0.1
          name: null
        base_ang_vel:
          func: legged_lab.mdp.observations:base_ang_vel
          params: {}
          scale: 0.25
          clip: null
          noise: 0.2
          name: null
        projected_gravity:
          func: legged_lab.mdp.observations:projected_gravity
          params: {}
          scale: 1.0
          clip: null
          noise: 0.05
          name: null
        velocity_command:
          func: legged_lab.mdp.observations:velocity_command
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        joint_pos_rel:
          func: legged_lab.mdp.observations:joint_pos_rel
          params: {}
          scale: 1.0
          clip: null
          noise: 0.01
          name: null
        joint_vel:
          func: legged_lab.mdp.observations:joint_vel
          params: {}
          scale: 0.05
          clip: null
          noise: 1.5
          name: null
        last_action:
          func: legged_lab.mdp.observations:last_action
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        style_code:
          func: tasks.latent_style.mdp:style_code
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
      noise: true
    critic:
      terms:
        base_lin_vel:
          func: legged_lab.mdp.observations:base_lin_vel
          params: {}
          scale: 2.0
          clip: null
          noise: 0.1
          name: null
        base_ang_vel:
          func: legged_lab.mdp.observations:base_ang_vel
          params: {}
          scale: 0.25
          clip: null
          noise: 0.2
          name: null
        projected_gravity:
          func: legged_lab.mdp.observations:projected_gravity
          params: {}
          scale: 1.0
          clip: null
          noise: 0.05
          name: null
        velocity_command:
          func: legged_lab.mdp.observations:velocity_command
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        joint_pos_rel:
          func: legged_lab.mdp.observations:joint_pos_rel
          params: {}
          scale: 1.0
          clip: null
          noise: 0.01
          name: null
        joint_vel:
          func: legged_lab.mdp.observations:joint_vel
          params: {}
          scale: 0.05
          clip: null
          noise: 1.5
          name: null
        last_action:
          func: legged_lab.mdp.observations:last_action
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        style_code:
          func: tasks.latent_style.mdp:style_code
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        base_height:
          func: legged_lab.mdp.observations:base_height
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        feet_contact:
          func: legged_lab.mdp.observations:feet_contact
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        own_style:
          func: tasks.latent_style.mdp:own_style_probs
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
        style_window_filled:
          func: tasks.latent_style.mdp:style_window_filled
          params: {}
          scale: 1.0
          clip: null
          noise: 0.0
          name: null
      noise: false
  rewards:
    style:
      func: tasks.latent_style.mdp:style_cluster_agreement
      weight: 4.0
      params:
        stepping_gate: true
        motion_scale: 2.0
    track_lin_vel_xy:
      func: legged_lab.mdp.rewards:track_lin_vel_xy_exp
      weight: 1.5
      params:
        std: 0.5
    track_ang_vel_z:
      func: legged_lab.mdp.rewards:track_ang_vel_z_exp
      weight: 0.75
      params:
        std: 0.5
    joint_torques:
      func: legged_lab.mdp.rewards:joint_torques_l2
      weight: -0.0002
      params: {}
    joint_acc:
      func: legged_lab.mdp.rewards:joint_acc_l2
      weight: -2.5e-07
      params: {}
    action_rate:
      func: legged_lab.mdp.rewards:action_rate_l2
      weight: -0.01
      params: {}
    joint_pos_limits:
      func: legged_lab.mdp.rewards:joint_pos_limits
      weight: -10.0
      params: {}
    undesired_contacts:
      func: legged_lab.mdp.rewards:undesired_contacts
      weight: -1.0
      params: {}
  terminations:
    time_out:
      func: legged_lab.mdp.terminations:time_out
      params: {}
      time_out: true
    illegal_contact:
      func: legged_lab.mdp.terminations:illegal_contact
      params: {}
      time_out: false
    bad_orientation:
      func: legged_lab.mdp.terminations:bad_orientation
      params:
        limit_angle: 1.0
      time_out: false
  events:
    ground_friction:
      func: legged_lab.mdp.events:randomize_ground_friction
      mode: startup
      params:
        friction_range:
        - 0.5
        - 1.25
      interval_s:
      - 10.0
      - 15.0
    base_mass:
      func: legged_lab.mdp.events:randomize_base_mass
      mode: startup
      params:
        added_mass_range:
        - -0.5
        - 1.5
        com_range: 0.02
      interval_s:
      - 10.0
      - 15.0
    reset_base:
      func: legged_lab.mdp.events:reset_base
      mode: reset
      params:
        yaw_range: 3.14159
        lin_vel_range: 0.5
        ang_vel_range: 0.5
      interval_s:
      - 10.0
      - 15.0
    reset_joints:
      func: legged_lab.mdp.events:reset_joints
      mode: reset
      params:
        position_scale:
        - 0.8
        - 1.2
      interval_s:
      - 10.0
      - 15.0
    push:
      func: legged_lab.mdp.events:push_base
      mode: interval
      params:
        velocity_range:
        - -0.5
        - 0.5
      interval_s:
      - 10.0
      - 15.0
    reset_to_data:
      func: tasks.latent_style.start_states:reset_to_style_data
      mode: reset
      params: {}
      interval_s:
      - 10.0
      - 15.0
  randomized_fields:
  - geom_friction
  - body_mass
  - body_ipos
  contact_threshold: 0.0
  capture_graph: true
  capture_step: true
  capture_mode: whole
  compile_step: true
agent:
  max_iterations: 1500
  num_steps_per_env: 24
  save_interval: 50
  experiment_name: latent-style-go1
  actor_hidden_dims:
  - 512
  - 256
  - 128
  critic_hidden_dims:
  - 512
  - 256
  - 128
  activation: elu
  init_noise_std: 1.0
  max_noise_std: 1.0
  min_noise_std: 0.6
  obs_normalization: true
  algorithm:
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.2
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.005
    learning_rate: 0.001
    max_grad_norm: 1.0
    schedule: adaptive
    desired_kl: 0.01
    use_clipped_value_loss: true
  logger: tensorboard
