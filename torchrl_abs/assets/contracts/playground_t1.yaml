# MuJoCo Playground's Booster T1 joystick policy, as play_t1_joystick.py deploys it in C MuJoCo
# (google-deepmind/mujoco_playground, mujoco_playground/experimental/sim2sim/play_t1_joystick.py).
# Paths are relative to this file: copy it beside your scene and policy, or edit them.
contract: 1
name: playground-t1
mjcf: scene_flat.xml
policy: t1_policy.onnx
output_name: continuous_actions
read: {format: mjcf_actuators, defaults_keyframe: home}
joint_defaults: {action_scale: 1.0}
actuation: position
physics_dt: 0.002
decimation: 10
first_call: mjcb_control
precision: float64
keyframe: home
command: [0.5, 0.0, 0.0]
observation:
  - {term: base_lin_vel, source: "sensor:local_linvel"}
  - {term: base_ang_vel, source: "sensor:gyro"}
  - {term: projected_gravity, source: "site:imu"}
  - velocity_commands
  - {term: joint_pos_rel, mask: [AAHead_yaw, Head_pitch]}   # joint_angles[:2] *= 0.0
  # upstream's joint_velocities[:2] *= 0.0 also zeroes the head's velocities in data.qvel (a view);
  # the contract masks the observation only (see docs/contracts.md: the T1's head)
  - {term: joint_vel_rel, mask: [AAHead_yaw, Head_pitch]}
  - last_action
  - gait_phase
# below a command norm of 0.01 every foot's phase reads pi
gait: {style: playground, frequency: 1.5, offsets: [0.0, 3.141592653589793], stand_below: 0.01}
