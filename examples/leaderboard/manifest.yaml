# The shipped robustness leaderboard: the project's own walkers, a Stable-Baselines3 walker, the
# three Unitree humanoids of unitree_rl_gym and the six deploy contracts of results/contract-cards,
# each under the same length attack at eps 0.05 (the robustness protocol's quick budget) and the
# same short diagnosis. docs/leaderboard.md says what each column means.
#
#   torchrl-abs leaderboard examples/leaderboard/manifest.yaml --out runs/board \
#       --asset-root unitree_rl_gym=~/unitree_rl_gym --asset-root playground_g1=~/g1 ... [--skip-missing]
#
# Third-party files are named under asset roots, never by absolute paths: give each root's folder with
# --asset-root NAME=DIR (or its environment variable); --skip-missing leaves out the entries whose
# root is not given. It takes hours on a CPU machine (about 20 minutes a humanoid card): run it on a
# machine that can, and rerun the same command to resume.
title: Robustness leaderboard of walking policies

asset_roots:
  unitree_rl_gym:
    env: UNITREE_RL_GYM
    get: git clone https://github.com/unitreerobotics/unitree_rl_gym
  unitree_rl_lab_g1:
    env: TORCHRL_ABS_UNITREE_RL_LAB_G1
    get: the files of torchrl_abs/assets/contracts/unitree_rl_lab_g1.yaml (docs/contracts.md)
  unitree_rl_mjlab_g1:
    env: TORCHRL_ABS_UNITREE_RL_MJLAB_G1
    get: the files of torchrl_abs/assets/contracts/unitree_rl_mjlab_g1.yaml (docs/contracts.md)
  playground_g1:
    env: TORCHRL_ABS_PLAYGROUND_G1
    get: the files of torchrl_abs/assets/contracts/playground_g1.yaml (docs/contracts.md)
  playground_go1:
    env: TORCHRL_ABS_PLAYGROUND_GO1
    get: the files of torchrl_abs/assets/contracts/playground_go1.yaml (docs/contracts.md)
  playground_t1:
    env: TORCHRL_ABS_PLAYGROUND_T1
    get: the files of torchrl_abs/assets/contracts/playground_t1.yaml (docs/contracts.md)
  playground_berkeley_humanoid:
    env: TORCHRL_ABS_PLAYGROUND_BERKELEY_HUMANOID
    get: the files of torchrl_abs/assets/contracts/playground_berkeley_humanoid.yaml (docs/contracts.md)

budget:
  quick: true            # the robustness protocol's quick preset for every measure
  attack: length
  eps: 0.05
  families: [mass, friction, latency]
  diagnosis_eps: [0.1, 0.3]
  latencies: [1, 3]
  # the diagnosis runs up to seven attacks an entry: each at a smaller budget than the card's
  diagnosis_pop_size: 6
  diagnosis_generations: 3
  diagnosis_episodes: 4
  diagnosis_repeats: 5

entries:
  # the project's own (torchrl-abs train / adapt; training/ holds their run folders)
  - name: Walker2d
    policy: walker2d
    robot: walker2d
    trained: here
    source: torchrl-abs (training/ppo-walker2d)
    license: MIT
  - name: Walker2d robust
    policy: walker2d-robust      # observes its body's length deltas: the board leaves out its diagnosis
    robot: walker2d
    trained: here
    source: torchrl-abs (robust training against the attack)
    license: MIT
  - name: Walker2d adaptive
    policy: walker2d-adaptive    # blind to its body: estimates it from its history
    robot: walker2d
    trained: here
    source: torchrl-abs (adapt from walker2d-robust)
    license: MIT
  # Stable-Baselines3's own PPO loop (benchmarks/sb3_walker2d.py), read without unpickling code
  - name: SB3 PPO Walker2d
    policy: sb3:../sb3-walker2d/model.zip?vecnormalize=../sb3-walker2d/vecnormalize.pkl
    robot: walker2d
    trained: elsewhere
    source: examples/sb3-walker2d (Stable-Baselines3 PPO, rl-baselines3-zoo hyperparameters)
    license: MIT
  # unitree_rl_gym's pretrained policies (legged_gym in Isaac Gym), on the MJCF of the same clone
  - name: Unitree H1
    policy: "torchscript:{asset_root}/deploy/pre_train/h1/motion.pt"
    robot: h1
    asset_root: "{unitree_rl_gym}"
    trained: elsewhere
    source: unitreerobotics/unitree_rl_gym@276801e46c5d433564f24658bac64f254b7d2d4b
    license: BSD-3-Clause
  - name: Unitree H1-2
    policy: "torchscript:{asset_root}/deploy/pre_train/h1_2/motion.pt"
    robot: h1-2
    asset_root: "{unitree_rl_gym}"
    trained: elsewhere
    source: unitreerobotics/unitree_rl_gym@276801e46c5d433564f24658bac64f254b7d2d4b
    license: BSD-3-Clause
  - name: Unitree G1 (12 dof)
    policy: "torchscript:{asset_root}/deploy/pre_train/g1/motion.pt"
    robot: g1
    asset_root: "{unitree_rl_gym}"
    missing_meshes: drop         # a snapshot without the torso mesh runs with the stand-in (docs/unitree.md)
    trained: elsewhere
    source: unitreerobotics/unitree_rl_gym@276801e46c5d433564f24658bac64f254b7d2d4b
    license: BSD-3-Clause
  # the six deploy contracts shipped with the package (docs/contracts.md), as results/contract-cards ran them
  - name: unitree_rl_lab G1
    contract: unitree-rl-lab-g1
    asset_root: "{unitree_rl_lab_g1}"
    trained: elsewhere
    source: unitreerobotics/unitree_rl_lab@e72a072c4db68b79a816b3b89bf3b6a0525d113e
    license: Apache-2.0
  - name: unitree_rl_mjlab G1
    contract: unitree-rl-mjlab-g1
    asset_root: "{unitree_rl_mjlab_g1}"
    trained: elsewhere
    source: unitreerobotics/unitree_rl_mjlab@5b7e39658e33ec63b9283688ef23b38434c9d5c5
    license: Apache-2.0
  - name: Playground G1
    contract: playground-g1
    asset_root: "{playground_g1}"
    trained: elsewhere
    source: google-deepmind/mujoco_playground@d5e6b47531328468da1eec33b8b304a00bb0873c
    license: Apache-2.0
  - name: Playground Go1
    contract: playground-go1
    asset_root: "{playground_go1}"
    trained: elsewhere
    source: google-deepmind/mujoco_playground@d5e6b47531328468da1eec33b8b304a00bb0873c
    license: Apache-2.0
  - name: Playground T1
    contract: playground-t1
    asset_root: "{playground_t1}"
    trained: elsewhere
    source: google-deepmind/mujoco_playground@d5e6b47531328468da1eec33b8b304a00bb0873c
    license: Apache-2.0
  - name: Playground Berkeley Humanoid
    contract: playground-berkeley-humanoid
    asset_root: "{playground_berkeley_humanoid}"
    trained: elsewhere
    source: google-deepmind/mujoco_playground@d5e6b47531328468da1eec33b8b304a00bb0873c
    license: Apache-2.0
