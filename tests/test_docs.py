"""Every Python code block of the README and the docs runs as pasted (each in a fresh folder, as a script);
the recipes' --help shows real defaults; the docs home page is the README."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _blocks() -> list[tuple[str, str]]:
    """(where, code) of every Python block of the README and the docs pages, each code once."""
    files = [os.path.join(ROOT, "README.md")]
    docs = os.path.join(ROOT, "docs")
    files += sorted(os.path.join(docs, f) for f in os.listdir(docs) if f.endswith(".md"))
    out, seen = [], set()
    for path in files:
        with open(path) as f:
            text = f.read()
        for m in re.finditer(r"^```python\n(.*?)^```", text, flags=re.S | re.M):
            if m.group(1) not in seen:
                seen.add(m.group(1))
                where = f"{os.path.relpath(path, ROOT)}:{text[: m.start()].count(chr(10)) + 1}"
                out.append((where, m.group(1)))
    return out


BLOCKS = _blocks()


def test_the_readme_has_code_blocks():
    assert len(BLOCKS) >= 5


def test_every_docs_block_is_python():
    """The fast tier's check of the blocks the slow tier runs: each one compiles."""
    for where, code in BLOCKS:
        compile(code, where, "exec")


@pytest.mark.slow  # end to end, one interpreter each: .ci/run runs this tier too
@pytest.mark.parametrize(("line", "code"), BLOCKS, ids=[where for where, _ in BLOCKS])
def test_docs_block_runs_as_pasted(tmp_path, line, code, request):
    script = tmp_path / "snippet.py"
    script.write_text(code)
    os.symlink(os.path.join(ROOT, "examples"), tmp_path / "examples")  # blocks "run from the repository root"
    env = {**os.environ, "PYTHONPATH": ROOT, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    if "UNITREE_RL_GYM" in code:  # a block on the H1 reads the user's clone: skipped without one
        env["UNITREE_RL_GYM"] = request.getfixturevalue("unitree_root")
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, f"{line}:\n{done.stderr[-3000:]}"


def _help(main) -> str:
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(["--help"]) == 0
    return buffer.getvalue()


def test_every_recipe_help_shows_real_defaults():
    from torchrl_abs.cli import adapt, attack, diagnose, evaluate, robustness, sweep
    from torchrl_abs.cli import train as training

    for main in (attack.main, evaluate.main, training.main, sweep.main, robustness.main, adapt.main, diagnose.main):
        text = _help(main)
        assert "default: None" not in text and "(default: None" not in text, main.__module__
    import argparse

    from torchrl_abs.cli import attack as attack_cli

    for module in (attack_cli, evaluate, training, sweep, robustness, diagnose):  # every optional option: its default
        for action in module.make_parser()._actions:
            if action.option_strings and not action.required and not isinstance(action, argparse._HelpAction):
                assert "default" in (action.help or ""), (module.__name__, action.option_strings)
    assert "default: 20000000; tuned preset: ant: 15000000" in " ".join(_help(training.main).split())
    assert "default from --preset: quick: 8" in " ".join(_help(attack.main).split())


def test_docs_index_is_the_readme_with_site_links():
    with open(os.path.join(ROOT, "README.md")) as f:
        expected = f.read().replace("](docs/", "](").replace("(docs/img/", "(img/")
    expected = expected.replace("[CITATION.cff](CITATION.cff)", "`CITATION.cff`")
    expected = expected.replace("[license](LICENSE)", "license (`LICENSE`)")
    with open(os.path.join(ROOT, "docs", "index.md")) as f:
        assert f.read() == expected, "docs/index.md is made from README.md: run python .ci/sync_docs_index.py"


def test_results_index_lists_every_run_folder():
    done = subprocess.run([sys.executable, os.path.join(ROOT, ".ci", "results_index.py"), "--check"])
    assert done.returncode == 0, "results/README.md's index is out of date: run python .ci/results_index.py"


def _doc_commands() -> list[tuple[str, str]]:
    """(where, command) of every ``python recipes/...`` and ``python benchmarks/...`` command of the
    README and the docs, in code blocks (continued lines joined) and in inline code."""
    files = [os.path.join(ROOT, "README.md")]
    docs = os.path.join(ROOT, "docs")
    files += sorted(os.path.join(docs, f) for f in os.listdir(docs) if f.endswith(".md"))
    out = []
    for path in files:
        with open(path) as f:
            text = f.read()
        where = os.path.relpath(path, ROOT)
        for m in re.finditer(r"^```(?:bash|sh)?\n(.*?)^```", text, flags=re.S | re.M):
            for line in m.group(1).replace("\\\n", " ").split("\n"):
                if line.strip().startswith(("python recipes/", "python benchmarks/")):
                    out.append((where, line.strip()))
        for m in re.finditer(r"`(python (?:recipes|benchmarks)/[^`\n]+)`", text):
            out.append((where, m.group(1)))
    return out


def test_every_documented_command_parses():
    """The flags and values of every recipe command in the docs exist (the commands are not run)."""
    import contextlib
    import io
    import shlex

    from torchrl_abs.cli import adapt, attack, diagnose, evaluate, robustness, sweep, train

    parsers = {
        "adapt_train.py": adapt.make_parser,
        "de_attack.py": attack.make_parser,
        "diagnose.py": diagnose.make_parser,
        "evaluate.py": evaluate.make_parser,
        "ppo_train.py": train.make_parser,
        "robustness.py": robustness.make_parser,
        "sweep.py": sweep.make_parser,
    }
    commands = _doc_commands()
    assert len(commands) >= 20
    bad = []
    for where, line in commands:
        argv = shlex.split(line, comments=True)
        script = os.path.basename(argv[1])
        if argv[1].startswith("benchmarks/"):
            path = os.path.join(ROOT, argv[1])
            if not os.path.isfile(path):
                bad.append(f"{where}: {line} (no such benchmark)")
                continue
            import runpy

            parsers[script] = runpy.run_path(path, run_name="docs_check")["make_parser"]  # main() is not run
        if script not in parsers:
            bad.append(f"{where}: {line} (no such recipe)")
            continue
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                if script in ("sweep.py", "diagnose.py"):  # these pass the attack's options on
                    _, rest = parsers[script]().parse_known_args(argv[2:])
                    attack.make_parser().parse_args(rest)
                else:
                    parsers[script]().parse_args(argv[2:])
        except SystemExit:
            bad.append(f"{where}: {line} ({err.getvalue().strip().splitlines()[-1]})")
    assert not bad, "\n".join(bad)


def _modules_with_examples() -> list[str]:
    pkg = os.path.join(ROOT, "torchrl_abs")
    out = []
    for folder, _, names in os.walk(pkg):
        for name in sorted(names):
            path = os.path.join(folder, name)
            if name.endswith(".py") and ">>>" in open(path).read():
                mod = os.path.relpath(path, ROOT)[: -len(".py")].replace(os.sep, ".")
                out.append(mod[: -len(".__init__")] if mod.endswith(".__init__") else mod)
    return sorted(out)


@pytest.mark.parametrize("module", _modules_with_examples())
def test_docstring_examples_run(module, tmp_path, monkeypatch):
    """The ``>>>`` examples of the API reference run and print what they show (doctest; an example
    marked ``+SKIP`` is one that takes minutes or needs a cluster)."""
    import doctest
    import importlib

    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(module)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    failed, tried = doctest.testmod(mod, optionflags=flags, verbose=False, report=True)
    assert tried > 0 and failed == 0, f"{module}: {failed} of {tried} examples failed (see the output above)"


def _backticked(text: str) -> set[str]:
    return set(re.findall(r"`([A-Za-z_][\w.]*)`", text))


def test_the_api_page_names_what_the_package_root_exports():
    """docs/api.md's list of the root's re-exports is torchrl_abs.__all__, and every ::: entry
    of the page is a module or a name that exists."""
    import importlib

    import torchrl_abs

    with open(os.path.join(ROOT, "docs", "api.md")) as f:
        text = f.read()
    listed = text.split("The package root re-exports the everyday ones:", 1)[1].split("(`tests/", 1)[0]
    assert _backticked(listed) == set(torchrl_abs.__all__) - {"__version__"}
    for target in re.findall(r"^::: (\S+)", text, flags=re.M):
        module, _, name = target.rpartition(".")
        try:
            importlib.import_module(target)
        except ImportError:
            assert hasattr(importlib.import_module(module), name), target


def test_the_development_page_names_the_command_lines_built_from_their_config():
    cli = os.path.join(ROOT, "torchrl_abs", "cli")
    files = [n for n in os.listdir(cli) if n.endswith(".py") and n != "__init__.py"]
    built = {n[:-3] for n in files if "add_config_flags(" in open(os.path.join(cli, n)).read()}
    with open(os.path.join(ROOT, "docs", "development.md")) as f:
        text = f.read()
    sentence = text.split("The command lines built from their config's fields by", 1)[1].split("`evaluate`", 1)[0]
    assert _backticked(sentence) - {"cli.add_config_flags"} == built
