"""The committed run folders that today's code must reproduce (results/reproduced.json): each is
rerun from its own config.json and compared with its result.json. The fast one is the
reproducibility run (tests/test_attack_library.py); the others take minutes and are ``slow``.

An entry is its tier (``"fast"``, ``"slow"``) or ``{"tier": ..., "cpu_capability": ...}``: the
vector kernels torch dispatched on the machine that made the folder (its ``float_env``, recorded by
runs since #46). Their last bits differ from another machine's kernels, and 1000-step episodes turn a
last bit into another trajectory, so a folder is rerun where torch dispatches the same kernels and
skipped, saying so, elsewhere."""

from __future__ import annotations

import json
import os
import re
import subprocess

import pytest

from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.robots.unitree import UNITREE_ROBOTS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "results")


def _entries() -> dict[str, dict]:
    path = os.path.join(RESULTS, "reproduced.json")
    if not os.path.isfile(path):
        return {}
    with open(path) as f:
        listed = json.load(f)
    return {rel: entry if isinstance(entry, dict) else {"tier": entry} for rel, entry in listed.items()}


def _listed(tier: str) -> list[str]:
    return [rel for rel, entry in _entries().items() if entry["tier"] == tier]


def _made_with(rel: str) -> str | None:
    """The CPU kernels the folder was made with: its entry's, else its own provenance's."""
    entry = _entries()[rel]
    if entry.get("cpu_capability"):
        return entry["cpu_capability"]
    with open(os.path.join(RESULTS, rel, "result.json")) as f:
        return (json.load(f).get("provenance") or {}).get("float_env", {}).get("cpu_capability")


def test_every_listed_folder_exists_and_is_an_attack():
    path = os.path.join(RESULTS, "reproduced.json")
    if not os.path.isfile(path):
        pytest.skip("results/ is not part of this checkout")
    listed = _entries()
    assert {entry["tier"] for entry in listed.values()} <= {"fast", "slow"}
    assert all(set(entry) <= {"tier", "cpu_capability", "why"} for entry in listed.values())
    for rel in listed:
        assert os.path.isfile(os.path.join(RESULTS, rel, "config.json")), rel
        assert os.path.isfile(os.path.join(RESULTS, rel, "result.json")), rel


@pytest.mark.slow
@pytest.mark.parametrize("rel", _listed("slow"))
def test_a_listed_folder_is_reproduced_by_todays_code(rel, request):
    import torch

    made, here = _made_with(rel), torch.backends.cpu.get_cpu_capability()
    if made is not None and made != here:
        pytest.skip(f"{rel} was made where torch ran {made} kernels; this machine runs {here} (other last bits)")
    folder = os.path.join(RESULTS, rel)
    with open(os.path.join(folder, "config.json")) as f:
        config = json.load(f)
    with open(os.path.join(folder, "result.json")) as f:
        recorded = json.load(f)
    if config["robot"] in UNITREE_ROBOTS:  # the Unitree files at this machine's path: the policy by its digest
        root = request.getfixturevalue("unitree_root")
        old = config["asset_root"]
        config["asset_root"] = root
        config["policy"] = config["policy"].replace(old, root)
    cfg = AttackConfig.from_dict(config).replace(render=False)  # pictures do not change the numbers
    from torchrl_abs.policies import load_policy
    from torchrl_abs.robots import get_robot, provide_robot

    provide_robot(cfg.robot, cfg.asset_root, missing_meshes=cfg.missing_meshes)  # Unitree's: from their files
    if get_robot(cfg.robot).stand_ins() != (recorded.get("robot_stand_ins") or []):
        pytest.skip(f"{rel} ran with the stand-ins {recorded.get('robot_stand_ins')}; this clone's robot differs")
    if cfg.policy_sha256 is not None:
        assert load_policy(cfg.policy, robot=cfg.robot).sha256 == cfg.policy_sha256, "the policy file changed"
    again = run_attack(cfg).to_dict()
    close = pytest.approx
    assert again["delta_best"] == recorded["delta_best"]
    assert again["search_best_fitness"] == close(recorded["search_best_fitness"], rel=1e-6)
    for key in ("clean_reward", "attacked_reward", "random_reward"):
        for field, want in recorded[key].items():  # None: no episode fell
            assert again[key][field] == (want if want is None else close(want, rel=1e-6, abs=1e-9)), (key, field)
    assert again["budget"]["episodes"] == recorded["budget"]["episodes"]


#: the tracked size of results/ and training/ together, the leaderboard apart (docs/development.md: the
#: repository is code)
MAX_RUN_FOLDERS_BYTES = 12_000_000
#: the shipped leaderboard's own budget: its page, and per entry its entry.json and strongest body's picture
LEADERBOARD = "results/leaderboard/"
MAX_LEADERBOARD_BYTES = 1_500_000


def _tracked(*folders: str) -> list[str]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", *folders], cwd=ROOT, capture_output=True, check=True, timeout=60
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [p for p in out.decode().split("\0") if p and os.path.isfile(os.path.join(ROOT, p))]


def test_the_run_folders_stay_small():
    files = _tracked("results", "training")
    if not files:
        pytest.skip("results/ and training/ are not part of this checkout")
    board = [p for p in files if p.startswith(LEADERBOARD)]
    files = [p for p in files if not p.startswith(LEADERBOARD)]
    size = sum(os.path.getsize(os.path.join(ROOT, p)) for p in files if os.path.isfile(os.path.join(ROOT, p)))
    biggest = sorted(files, key=lambda p: -os.path.getsize(os.path.join(ROOT, p)))[:5]
    assert size <= MAX_RUN_FOLDERS_BYTES, f"results/ + training/ track {size / 1e6:.2f} MB; the largest: {biggest}"
    board_size = sum(os.path.getsize(os.path.join(ROOT, p)) for p in board)
    assert board_size <= MAX_LEADERBOARD_BYTES, f"{LEADERBOARD} tracks {board_size / 1e6:.2f} MB"
    assert not [p for p in board if "/diagnosis/" in p or p.endswith(("result.json", "history.csv", ".html"))]


def test_no_shipped_policy_is_kept_twice():
    """A training run whose policy the package ships names it (``shipped.json``) instead of a copy."""
    from torchrl_abs.policies import policy_digest, shipped_policies

    files = [p for p in _tracked("results", "training") if p.endswith((".pt", ".onnx", ".zip"))]
    if not files:
        pytest.skip("results/ and training/ are not part of this checkout")
    shipped = {policy_digest(path): name for name, path in shipped_policies().items()}
    copies = [f"{p} (= {shipped[d]})" for p in files if (d := policy_digest(os.path.join(ROOT, p))) in shipped]
    assert not copies, "byte-identical copies of shipped policies: " + ", ".join(copies)
    for path in _tracked("training"):
        if path.endswith("shipped.json"):
            with open(os.path.join(ROOT, path)) as f:
                recorded = json.load(f)
            assert policy_digest(shipped_policies()[recorded["policy"]]) == recorded["sha256"], path


#: an absolute path of a machine (the making machine's clone, a copy of it, a robot's files)
_MACHINE_PATH = re.compile(r"(?<![\w.{}/])/(?:work|tmp|home|root|Users|mnt|opt|var|private)/")


def test_committed_run_folders_name_their_files_relative_to_the_repository_or_the_asset_root():
    """A rerun from another clone finds what a committed folder names: policies as shipped names,
    ``./``-relative to the repository, or ``{asset_root}/...`` under the robot's files, and the
    asset root relative to the repository (torchrl_abs.io.portable)."""
    files = [p for p in _tracked("results", "training") if p.endswith((".json", ".md", ".csv"))]
    if not files:
        pytest.skip("results/ and training/ are not part of this checkout")
    found = []
    for path in files:
        with open(os.path.join(ROOT, path), errors="replace") as f:
            for i, line in enumerate(f, 1):
                if _MACHINE_PATH.search(line):
                    found.append(f"{path}:{i}: {line.strip()[:120]}")
    assert not found, "absolute paths of the machine that made them:\n" + "\n".join(found[:20])
