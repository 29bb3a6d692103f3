# MuJoCo Playground's G1 joystick policy, as play_g1_joystick.py deploys it in C MuJoCo
# (google-deepmind/mujoco_playground, mujoco_playground/experimental/sim2sim/play_g1_joystick.py).
# Paths are relative to this file: copy it beside your scene and policy, or edit them.
contract: 1
name: playground-g1
mjcf: scene_flat.xml
policy: g1_policy.onnx
output_name: continuous_actions
# ctrl[:] = action * 0.5 + the "knees_bent" keyframe's joint angles, for the actuators in their order
read: {format: mjcf_actuators, defaults_keyframe: knees_bent}
joint_defaults: {action_scale: 0.5}
actuation: position            # the MJCF's position actuators
physics_dt: 0.002              # sim_dt
decimation: 10                 # ctrl_dt 0.02 / sim_dt
first_call: mjcb_control       # the policy runs in mjcb_control on every 10th call
precision: float64             # defaults read from the MJCF keyframe
keyframe: knees_bent           # mj_resetDataKeyframe(model, data, 1)
command: [0.5, 0.0, 0.0]
observation:
  - {term: base_lin_vel, source: "sensor:local_linvel_pelvis"}
  - {term: base_ang_vel, source: "sensor:gyro_pelvis"}
  - {term: projected_gravity, source: "site:imu_in_pelvis"}
  - velocity_commands
  - joint_pos_rel
  - joint_vel_rel
  - last_action
  - gait_phase
gait: {style: playground, frequency: 1.5, offsets: [0.0, 3.141592653589793]}
