"""The subpackages' lazy exports (torchrl_abs.lazy.attach): every public name resolves to the
object its table names, ``dir()`` lists it, and an unknown name raises AttributeError naming the
module, as a plain module's does."""

import importlib
import sys

import pytest

PACKAGES = ["torchrl_abs.attack", "torchrl_abs.robustness", "torchrl_abs.training", "torchrl_abs.leaderboard"]


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_is_its_modules_object(package):
    module = importlib.import_module(package)
    assert sorted(module.__all__) == sorted(module._LAZY)
    for name, where in module._LAZY.items():
        assert getattr(module, name) is getattr(importlib.import_module(f"{package}.{where}"), name)
        assert name in dir(module)


@pytest.mark.parametrize("package", PACKAGES)
def test_an_unknown_name_is_an_attribute_error(package):
    module = importlib.import_module(package)
    with pytest.raises(AttributeError, match=rf"module '{package}' has no attribute 'no_such_name'"):
        module.no_such_name  # noqa: B018
    assert not hasattr(module, "no_such_name")


def test_attach_imports_a_name_only_when_it_is_used(tmp_path, monkeypatch):
    pkg = tmp_path / "lazypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from torchrl_abs import lazy\n_LAZY = {'VALUE': 'heavy'}\n__all__ = ['VALUE']\n"
        "__getattr__, __dir__ = lazy.attach(__name__, _LAZY)\n"
    )
    (pkg / "heavy.py").write_text("VALUE = 42\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("lazypkg")
    assert "lazypkg.heavy" not in sys.modules
    assert "VALUE" in dir(module)
    assert module.VALUE == 42 and "lazypkg.heavy" in sys.modules


def test_the_package_root_also_finds_its_subpackages():
    import torchrl_abs

    for name, where in torchrl_abs._LAZY.items():
        assert getattr(torchrl_abs, name) is getattr(importlib.import_module(f"torchrl_abs.{where}"), name)
    assert torchrl_abs.robots is importlib.import_module("torchrl_abs.robots")
    with pytest.raises(AttributeError, match="module 'torchrl_abs' has no attribute 'no_such_subpackage'"):
        torchrl_abs.no_such_subpackage  # noqa: B018
