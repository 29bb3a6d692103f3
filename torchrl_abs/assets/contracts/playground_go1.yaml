# MuJoCo Playground's Go1 joystick policy, as play_go1_joystick.py deploys it in C MuJoCo
# (google-deepmind/mujoco_playground, mujoco_playground/experimental/sim2sim/play_go1_joystick.py).
# Paths are relative to this file: copy it beside your scene and policy, or edit them.
contract: 1
name: playground-go1
mjcf: scene_flat.xml
policy: go1_policy.onnx
output_name: continuous_actions
read: {format: mjcf_actuators, defaults_keyframe: home}
joint_defaults: {action_scale: 0.5}
actuation: position
physics_dt: 0.004
decimation: 5
first_call: mjcb_control
precision: float64
keyframe: home                 # mj_resetDataKeyframe(model, data, 0)
command: [0.5, 0.0, 0.0]
observation:                   # no gait phase; the command comes last
  - {term: base_lin_vel, source: "sensor:local_linvel"}
  - {term: base_ang_vel, source: "sensor:gyro"}
  - {term: projected_gravity, source: "site:imu"}
  - joint_pos_rel
  - joint_vel_rel
  - last_action
  - velocity_commands
