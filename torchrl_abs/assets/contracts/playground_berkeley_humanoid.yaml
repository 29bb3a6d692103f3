# MuJoCo Playground's Berkeley Humanoid joystick policy, as play_bh_joystick.py deploys it in C MuJoCo
# (google-deepmind/mujoco_playground, mujoco_playground/experimental/sim2sim/play_bh_joystick.py).
# Paths are relative to this file: copy it beside your scene and policy, or edit them.
contract: 1
name: playground-berkeley-humanoid
mjcf: scene_flat.xml
policy: bh_policy.onnx
output_name: continuous_actions
read: {format: mjcf_actuators, defaults_keyframe: home}
joint_defaults: {action_scale: 0.5}
actuation: position
physics_dt: 0.002
decimation: 10
first_call: mjcb_control
precision: float64
# upstream resets to keyframe 1, which the flat scene lacks: its one keyframe, home
keyframe: home
command: [0.5, 0.0, 0.0]
observation:
  - {term: base_lin_vel, source: "sensor:local_linvel"}
  - {term: base_ang_vel, source: "sensor:gyro"}
  - {term: projected_gravity, source: "site:imu"}
  - velocity_commands
  - joint_pos_rel
  - joint_vel_rel
  - last_action
  - gait_phase
gait: {style: playground, frequency: 1.5, offsets: [0.0, 3.141592653589793]}
