# unitree_rl_mjlab's G1 (29 dof) velocity policy, exported from mjlab, on mjlab's G1 scene
# (position actuators with mjlab's gains and armature, the home keyframe).
# Paths are relative to the robot's folder; in a clone of unitree_rl_mjlab the policy and deploy.yaml are
#   deploy/robots/g1/config/policy/velocity/v0/exported/policy.onnx (+ policy.onnx.data) and .../params/deploy.yaml
contract: 1
name: unitree-rl-mjlab-g1
mjcf: g1_mjlab_scene.xml
policy: policy.onnx
read: {format: unitree_rl_mjlab, file: upstream_config/deploy.yaml}
actuation: position        # mjlab trains with MuJoCo position actuators: ctrl = target
keyframe: home
command: [0.5, 0.0, 0.0]
