"""Deploy contracts shipped with the package (:func:`torchrl_abs.robots.contract.shipped_contract`):
one per MuJoCo Playground robot (whose constants live in a script, not a file) and the two Unitree
G1 exports of unitree_rl_lab and unitree_rl_mjlab; their paths are relative to the robot's folder."""
