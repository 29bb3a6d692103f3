"""The robustness leaderboard (torchrl_abs.leaderboard): the manifest's checks (each mistake named with
its entry and field, nothing written), a tiny board of two shipped walkers end to end (md, html, json,
png), its numbers against each entry's own protocol.json and diagnosis.json, a rerun that reuses every
entry, a killed entry resumed, the HTML's structure, the command line, and the shipped manifest."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml

from torchrl_abs.attack import run as attack_run
from torchrl_abs.cli import leaderboard as cli
from torchrl_abs.leaderboard import BoardEntry, load_manifest, plan_leaderboard, run_leaderboard
from torchrl_abs.leaderboard import board as board_module
from torchrl_abs.leaderboard.page import COLUMNS, HONEST, NUMERIC

ROOT = Path(__file__).resolve().parents[1]
THIRD_PARTY = ROOT.parent / "shared" / "third_party"
#: a tiny budget: 20-step episodes, one generation of four bodies, a 3-body certificate, one rung
TINY = dict(pop_size=4, generations=1, episodes=1, repeats=2, max_episode_steps=20, clean_episodes=2)
TINY |= dict(body_episodes=2, vertex_episodes=1, vertex_top=1, certify_bodies=3, certify_episodes=1)
TINY |= dict(transfer_episodes=0, families=["mass", "latency"], diagnosis_eps=[0.1], latencies=[1], combined_eps=None)
ENTRIES = [
    {"name": "Walker2d", "policy": "walker2d", "robot": "walker2d", "trained": "here", "license": "MIT"},
    {"name": "Walker2d robust", "policy": "walker2d-robust", "robot": "walker2d", "trained": "here"},
]
OUTPUTS = ("leaderboard.md", "leaderboard.html", "leaderboard.json", "share.png")


def _write(folder: Path, entries=None, budget=None, **top) -> Path:
    path = folder / "board.yaml"
    data = {"title": "Tiny board", "budget": TINY if budget is None else budget, **top}
    data["entries"] = ENTRIES if entries is None else entries
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """A tiny board of walker2d and walker2d-robust made once, from its own folder: ``(folder, result,
    events)``; each test that changes it works on a copy (:func:`_copy`)."""
    folder = tmp_path_factory.mktemp("board")
    _write(folder)
    events, cwd = [], os.getcwd()
    os.chdir(folder)  # the page's commands are written relative to the working folder
    try:
        result = run_leaderboard("board.yaml", "out", progress_fn=events.append)
    finally:
        os.chdir(cwd)
    return folder, result, events


def _copy(board, tmp_path, monkeypatch) -> Path:
    """A copy of the board's folder, made the working folder (the page's commands read the same)."""
    folder = tmp_path / "copy"
    shutil.copytree(board[0], folder)
    monkeypatch.chdir(folder)
    return folder


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ---------------------------------------------------------------------------------------------- checks
def _entry(i: int, **changes) -> list[dict]:
    entries = [dict(e) for e in ENTRIES]
    entries[i] = {k: v for k, v in {**entries[i], **changes}.items() if v is not None}
    return entries


BAD = [
    (
        dict(entries=_entry(1, trained="there")),
        r"entries\[1\] \(Walker2d robust\): trained must be one of \['here', 'elsewhere'\], got 'there'",
    ),
    (
        dict(entries=_entry(0, polcy="walker2d")),
        r"entries\[0\] \(Walker2d\): unknown key 'polcy' \(did you mean 'policy'\?\); the keys of an entry: \['name'",
    ),
    (
        dict(entries=_entry(0, contract="playground-go1")),
        r"entries\[0\] \(Walker2d\): give exactly one of policy \(with robot\) or contract, got both",
    ),
    (dict(entries=_entry(0, policy=None)), r"entries\[0\] \(Walker2d\): give exactly one of .*got neither"),
    (dict(entries=_entry(0, robot=None)), r"entries\[0\] \(Walker2d\): robot: a policy entry names its robot"),
    (dict(entries=_entry(1, name="Walker2d")), r"entries\[1\] \(Walker2d\): name: 'Walker2d' is given twice"),
    (dict(entries=_entry(1, name="walker2d!")), r"given twice \(as 'Walker2d': the same folder\)"),
    (dict(entries=_entry(0, policy="nowhere.pt")), r"entries\[0\] \(Walker2d\): policy: no file .*nowhere\.pt"),
    (dict(entries=_entry(0, missing_meshes="keep")), r"missing_meshes must be one of \['error', 'drop'\]"),
    (dict(entries=_entry(0, policy="{clone}/p.pt")), r"policy: \{clone\} is not a declared asset root"),
    (dict(budget={**TINY, "pop_sise": 4}), r"budget: unknown key 'pop_sise' \(did you mean 'pop_size'\?\)"),
    (dict(budget={**TINY, "eps": [0.05, 0.1]}), r"budget: eps is one number"),
    (dict(budget={**TINY, "families": ["mas"]}), r"budget: families must be one of .*got 'mas' \(did you mean 'mass'"),
    (dict(budget={**TINY, "clean_episodes": 0}), r"budget: clean-episodes must be >= 1"),
    (dict(colour="red"), r"manifest: unknown key 'colour'; the keys of a manifest: \['title', 'asset_roots'"),
    (dict(budget={**TINY, "diagnosis_pop_size": 2}), r"budget: diagnosis_pop_size must be"),
]


#: what each case of BAD gets wrong
WRONG = ["trained", "unknown-key", "both", "neither", "no-robot", "twice", "same-folder", "no-file", "missing-meshes"]
WRONG += ["undeclared-root", "budget-key", "budget-eps", "budget-family", "budget-value", "manifest-key"]
WRONG += ["diagnosis-budget"]


@pytest.mark.parametrize(("manifest", "message"), BAD, ids=WRONG)
def test_a_bad_manifest_is_named_with_its_entry_and_field_and_nothing_is_written(tmp_path, manifest, message):
    path = _write(tmp_path, **manifest)
    with pytest.raises(ValueError, match=message):
        run_leaderboard(path, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_an_entry_the_library_refuses_is_named_before_any_entry_runs(tmp_path, monkeypatch):
    """A misspelt robot or another robot's policy is found by the checks of every entry (the robot
    registry, the attack's preflight), before the first entry is measured."""
    ran = []
    monkeypatch.setattr(board_module, "run_protocol", lambda *a, **k: ran.append(a))
    for entries, message in [
        (_entry(1, robot="walkr2d"), r"entries\[1\] \(Walker2d robust\): robot must be one of .*'walker2d'\?\)"),
        (_entry(1, policy="hopper"), r"entries\[1\] \(Walker2d robust\): .*hopper"),
    ]:
        with pytest.raises(ValueError, match=message):
            run_leaderboard(_write(tmp_path, entries), tmp_path / "out")
        assert ran == [] and not (tmp_path / "out").exists()


def test_an_asset_root_without_a_folder_says_how_to_give_it_or_is_skipped(tmp_path, monkeypatch):
    monkeypatch.delenv("MY_CLONE", raising=False)
    roots = {"clone": {"env": "MY_CLONE", "get": "git clone it"}}
    entries = [*ENTRIES, {"name": "H1", "policy": "torchscript:{clone}/h1.pt", "robot": "h1"}]
    path = _write(tmp_path, entries, asset_roots=roots)
    with pytest.raises(ValueError, match=r"entries\[2\] \(H1\): policy: .*pass --asset-root clone=DIR or set "):
        load_manifest(path)
    manifest = load_manifest(path, skip_missing=True)
    assert [e.name for e in manifest.entries] == ["Walker2d", "Walker2d robust"]
    assert [name for name, _ in manifest.skipped] == ["H1"]
    (tmp_path / "clone").mkdir()
    (tmp_path / "clone" / "h1.pt").write_bytes(b"")
    given = load_manifest(path, {"clone": str(tmp_path / "clone")})
    assert given.entries[2].policy == f"torchscript:{tmp_path / 'clone' / 'h1.pt'}"
    with pytest.raises(ValueError, match=r"asset-root must be one of \['clone'\], got 'clon'"):
        load_manifest(path, {"clon": str(tmp_path)})


# ---------------------------------------------------------------------------------------------- the board
def test_a_tiny_board_writes_its_page_table_json_and_chart(board):
    folder, result, _ = board
    out = folder / "out"
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    assert (out / "share.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "leaderboard.json").read_text())
    assert summary == result.summary
    shares = [e["strongest"]["share_of_clean"] for e in summary["entries"]]
    assert shares == sorted(shares, reverse=True) and [e["rank"] for e in summary["entries"]] == [1, 2]
    page = (out / "leaderboard.md").read_text()
    assert HONEST.format(threshold=0.5) in page and "most robust first" in page
    assert "| " + " | ".join(COLUMNS) + " |" in page
    assert "torchrl-abs leaderboard board.yaml --out out" in page
    assert "torchrl-abs robustness --policy walker2d=walker2d --robot walker2d --attack length --eps 0.05" in page
    assert "torchrl-abs diagnose --robot walker2d --policy walker2d --families mass latency" in page
    robust = next(e for e in summary["entries"] if e["name"] == "Walker2d robust")
    assert robust["diagnosis"] is None and "observes its body's length deltas" in robust["diagnosis_note"]
    assert json.loads((out / "config.json").read_text())["entries"] == ["Walker2d", "Walker2d robust"]
    assert json.loads((out / "run.json").read_text())["kind"] == "leaderboard"


def test_the_board_numbers_are_those_of_each_entrys_protocol_and_diagnosis(board):
    """Oracle: every number on the board read back from the entry's own protocol.json row, card and
    diagnosis.json (the first-felling family recomputed here from the diagnosis's rows)."""
    out = board[0] / "out"
    for entry in json.loads((out / "leaderboard.json").read_text())["entries"]:
        slug = entry["slug"]
        protocol = json.loads((out / "entries" / slug / "protocol" / "protocol.json").read_text())
        (row,) = protocol["rows"]
        card = json.loads((out / "entries" / slug / "protocol" / slug / "card-length-eps0.05.json").read_text())
        assert entry["clean"]["return_mean"] == row["clean"] == card["clean"]["return_mean"]
        assert entry["clean"]["fall_rate"] == row["clean_falls"]
        assert entry["clean"]["return_ci95"] == row["clean_ci95"]
        assert entry["random"] == {"return_mean": row["random"], "fall_rate": row["random_falls"]}
        assert entry["strongest"]["return_mean"] == row["worst"]
        assert entry["strongest"]["share_of_clean"] == row["worst_share_of_clean"] == row["worst"] / row["clean"]
        assert entry["certificate"]["keep_share_lower"] == row["certificate_keep_lower"]
        assert entry["certificate"]["failures"] == row["certificate_failures"]
        assert (out / entry["card"]).is_file() and (out / entry["picture"]).is_file()
        if entry["diagnosis"] is None:
            assert not (out / "entries" / slug / "diagnosis").exists()
            continue
        report = json.loads((out / "entries" / slug / "diagnosis" / "diagnosis.json").read_text())
        assert [r["felled_at"] for r in entry["diagnosis"]["rows"]] == [r["felled_at"] for r in report["rows"]]
        assert [r["fall_rate"] for r in entry["diagnosis"]["rows"]] == [r["fall_rate"] for r in report["rows"]]
        felled = [r for r in report["rows"] if r["family"] != "latency" and r["felled_at"] is not None]
        first = min((r["felled_at"] for r in felled), default=None)
        got = entry["felling"]["first"]
        assert (got is None and first is None) or got["eps"] == first
        latency = next(r for r in report["rows"] if r["family"] == "latency")
        assert (entry["felling"]["latency"] or {}).get("steps") == latency["felled_at"]


def test_a_rerun_reuses_every_entry_and_writes_the_same_files(board, tmp_path, monkeypatch):
    folder = _copy(board, tmp_path, monkeypatch)
    before = _files(folder / "out")

    def refused(*args, **kwargs):
        raise AssertionError("a reused entry measured again")

    for module, name in ((board_module, "run_protocol"), (board_module, "run_diagnosis"), (attack_run, "run_attack")):
        monkeypatch.setattr(module, name, refused)
    events = []
    run_leaderboard("board.yaml", "out", progress_fn=events.append)
    assert [(e["entry"], e["stage"], e["reused"]) for e in events] == [
        ("Walker2d", "entry", True),
        ("Walker2d robust", "entry", True),
    ]
    assert _files(folder / "out") == before  # every file, the page, the table, the chart included
    stages = {e["stage"] for e in board[2]}  # the first call's events: every measure was made
    assert stages == {"protocol", "diagnosis", "entry"} and not any(e["reused"] for e in board[2])


def test_an_entry_left_out_leaves_the_others_reused(board, tmp_path, monkeypatch):
    """Each entry's cache is its own: a board of fewer entries reuses those it keeps, and its page
    has their rows only."""
    _copy(board, tmp_path, monkeypatch)
    monkeypatch.setattr(board_module, "run_protocol", lambda *a, **k: pytest.fail("a kept entry measured again"))
    _write(Path.cwd(), ENTRIES[1:])
    result = run_leaderboard("board.yaml", "out")
    assert [(e["rank"], e["name"]) for e in result.rows] == [(1, "Walker2d robust")]
    assert "| [Walker2d](" not in (Path("out") / "leaderboard.md").read_text()


def test_a_killed_entry_resumes_from_its_finished_measures(board, tmp_path, monkeypatch):
    """An entry killed after its protocol (no entry.json yet) is measured again from what it holds:
    no attack runs, and entry.json comes back the same."""
    folder = _copy(board, tmp_path, monkeypatch)
    done = folder / "out" / "entries" / "walker2d" / "entry.json"
    before = done.read_bytes()
    done.unlink()
    ran = []
    monkeypatch.setattr(attack_run, "run_attack", lambda cfg, out, **kw: ran.append(out))
    events = []
    run_leaderboard("board.yaml", "out", progress_fn=events.append)
    assert ran == []
    protocol = [e for e in events if e["stage"] == "protocol" and e["measure"] != "card"]
    assert protocol and all(e["reused"] for e in protocol)
    assert [e["entry"] for e in events if e["stage"] == "diagnosis"] == ["Walker2d"]
    assert done.read_bytes() == before


def test_the_page_of_an_unfinished_board_names_what_is_not_measured_and_runs_nothing(board, tmp_path, monkeypatch):
    """``page_only`` (``--page-only``): a board with a third entry, not measured, gets the page of the
    two that are (their numbers as the full board's), the third named as not measured yet."""
    folder = _copy(board, tmp_path, monkeypatch)
    third = {"name": "Walker2d adaptive", "policy": "walker2d-adaptive", "robot": "walker2d", "trained": "here"}
    _write(folder, [*ENTRIES, third])

    def no_run(*args, **kwargs):
        raise AssertionError("page_only measures nothing")

    monkeypatch.setattr(board_module, "run_protocol", no_run)
    monkeypatch.setattr(board_module, "run_diagnosis", no_run)
    result = run_leaderboard("board.yaml", "out", page_only=True)
    assert [e["name"] for e in result.rows] == [e["name"] for e in board[1].rows]
    assert [e["strongest"] for e in result.rows] == [e["strongest"] for e in board[1].rows]
    assert result.summary["not_measured"] == ["Walker2d adaptive"]
    page = (folder / "out" / "leaderboard.md").read_text()
    assert "Not measured yet" in page and "- Walker2d adaptive" in page
    assert not (folder / "out" / "entries" / "walker2d-adaptive").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    _write(empty)
    with pytest.raises(ValueError, match="page-only: no entry of the board is measured yet"):
        run_leaderboard("board.yaml", "out", page_only=True)
    assert not (empty / "out").exists()


def test_a_changed_attack_budget_is_refused_before_any_entry_runs(board, tmp_path, monkeypatch):
    folder = _copy(board, tmp_path, monkeypatch)
    before = _files(folder / "out")
    _write(folder, budget={**TINY, "generations": 2})
    with pytest.raises(ValueError, match=r"holds another attack than requested.*generations: 1 -> 2"):
        run_leaderboard("board.yaml", "out")
    assert _files(folder / "out") == before


class _Page(HTMLParser):
    """The parts of leaderboard.html the test reads: header cells, rows of cells with their
    attributes, scripts, and every attribute that points somewhere."""

    def __init__(self):
        super().__init__()
        self.heads, self.rows, self.scripts, self.links, self.section = [], [], [], [], None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.links += [attrs[k] for k in ("src", "href") if k in attrs]
        if tag in ("thead", "tbody"):
            self.section = tag
        elif tag == "tr" and self.section == "tbody":
            self.rows.append([])
        elif tag in ("th", "td"):
            self._cell = {"tag": tag, "attrs": attrs, "text": ""}
        elif tag == "script":
            self.scripts.append(attrs)

    def handle_data(self, data):
        if self._cell is not None:
            self._cell["text"] += data

    def handle_endtag(self, tag):
        if tag in ("th", "td") and self._cell is not None:
            if self._cell["tag"] == "th":
                self.heads.append(self._cell["text"])
            elif self.rows and self.section == "tbody":
                self.rows[-1].append(self._cell)
            self._cell = None


def test_the_html_is_one_sortable_file_that_opens_offline(board, tmp_path):
    text = (board[0] / "out" / "leaderboard.html").read_text()
    page = _Page()
    page.feed(text)
    assert page.heads == [*COLUMNS, "strongest body"]
    assert len(page.rows) == 2 and all(len(row) == len(page.heads) for row in page.rows)
    for row in page.rows:
        for column, cell in zip(page.heads, row, strict=False):
            if column in NUMERIC:
                value = cell["attrs"]["data-value"]
                assert value == "" or value == "Infinity" or float(value) == float(value), (column, value)
            else:
                assert "data-value" not in cell["attrs"]
    assert [float(row[0]["attrs"]["data-value"]) for row in page.rows] == [1.0, 2.0]
    assert page.scripts == [{}] and "addEventListener" in text  # one inline script, no src
    assert page.links and all(link.startswith("data:image/png;base64,") for link in page.links)
    assert "http://" not in text and "https://" not in text and "url(" not in text and "<link" not in text
    if shutil.which("node"):  # the script is JavaScript that parses
        script = tmp_path / "sort.js"
        script.write_text(text.split("<script>", 1)[1].split("</script>", 1)[0])
        done = subprocess.run(["node", "--check", str(script)], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr


def test_the_command_line_checks_a_manifest_and_prints_each_entrys_commands(tmp_path, capsys):
    path = _write(tmp_path)
    assert cli.main([str(path), "--out", str(tmp_path / "out"), "--check"]) == 0
    out = capsys.readouterr().out
    assert "Walker2d robust:\n  torchrl-abs robustness --policy walker2d-robust=walker2d-robust" in out
    assert not (tmp_path / "out").exists()
    _write(tmp_path, _entry(0, trained="yes"))
    assert cli.main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "error: manifest" in err and "entries[0] (Walker2d): trained must be one of ['here', 'elsewhere']" in err
    assert cli.main([str(path), "--out", str(tmp_path / "out"), "--asset-root", "x"]) == 2
    assert "asset-root must be NAME=DIR" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_diagnosis_runs_its_attacks_at_its_own_budget_and_its_command_says_so(tmp_path):
    """A board's diagnosis (several attacks per entry) may run at a smaller budget than the card's
    attack: the ``diagnosis_*`` settings, in the diagnosis's attacks and in its printed command."""
    budget = {**TINY, "pop_size": 6, "episodes": 2, "diagnosis_pop_size": 4, "diagnosis_episodes": 1}
    plans = plan_leaderboard(str(_write(tmp_path, budget=budget)), tmp_path / "out")
    card, base = plans[0].config, plans[0].diagnosis["base"]
    assert (card.pop_size, card.episodes) == (6, 2) and (base.pop_size, base.episodes) == (4, 1)
    assert base.generations == card.generations and base.repeats == card.repeats
    command = plans[0].commands("out")["diagnose"]
    assert "--pop-size 4" in command and "--episodes 1" in command
    assert "--pop-size 6" in plans[0].commands("out")["robustness"]
    assert plans[0].key != plan_leaderboard(str(_write(tmp_path, budget=TINY)), tmp_path / "out")[0].key
    assert not (tmp_path / "out").exists()


def test_the_help_and_a_bad_manifest_answer_before_torch_loads(tmp_path):
    """The command line parses, and checks the manifest, before torch, TorchRL or matplotlib load
    (MuJoCo may: the command's error handling routes its warnings first)."""
    path = _write(tmp_path, _entry(0, trained="yes"))
    for argv, rc in ([["--help"], 0], [[str(path), "--out", str(tmp_path / "out")], 2]):
        done = subprocess.run(
            [sys.executable, "-X", "importtime", "-m", "torchrl_abs", "leaderboard", *argv],
            cwd=ROOT, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        names = {
            line.rsplit("|", 1)[1].strip().split(".")[0] for line in done.stderr.splitlines() if line.count("|") == 2
        }
        assert done.returncode == rc and "torchrl_abs" in names
        assert not names & {"torch", "torchrl", "tensordict", "matplotlib"}, argv
    assert "trained must be one of" in done.stderr and not (tmp_path / "out").exists()


def test_entries_made_in_python_are_checked_as_a_manifests(tmp_path):
    entries = [BoardEntry("A", policy="walker2d", robot="walker2d"), BoardEntry("a", policy="hopper", robot="hopper")]
    with pytest.raises(ValueError, match=r"entries\[1\] \(a\): name: 'a' is given twice"):
        run_leaderboard(entries, tmp_path / "out")
    with pytest.raises(ValueError, match=r"entries\[0\] \(A\): trained must be one of"):
        run_leaderboard([BoardEntry("A", policy="walker2d", robot="walker2d", trained="x")], tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------- shipped
SHIPPED = ROOT / "examples" / "leaderboard" / "manifest.yaml"
#: the shipped manifest's roots, in the third-party folder's layout
ROOTS = {
    "unitree_rl_gym": "unitree_rl_gym",
    "unitree_rl_lab_g1": "unitree_rl_lab_g1",
    "unitree_rl_mjlab_g1": "unitree_rl_mjlab_g1",
    "playground_g1": "mujoco_playground/g1",
    "playground_go1": "mujoco_playground/go1",
    "playground_t1": "mujoco_playground/t1",
    "playground_berkeley_humanoid": "mujoco_playground/berkeley_humanoid",
}


def _shipped_roots() -> dict[str, str]:
    return {name: str(THIRD_PARTY / sub) for name, sub in ROOTS.items() if (THIRD_PARTY / sub).is_dir()}


def test_the_shipped_manifest_loads_with_the_roots_there_are(monkeypatch):
    """Every entry under a root this machine has is read; the others are left out, named (the
    third-party folder may be absent: the project's own walkers load all the same)."""
    for name in ("UNITREE_RL_GYM", *(f"TORCHRL_ABS_{n.upper()}" for n in ROOTS if n != "unitree_rl_gym")):
        monkeypatch.delenv(name, raising=False)
    roots = _shipped_roots()
    manifest = load_manifest(SHIPPED, roots, skip_missing=True)
    written = yaml.safe_load(SHIPPED.read_text())["entries"]
    assert len(written) == 13 and len({e["name"] for e in written}) == 13
    under = {e["name"]: e.get("asset_root", "").strip("{}") or None for e in written}
    assert [name for name, _ in manifest.skipped] == [n for n, root in under.items() if root and root not in roots]
    assert [e.name for e in manifest.entries] == [n for n, root in under.items() if not root or root in roots]
    assert [e.trained for e in manifest.entries[:4]] == ["here", "here", "here", "elsewhere"]
    for entry in manifest.entries:
        if under[entry.name]:
            assert entry.asset_root == roots[under[entry.name]]
    assert all(e.get("source") and e.get("license") for e in written)
    assert "/work/" not in SHIPPED.read_text() and "~" not in str(written)  # third-party files by root only


@pytest.mark.slow  # 17 s on 2 cores (every robot, contract and ONNX policy loaded): the fast tier is at its budget
def test_the_shipped_board_checks_every_entry_with_the_third_party_files(tmp_path):
    if len(_shipped_roots()) < len(ROOTS):
        pytest.skip(f"the third-party files are absent ({THIRD_PARTY}): the shipped board's robots need them")
    plans = plan_leaderboard(SHIPPED, tmp_path / "out", asset_roots=_shipped_roots())
    assert len(plans) == 13 and not (tmp_path / "out").exists()
    assert {p.robot for p in plans if p.entry.contract} == {p.entry.contract for p in plans if p.entry.contract}
    assert [p.diagnosis is None for p in plans[:3]] == [False, True, False]  # walker2d-robust observes its body
