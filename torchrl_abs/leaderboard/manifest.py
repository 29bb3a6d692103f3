"""The leaderboard's manifest: a YAML file of policies and the budget they are measured at, read and
checked whole before anything runs.

    >>> from torchrl_abs.leaderboard import manifest_from_dict
    >>> board = manifest_from_dict({"entries": [{"name": "Walker2d", "policy": "walker2d", "robot": "walker2d"}]})
    >>> board.entries[0].slug, board.settings.eps, board.settings.families
    ('walker2d', 0.05, ('mass', 'friction', 'latency'))

A manifest is a mapping of four keys (only ``entries`` is required):

- ``title``: the page's title;
- ``asset_roots``: the folders that third-party files lie under, each by name, with the
  environment variable that gives it by default (``env``), a default folder relative to the
  manifest (``path``) and where to get it (``get``); an entry names a file under one as
  ``{NAME}/...`` and the command line gives the folder (``--asset-root NAME=DIR``), so that a
  manifest works from any clone. ``{asset_root}/...`` is the entry's own ``asset_root``, as run
  folders record it (:data:`torchrl_abs.io.ASSET_ROOT`);
- ``budget``: :class:`BoardSettings`, the same for every entry (:data:`BUDGET_KEYS`);
- ``entries``: one :class:`BoardEntry` per policy (:data:`ENTRY_KEYS`): ``name`` and exactly one of
  ``policy`` (as the attack takes it: a shipped name, a policy file, ``torchscript:PATH``,
  ``onnx:PATH``, ``sb3:PATH``, with ``robot``) or ``contract`` (a deploy-contract file, or a shipped
  contract's name with ``asset_root`` the folder of its files).

Relative paths are the manifest folder's. Every mistake is a ``ValueError`` naming the entry, the
field and what it may be (an unknown key too), before anything is written. The module reads YAML
and files only: the command line checks a manifest before torch, TorchRL or MuJoCo load.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources

import yaml

from torchrl_abs.assets.policies import shipped_policies
from torchrl_abs.choices import ATTACKS, LATENCY, MISSING_MESHES, PHYSICS_FAMILIES, POLICY_PREFIXES, STRATEGIES
from torchrl_abs.io import ASSET_ROOT
from torchrl_abs.robustness.config import BUDGETS, RobustnessConfig
from torchrl_abs.seeds import ATTACK_MAX_SEED

__all__ = [
    "BUDGET_KEYS",
    "ENTRY_KEYS",
    "MANIFEST_KEYS",
    "TRAINED",
    "BoardEntry",
    "BoardSettings",
    "Manifest",
    "load_manifest",
    "manifest_from_dict",
    "manifest_of",
    "parse_asset_roots",
    "shipped_contracts",
    "slug",
]

#: the top-level keys of a manifest
MANIFEST_KEYS = ("title", "asset_roots", "budget", "entries")
#: the keys of a declared asset root
ROOT_KEYS = ("env", "path", "get")
#: where an entry's policy was trained: with this project (``torchrl-abs train``, ``adapt``), or with
#: another code base (Stable-Baselines3, legged_gym, Isaac Lab, MuJoCo Playground, ...)
TRAINED = ("here", "elsewhere")
#: what the diagnosis may attack, each family alone
DIAGNOSIS_FAMILIES = (*ATTACKS, *PHYSICS_FAMILIES, LATENCY)
#: a placeholder of an asset root in a path: ``{NAME}``
_PLACEHOLDER = re.compile(r"\{([A-Za-z_][A-Za-z0-9_-]*)\}")
_ASSET_ROOT_NAME = ASSET_ROOT.strip("{}")


def _help(text: str) -> dict:
    return {"help": text}


def _budget(text: str):
    return field(default=None, metadata=_help(text))


def shipped_contracts() -> tuple[str, ...]:
    """The names of the deploy contracts shipped with the package (the files of
    ``torchrl_abs/assets/contracts/``; :data:`torchrl_abs.robots.contract.SHIPPED_CONTRACTS`), read
    without MuJoCo."""
    files = resources.files("torchrl_abs.assets.contracts").iterdir()
    return tuple(sorted(p.name[: -len(".yaml")].replace("_", "-") for p in files if p.name.endswith(".yaml")))


def slug(name: str) -> str:
    """The folder of an entry under ``<out>/entries/``: its name in lower case, every run of other
    characters than letters and digits one ``-`` (``"Unitree H1-2"`` -> ``"unitree-h1-2"``)."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


@dataclass(frozen=True)
class BoardSettings:
    """The board's budget, the same for every entry: the robustness card's measures (the fields of
    :class:`~torchrl_abs.robustness.RobustnessConfig`, at one eps; budget fields left ``None``: the
    ``quick`` preset's, else the full one) and the diagnosis's ladder (each family alone at growing
    strength until it fells the policy; its attacks at the card's attack budget)."""

    attack: str = field(default="length", metadata=_help("what the card's attack changes (an entry may override it)"))
    eps: float = field(default=0.05, metadata=_help("the eps box of the card's attack: one number, the board's ε"))
    quick: bool = field(default=True, metadata=_help("the robustness protocol's quick budget for every measure"))
    pop_size: int | None = _budget("NP of the attacks")
    generations: int | None = _budget("generations of the attacks")
    episodes: int | None = _budget("M, episodes per fitness of the attacks")
    repeats: int | None = _budget("R of the attacks' final evaluation")
    clean_episodes: int | None = _budget("episodes on the nominal body")
    body_episodes: int | None = _budget("episodes on the reference's body and the worst vertex")
    vertex_episodes: int | None = _budget("episodes per vertex of the vertex check, 0: none")
    vertex_top: int | None = _budget("the worst vertices measured again")
    certify_bodies: int | None = _budget("uniform bodies of the certificate, 0: none")
    certify_episodes: int | None = _budget("episodes per body of the certificate")
    transfer_episodes: int | None = _budget("episodes of the strongest body in plain Gymnasium, 0: none")
    certify_threshold: float = field(default=0.5, metadata=_help("a certificate body fails below this share"))
    strategy: str = field(default="corners", metadata=_help("the attacks' search: corners or paper"))
    max_episode_steps: int = field(default=1000, metadata=_help("episode length, control steps"))
    seed: int = field(default=0, metadata=_help("seed of the attacks"))
    pictures: bool = field(default=True, metadata=_help("a picture of each strongest body"))
    diagnose: bool = field(default=True, metadata=_help("the diagnosis of every entry (an entry may turn it off)"))
    families: tuple[str, ...] = field(
        default=("mass", "friction", "latency"), metadata=_help("the diagnosis's families, each alone")
    )
    diagnosis_eps: tuple[float, ...] = field(
        default=(0.1, 0.3), metadata=_help("the diagnosis's strengths, tried in turn until a family fells the policy")
    )
    latencies: tuple[int, ...] = field(default=(1, 3), metadata=_help("the diagnosis's delays, control steps"))
    combined_eps: float | None = field(
        default=0.05, metadata=_help("every family at once at this eps (null: no such attack)")
    )
    fall_threshold: float = field(
        default=0.5, metadata=_help("a family fells the policy when this share of the held-out episodes fall")
    )
    diagnosis_pop_size: int | None = _budget("NP of the diagnosis's attacks (default: the card's)")
    diagnosis_generations: int | None = _budget("generations of the diagnosis's attacks (default: the card's)")
    diagnosis_episodes: int | None = _budget("M of the diagnosis's attacks (default: the card's)")
    diagnosis_repeats: int | None = _budget("R of the diagnosis's attacks (default: the card's)")

    def diagnosis_budget(self) -> dict[str, int]:
        """The diagnosis's own attack budget: the ``diagnosis_*`` settings given (the rest: the card's)."""
        return {
            name: getattr(self, f"diagnosis_{name}")
            for name in ("pop_size", "generations", "episodes", "repeats")
            if getattr(self, f"diagnosis_{name}") is not None
        }

    def __post_init__(self):
        for name in ("families", "diagnosis_eps", "latencies"):  # a list given in Python is kept as a tuple
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))

    def replace(self, **changes) -> BoardSettings:
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data, where: str = "budget") -> BoardSettings:
        """The settings of a manifest's ``budget`` block; ValueError naming the key."""
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ValueError(f"{where} must be a mapping of settings ({', '.join(BUDGET_KEYS)}), got {data!r}")
        _known_keys(where, data, BUDGET_KEYS, "a budget")
        values = dict(data)
        for name in ("families", "diagnosis_eps", "latencies"):
            if name in values:
                values[name] = _sequence(f"{where}: {name}", values[name])
        return cls(**values).checked(where)

    def checked(self, where: str = "budget") -> BoardSettings:
        """These settings, each value checked (ValueError naming ``where`` and the setting); pure."""
        try:
            self._check()
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
        return self

    def _check(self) -> None:
        if not isinstance(self.attack, str) or not self.attack:
            raise ValueError(f"attack must be a name such as {ATTACKS[0]!r} (an attack as --attack takes it)")
        if isinstance(self.eps, list | tuple):
            raise ValueError(f"eps is one number (the board ranks its entries at one ε), got {self.eps!r}")
        _check_fraction("eps", self.eps)
        for name in ("quick", "pictures", "diagnose"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        for name, lo in (("pop_size", 4), ("generations", 1), ("episodes", 1), ("repeats", 1)):
            for prefix in ("", "diagnosis_"):
                value = getattr(self, prefix + name)
                if value is not None:
                    _check_int(prefix + name, value, lo)
        _check_int("seed", self.seed, 0, ATTACK_MAX_SEED)
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {list(STRATEGIES)}, got {self.strategy!r}")
        self.robustness({"check": "walker2d"}).resolved()  # the protocol's own checks of its measures
        families = self.families
        if not families or len(set(families)) != len(families):
            raise ValueError(f"families must name each family once, at least one, got {list(families)}")
        for family in families:
            if family not in DIAGNOSIS_FAMILIES:
                raise ValueError(_not_one_of("families", family, DIAGNOSIS_FAMILIES))
        if not self.diagnosis_eps:
            raise ValueError("diagnosis_eps: give at least one strength")
        for e in self.diagnosis_eps:
            _check_fraction("diagnosis_eps", e)
        if LATENCY in families and not self.latencies:
            raise ValueError("latencies: give at least one delay for the latency family")
        for k in self.latencies:
            _check_int("latencies", k, 1)
        if self.combined_eps is not None:
            _check_fraction("combined_eps", self.combined_eps)
        t = self.fall_threshold
        if isinstance(t, bool) or not isinstance(t, int | float) or not 0 < t <= 1:
            raise ValueError(f"fall_threshold must be a number in (0, 1], got {t!r}")

    def robustness(self, policies: dict[str, str], **robot) -> RobustnessConfig:
        """The robustness protocol of ``policies`` at this budget (``robot``: the config's robot,
        register, asset_root, missing_meshes and attack, where an entry gives them)."""
        budget = {name: getattr(self, name) for name in BUDGETS}
        return RobustnessConfig(
            policies=dict(policies),
            attack=robot.pop("attack", None) or self.attack,
            eps=(self.eps,),
            quick=self.quick,
            certify_threshold=self.certify_threshold,
            strategy=self.strategy,
            pictures=self.pictures,
            max_episode_steps=self.max_episode_steps,
            seed=self.seed,
            **budget,
            **robot,
        )

    def recorded(self, *, diagnose: bool) -> dict:
        """The settings an entry's measures depend on (the diagnosis's with ``diagnose``)."""
        data = {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}
        data.pop("diagnose")
        if not diagnose:
            for name in _DIAGNOSIS_SETTINGS:
                data.pop(name)
        return data


#: the keys of a manifest's ``budget`` block: the fields of :class:`BoardSettings`
BUDGET_KEYS = tuple(f.name for f in dataclasses.fields(BoardSettings))
_DIAGNOSIS_SETTINGS = (
    "families",
    "diagnosis_eps",
    "latencies",
    "combined_eps",
    "fall_threshold",
    "diagnosis_pop_size",
    "diagnosis_generations",
    "diagnosis_episodes",
    "diagnosis_repeats",
)


@dataclass(frozen=True)
class BoardEntry:
    """One policy of the board: its display ``name`` and exactly one of ``policy`` (with ``robot``)
    or ``contract``; ``asset_root`` the folder of a robot read from its files (h1, h1-2, g1: a clone
    of unitree_rl_gym; a shipped contract's files); ``attack`` overrides the board's; ``diagnose``
    ``False`` leaves its diagnosis out; ``source``, ``license`` and ``trained`` (:data:`TRAINED`) are
    shown on the page. Paths are as the manifest gives them once its roots are expanded (absolute);
    ``written`` keeps the entry as written, the key of its cache."""

    name: str
    policy: str | None = None
    contract: str | None = None
    robot: str | None = None
    asset_root: str | None = None
    missing_meshes: str = "error"
    register: tuple[str, ...] = ()
    attack: str | None = None
    diagnose: bool | None = None
    source: str | None = None
    license: str | None = None
    trained: str | None = None
    written: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        if isinstance(self.register, list):  # a list given in Python is kept as a tuple
            object.__setattr__(self, "register", tuple(self.register))

    @property
    def slug(self) -> str:
        """The entry's folder under ``<out>/entries/`` (:func:`slug`)."""
        return slug(self.name)

    def recorded(self) -> dict:
        """What the entry's measures depend on, as the manifest writes it (its roots unexpanded)."""
        given = self.written or {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in given.items() if k in _MEASURED}

    def checked(self, where: str) -> BoardEntry:
        """The entry, each field checked (ValueError naming ``where`` and the field); pure."""
        try:
            self._check()
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
        return self

    def _check(self) -> None:
        if not isinstance(self.name, str) or not slug(self.name):
            raise ValueError(f"name must be a text with a letter or a digit, got {self.name!r}")
        if (self.policy is None) == (self.contract is None):
            both = "both" if self.policy is not None else "neither"
            raise ValueError(f"give exactly one of policy (with robot) or contract, got {both}")
        for name in ("policy", "contract", "robot", "asset_root", "attack", "source", "license"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or not value):
                raise ValueError(f"{name} must be a text, got {value!r}")
        if self.policy is not None and self.robot is None:
            raise ValueError("robot: a policy entry names its robot (walker2d, h1, ...)")
        if self.contract is not None and self.robot is not None:
            raise ValueError("robot: a contract entry's robot is the contract's name; leave robot out")
        if self.missing_meshes not in MISSING_MESHES:
            raise ValueError(_not_one_of("missing_meshes", self.missing_meshes, MISSING_MESHES))
        if not isinstance(self.register, tuple) or not all(isinstance(m, str) and m for m in self.register):
            raise ValueError(f"register must be a list of module names, got {self.register!r}")
        if self.diagnose is not None and not isinstance(self.diagnose, bool):
            raise ValueError(f"diagnose must be true or false, got {self.diagnose!r}")
        if self.trained is not None and self.trained not in TRAINED:
            raise ValueError(_not_one_of("trained", self.trained, TRAINED))


#: the keys of an entry: the fields of :class:`BoardEntry`
ENTRY_KEYS = tuple(f.name for f in dataclasses.fields(BoardEntry) if f.name != "written")
#: the fields an entry's measures depend on (the others are shown on the page only)
_MEASURED = ("policy", "contract", "robot", "asset_root", "missing_meshes", "register", "attack", "diagnose")


@dataclass(frozen=True)
class Manifest:
    """A checked manifest: the page's ``title``, the budget (``settings``), the ``entries`` in the
    manifest's order, the file it was read from (``path``; ``None``: made in Python), the asset
    roots its entries use (``roots``, name -> folder) and the entries left out for want of a root
    (``skipped``: ``(name, why)``)."""

    entries: tuple[BoardEntry, ...]
    settings: BoardSettings = BoardSettings()
    title: str = "Robustness leaderboard"
    path: str | None = None
    roots: dict[str, str] = field(default_factory=dict)
    skipped: tuple[tuple[str, str], ...] = ()


def load_manifest(
    path: str | os.PathLike, asset_roots: Mapping[str, str] | None = None, *, skip_missing: bool = False
) -> Manifest:
    """The manifest of the YAML file ``path`` (read with ``yaml.safe_load``), checked whole.

    Args:
        path: the manifest; its relative paths are its folder's.
        asset_roots: the folders of its declared roots, name -> folder (``--asset-root NAME=DIR``);
            a root not given is its ``env`` variable's folder, else its ``path``.
        skip_missing: an entry under a root that has no folder is left out (named in ``skipped``)
            instead of refused.
    """
    path = os.path.abspath(os.path.expanduser(os.fspath(path)))
    if not os.path.isfile(path):
        raise ValueError(f"manifest: no file {path}")
    with open(path) as f:
        try:
            data = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise ValueError(f"manifest {path}: not YAML ({e})") from None
    try:
        return manifest_from_dict(data, os.path.dirname(path), asset_roots, skip_missing=skip_missing, path=path)
    except ValueError as e:
        raise ValueError(f"manifest {path}: {e}") from None


def manifest_from_dict(
    data,
    folder: str | os.PathLike | None = None,
    asset_roots: Mapping[str, str] | None = None,
    *,
    skip_missing: bool = False,
    path: str | None = None,
) -> Manifest:
    """The manifest of the mapping ``data`` (what :func:`load_manifest` reads), its relative paths
    ``folder``'s (default: the working directory)."""
    folder = os.path.abspath(os.fspath(folder or os.getcwd()))
    if not isinstance(data, Mapping):
        raise ValueError(f"must be a mapping of {', '.join(MANIFEST_KEYS)}, got {type(data).__name__}")
    _known_keys("manifest", data, MANIFEST_KEYS, "a manifest")
    title = data.get("title", Manifest.title)
    if not isinstance(title, str) or not title:
        raise ValueError(f"title must be a text, got {title!r}")
    roots = _roots(data.get("asset_roots"), folder, asset_roots)
    settings = BoardSettings.from_dict(data.get("budget"))
    items = data.get("entries")
    if not isinstance(items, list) or not items:
        raise ValueError("entries must be a list of entries, at least one")
    entries, skipped, seen = [], [], {}
    for i, item in enumerate(items):
        where = f"entries[{i}]"
        if isinstance(item, Mapping) and isinstance(item.get("name"), str):
            where += f" ({item['name']})"
        entry, missing = _entry(item, where, folder, roots)
        if entry.slug in seen:
            same = "" if seen[entry.slug] == entry.name else f" (as {seen[entry.slug]!r}: the same folder)"
            raise ValueError(f"{where}: name: {entry.name!r} is given twice{same}; each entry has a name of its own")
        seen[entry.slug] = entry.name
        if missing is not None and not skip_missing:
            raise ValueError(f"{where}: {missing}")
        if missing is not None:
            skipped.append((entry.name, missing))
            continue
        entries.append(entry)
    if not entries:
        raise ValueError("every entry lies under an asset root without a folder: " + "; ".join(w for _, w in skipped))
    used = {name: root.folder for name, root in roots.items() if root.folder is not None}
    return Manifest(tuple(entries), settings, title, path, used, tuple(skipped))


def manifest_of(entries, settings: BoardSettings | None = None, *, title: str = Manifest.title) -> Manifest:
    """The manifest of :class:`BoardEntry` objects made in Python (their relative paths the working
    directory's, ``{asset_root}`` their own ``asset_root``), each checked as a manifest's entry."""
    entries = list(entries)
    if not entries or not all(isinstance(e, BoardEntry) for e in entries):
        raise ValueError("entries must be BoardEntry objects, at least one")
    settings = (settings or BoardSettings()).checked()
    resolved, seen = [], set()
    for i, entry in enumerate(entries):
        where = f"entries[{i}] ({entry.name})"
        entry.checked(where)
        if entry.slug in seen:
            raise ValueError(f"{where}: name: {entry.name!r} is given twice; each entry has a name of its own")
        seen.add(entry.slug)
        try:
            resolved.append(_resolve_paths(entry, os.getcwd(), {}))
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
    return Manifest(tuple(resolved), settings, title)


def parse_asset_roots(items) -> dict[str, str]:
    """``NAME=DIR`` items (the command line's ``--asset-root``) as ``{name: folder}``."""
    roots = {}
    for item in items or ():
        name, sep, folder = item.partition("=")
        if not sep or not name or not folder:
            raise ValueError(f"asset-root must be NAME=DIR (a root the manifest declares), got {item!r}")
        if name in roots:
            raise ValueError(f"asset-root: {name!r} is given twice")
        roots[name] = folder
    return roots


# ---------------------------------------------------------------------------------------------- pieces
@dataclass(frozen=True)
class _Root:
    """A declared asset root: its folder (``None``: none given, none in its variable, no default)
    and how to give it, for the message of an entry under it."""

    folder: str | None
    how: str


def _roots(declared, folder: str, given: Mapping[str, str] | None) -> dict[str, _Root]:
    """Each declared root, by name."""
    declared = {} if declared is None else declared
    if not isinstance(declared, Mapping):
        raise ValueError(f"asset_roots must be a mapping of NAME: {{env, path, get}}, got {declared!r}")
    given = dict(given or {})
    for name in given:
        if name not in declared:
            raise ValueError(_not_one_of("asset-root", name, declared) + ": declare it under asset_roots")
    roots = {}
    for name, spec in declared.items():
        where = f"asset_roots.{name}"
        if not isinstance(name, str) or not _PLACEHOLDER.fullmatch("{" + name + "}") or name == _ASSET_ROOT_NAME:
            raise ValueError(f"{where}: a root's name is letters, digits, - and _ (not asset_root)")
        spec = {} if spec is None else spec
        if not isinstance(spec, Mapping):
            raise ValueError(f"{where} must be a mapping of {', '.join(ROOT_KEYS)}, got {spec!r}")
        _known_keys(where, spec, ROOT_KEYS, "a root")
        env, default = spec.get("env"), spec.get("path")
        root = given.get(name) or (os.environ.get(env) if env else None)
        if root is None and default is not None:
            root = os.path.join(folder, os.path.expanduser(default))
        if root is not None:
            root = os.path.abspath(os.path.expanduser(root))
            if not os.path.isdir(root):
                source = "--asset-root" if name in given else (f"${env}" if os.environ.get(env or "") else "its path")
                raise ValueError(f"{where}: {root} ({source}) is not a folder")
        how = " or ".join([f"pass --asset-root {name}=DIR"] + ([f"set ${env}"] if env else []))
        roots[name] = _Root(root, how + (f" ({spec['get']})" if spec.get("get") else ""))
    return roots


def _entry(item, where: str, folder: str, roots: dict) -> tuple[BoardEntry, str | None]:
    """The entry of one item of ``entries`` and, when it lies under a root without a folder, why."""
    if not isinstance(item, Mapping):
        raise ValueError(f"{where} must be a mapping of {', '.join(ENTRY_KEYS)}, got {item!r}")
    _known_keys(where, item, ENTRY_KEYS, "an entry")
    values = dict(item)
    if "register" in values:
        values["register"] = _sequence(f"{where}: register", values["register"])
    if "name" not in values:
        raise ValueError(f"{where}: name is required (the policy's name on the page)")
    entry = BoardEntry(**values, written=dict(item)).checked(where)
    try:
        return _resolve_paths(entry, folder, roots), None
    except _MissingRoot as e:
        return entry, str(e)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


class _MissingRoot(ValueError):
    """An entry names a declared root that has no folder."""


def _expand(field_name: str, text: str | None, roots: dict, own: str | None) -> str | None:
    """``text`` with its ``{NAME}`` roots (and ``{asset_root}``: ``own``) as their folders."""
    if text is None:
        return None

    def folder_of(m: re.Match) -> str:
        name = m.group(1)
        if name == _ASSET_ROOT_NAME:
            if own is None:
                raise ValueError(f"{field_name}: {text!r} names {ASSET_ROOT}, the entry's asset_root: give one")
            return own
        if name not in roots:
            raise ValueError(
                f"{field_name}: {{{name}}} is not a declared asset root ({_listing(roots)}): declare it under "
                f"asset_roots (env, path, get)"
            )
        if roots[name].folder is None:
            raise _MissingRoot(
                f"{field_name}: {text!r} lies under the asset root {name!r}, which has no folder: {roots[name].how}"
            )
        return roots[name].folder

    return _PLACEHOLDER.sub(folder_of, text)


def _resolve_paths(entry: BoardEntry, folder: str, roots: dict) -> BoardEntry:
    """The entry with its roots expanded and its relative paths made the manifest folder's."""
    asset_root = _expand("asset_root", entry.asset_root, roots, None)
    if asset_root is not None:
        asset_root = _absolute(asset_root, folder)
        if not os.path.exists(asset_root):
            raise ValueError(f"asset_root: no folder or file {asset_root}")
    policy = _expand("policy", entry.policy, roots, asset_root)
    contract = _expand("contract", entry.contract, roots, asset_root)
    if policy is not None:
        policy = _policy_file(policy, folder)
    if contract is not None:
        contract = _contract(contract, folder, asset_root)
    return dataclasses.replace(entry, policy=policy, contract=contract, asset_root=asset_root)


def _absolute(path: str, folder: str) -> str:
    return os.path.normpath(os.path.join(folder, os.path.expanduser(path)))


def _policy_file(spec: str, folder: str) -> str:
    """A policy spec with its files made absolute (relative: the manifest folder's) and checked to
    exist; a shipped policy's name stays a name."""
    prefix, rest = "", spec
    for kind in POLICY_PREFIXES:
        if spec.startswith(kind + ":"):
            prefix, rest = kind + ":", spec[len(kind) + 1 :]
    path, sep, query = rest.partition("?")
    if not prefix and not sep and path in shipped_policies():
        return spec
    path = _absolute(path, folder)
    if not os.path.exists(path):
        raise ValueError(
            f"policy: no file {path} (a policy is a shipped name, one of {sorted(shipped_policies())}, or a file; "
            "relative paths are the manifest folder's)"
        )
    options = []
    for item in query.split("&") if query else []:
        key, eq, value = item.partition("=")
        if key == "vecnormalize" and eq:
            value = _absolute(value, folder)
            if not os.path.isfile(value):
                raise ValueError(f"policy: no file {value} (vecnormalize)")
        options.append(f"{key}{eq}{value}")
    return prefix + path + ("?" + "&".join(options) if options else "")


def _contract(value: str, folder: str, asset_root: str | None) -> str:
    """A shipped contract's name (its files in ``asset_root``), or a contract file made absolute."""
    if value in shipped_contracts():
        if asset_root is None or not os.path.isdir(asset_root):
            raise ValueError(f"asset_root: the shipped contract {value!r} is read against the folder of its files")
        return value
    path = _absolute(value, folder)
    if not path.endswith((".yaml", ".yml")):
        raise ValueError(
            f"contract must be a contract file (.yaml) or one of {list(shipped_contracts())}, got {value!r}"
        )
    if not os.path.isfile(path):
        raise ValueError(f"contract: no file {path} (relative paths are the manifest folder's)")
    if asset_root is not None:
        raise ValueError("asset_root is for a shipped contract; a contract file names its files relative to itself")
    return path


def _known_keys(where: str, data: Mapping, allowed, what: str) -> None:
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"{where}: unknown key {key!r}{hint}; the keys of {what}: {list(allowed)}")


def _sequence(where: str, value) -> tuple:
    if isinstance(value, str) or not isinstance(value, list | tuple):
        raise ValueError(f"{where} must be a list, got {value!r}")
    return tuple(value)


def _not_one_of(what: str, value, known) -> str:
    close = difflib.get_close_matches(value, list(known), n=1) if isinstance(value, str) else []
    return f"{what} must be one of {list(known)}, got {value!r}" + (f" (did you mean {close[0]!r}?)" if close else "")


def _listing(roots: dict) -> str:
    return f"the manifest declares {sorted(roots)}" if roots else "the manifest declares none"


def _check_fraction(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or not 0 < value < 1:
        raise ValueError(f"{name} must be a number in (0, 1), got {value!r}")


def _check_int(name: str, value, lo: int, hi: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        bound = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
