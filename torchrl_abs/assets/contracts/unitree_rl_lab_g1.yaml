# unitree_rl_lab's G1 (29 dof) velocity policy, exported from Isaac Lab, on unitree_mujoco's G1.
# Paths are relative to the robot's folder; in clones of the upstream repositories they are
#   unitree_rl_lab: deploy/robots/g1/config/policy/velocity/v0/exported/policy.onnx and .../params/deploy.yaml
#   unitree_mujoco: unitree_robots/g1/scene_29dof.xml
contract: 1
name: unitree-rl-lab-g1
mjcf: scene_29dof.xml
policy: policy.onnx
# joints, gains, defaults, action scale/offset and the 480-entry observation (6 terms x 5 steps)
read: {format: unitree_rl_lab, file: upstream_config/deploy.yaml}
actuation: torque_pd       # unitree_mujoco's motors take the SDK's kp (q* - q) - kd dq
physics_dt: 0.002          # unitree_mujoco's simulator keeps the MJCF's default step
decimation: 10             # deploy.yaml's step_dt 0.02
start: default             # the MJCF's base pose, the joints at default_joint_pos
command: [0.5, 0.0, 0.0]
