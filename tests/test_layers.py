"""The package's modules import one way: no circle between them, the layers in order, and no import
inside a function but the allowed optional extras (ruff's PLC0415 flags any other in CI).

A module may defer one of the package's own modules with ``importlib.import_module("torchrl_abs...")``
(a literal name): the command lines do, so that ``--help`` parses before TorchRL, torch or MuJoCo
load. Such a lazy import goes down the layers like any other; it cannot close an import circle
(it runs after every module involved is imported), so the circle check leaves it out."""

from __future__ import annotations

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "torchrl_abs"

#: the layers, lowest first: a module imports only from its own layer or lower ones
LAYERS: list[tuple[str, ...]] = [
    # the facts every layer shares: keys, seeds, choices, files, the MJCF helpers, plots, optimisers
    (
        "version",
        "lazy",
        "assets",
        "keys",
        "seeds",
        "choices",
        "io",
        "mjcf",
        "checkpoint",
        "report",
        "certificate",
        "evolution",
    ),
    ("robots",),  # the registry (data), the tasks, the built-in and Unitree robots
    ("morphology", ""),  # body-shape models and spaces; the package root exports them
    ("envs",),  # the batched env and the morphology transform
    ("policies",),  # the project's policies, adapters for any other, one loader
    ("evaluation",),  # the evaluators: batched MuJoCo, Gymnasium, Ray
    ("viz", "card"),  # pictures, videos and cards of evaluated bodies
    ("attack",),  # the attack as a library
    ("robust", "training", "study", "sweep", "diagnosis", "robustness"),  # training, studies: sweep, diagnosis, cards
    ("leaderboard",),  # boards of many policies, each a robustness card and a diagnosis
    ("cli", "__main__"),  # the command lines
]

#: modules a function may import: optional extras, and plotting / rendering libraries whose import
#: has a side effect or a cost that a caller who never plots should not pay
LAZY_ALLOWED = ("ray", "stable_baselines3", "onnxruntime", "onnx", "matplotlib", "imageio", "scipy", "envpool")


def _modules() -> dict[str, str]:
    """Module name -> file, for every module of the package."""
    found = {}
    for folder, _, files in os.walk(os.path.join(ROOT, PACKAGE)):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, ROOT)[: -len(".py")].replace(os.sep, ".")
                found[rel.removesuffix(".__init__")] = path
    return found


MODULES = _modules()


def _resolve(name: str) -> str:
    """The package module that an imported dotted name lives in."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _lazy_imports(tree: ast.AST) -> list[tuple[str, int]]:
    """``(module, line)`` of every ``importlib.import_module("torchrl_abs...")`` with a literal name."""
    out = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id == "importlib"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            name = node.args[0].value
            if name == PACKAGE or name.startswith(PACKAGE + "."):
                out.append((name, node.lineno))
    return out


def _imports(module: str, *, lazy: bool = False) -> list[tuple[str, bool, int]]:
    """``(imported module, at module level, line)`` for every import of the package in ``module``;
    with ``lazy``, its ``importlib.import_module`` calls of the package's modules too (not at
    module level)."""
    path = MODULES[module]
    tree = ast.parse(open(path).read())
    package = module if path.endswith("__init__.py") else module.rsplit(".", 1)[0]
    top = {id(node) for node in tree.body}
    for node in tree.body:  # imports under a module-level if / try still run at import
        if isinstance(node, ast.If | ast.Try):
            top.update(id(n) for n in ast.walk(node))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for name in names:
            if name == PACKAGE or name.startswith(PACKAGE + "."):
                out.append((_resolve(name), id(node) in top, node.lineno))
    if lazy:
        for name, line in _lazy_imports(tree):
            assert name in MODULES, f"{path}:{line}: importlib.import_module({name!r}): no such module"
            out.append((name, False, line))
    return out


def _graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports. Importing ``a.b.c`` runs ``a`` and ``a.b`` first,
    so those are edges too, but not from inside ``a.b`` (its parents are already being imported)."""
    graph = {m: set() for m in MODULES}
    for module in MODULES:
        for target, _, _ in _imports(module):
            parts = target.split(".")
            for i in range(1, len(parts) + 1):
                step = ".".join(parts[:i])
                inside = module == step or module.startswith(step + ".")
                if step in MODULES and step != module and (step == target or not inside):
                    graph[module].add(step)
    return graph


def _layer(module: str) -> int:
    rel = module[len(PACKAGE) + 1 :] if module != PACKAGE else ""
    head = rel.split(".")[0]
    for i, names in enumerate(LAYERS):
        if head in names:
            return i
    raise AssertionError(f"{module} is in no layer of tests/test_layers.py: add it to LAYERS")


def test_the_modules_import_each_other_without_a_circle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                circle = [*stack[stack.index(n) :], n]
                pytest.fail("import circle: " + " -> ".join(circle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_every_import_goes_down_the_layers():
    wrong = []
    for module in sorted(MODULES):
        for target, _, line in _imports(module, lazy=True):
            if _layer(target) > _layer(module):
                wrong.append(
                    f"{MODULES[module]}:{line}: {module} (layer {_layer(module)}) imports {target} "
                    f"(layer {_layer(target)})"
                )
    assert not wrong, "imports that go up the layers:\n" + "\n".join(wrong)


def _function_level_imports(path: str) -> list[tuple[int, str, str]]:
    tree = ast.parse(open(path).read())
    lines = open(path).read().splitlines()
    top = {id(node) for node in tree.body}
    for node in tree.body:
        if isinstance(node, ast.If | ast.Try):
            top.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and id(node) not in top:
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            found.append((node.lineno, names[0], lines[node.lineno - 1]))
    return found


@pytest.mark.parametrize("folder", [PACKAGE, "recipes", "examples", "benchmarks"])
def test_functions_import_only_optional_extras_and_say_why(folder):
    wrong = []
    for base, _, files in os.walk(os.path.join(ROOT, folder)):
        for name in sorted(files):
            if not name.endswith(".py"):
                continue
            path = os.path.join(base, name)
            for line, module, text in _function_level_imports(path):
                allowed = any(module == a or module.startswith(a + ".") for a in LAZY_ALLOWED)
                reason = "# noqa: PLC0415 (" in text
                if not (allowed and reason):
                    wrong.append(f"{os.path.relpath(path, ROOT)}:{line}: {text.strip()}")
    assert not wrong, (
        f"imports inside functions (allowed: {list(LAZY_ALLOWED)}, each with '# noqa: PLC0415 (reason)'):\n"
        + "\n".join(wrong)
    )


def test_the_checks_find_what_they_look_for(tmp_path):
    """The checks above are not vacuous: they see the package's edges and a planted lazy import."""
    graph = _graph()
    assert (
        "torchrl_abs.robots.registry" in graph["torchrl_abs.morphology.body"]
        or "torchrl_abs.robots" in (graph["torchrl_abs.morphology.body"])
    )
    assert "torchrl_abs.morphology" in graph["torchrl_abs.envs.batched"]
    assert sum(len(v) for v in graph.values()) > 150
    planted = tmp_path / "m.py"
    planted.write_text("def f():\n    import json\n    import ray  # noqa: PLC0415 (optional)\n")
    assert [m for _, m, _ in _function_level_imports(str(planted))] == ["json", "ray"]
    lazy = "def f():\n    return importlib.import_module('torchrl_abs.attack.run'), importlib.import_module(x)\n"
    assert _lazy_imports(ast.parse(lazy)) == [("torchrl_abs.attack.run", 2)]
    # the command lines' lazy imports are seen, and checked against the layers
    seen = {(m, top) for m, top, _ in _imports("torchrl_abs.cli.attack", lazy=True)}
    assert ("torchrl_abs.attack.run", False) in seen


def test_every_name_of_the_layers_is_a_module_of_the_package():
    """The table is the map of the package: a name in it that no module has is a stale map."""
    heads = {m[len(PACKAGE) + 1 :].split(".")[0] for m in MODULES if m != PACKAGE} | {""}
    stale = [name for names in LAYERS for name in names if name not in heads]
    assert not stale, f"LAYERS names modules the package does not have: {stale}"


#: the longest function the package may hold (issue #48: a reader holds it in view)
MAX_FUNCTION_LINES = 120


def _long_functions(path: str, limit: int) -> list[tuple[str, int, int]]:
    tree = ast.parse(open(path).read())
    return [
        (node.name, node.lineno, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno + 1 > limit
    ]


def test_no_function_of_the_package_is_longer_than_a_reader_can_hold(tmp_path):
    planted = tmp_path / "m.py"
    planted.write_text("def f():\n" + "    x = 1\n" * MAX_FUNCTION_LINES + "\n\ndef g():\n    pass\n")
    assert [name for name, _, _ in _long_functions(str(planted), MAX_FUNCTION_LINES)] == ["f"]
    long = [
        f"{os.path.relpath(path, ROOT)}:{line}: {name}, {n} lines"
        for path in sorted(MODULES.values())
        for name, line, n in _long_functions(path, MAX_FUNCTION_LINES)
    ]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them into steps):\n" + "\n".join(long)
