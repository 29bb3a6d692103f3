"""The robustness leaderboard: walking policies ranked by how much of their clean return they keep
on the strongest body found within ε, each with its robustness card and its sim2sim diagnosis.

    >>> from torchrl_abs.leaderboard import load_manifest, run_leaderboard
    >>> manifest = load_manifest("examples/leaderboard/manifest.yaml", skip_missing=True)  # doctest: +SKIP
    >>> board = run_leaderboard(manifest, "runs/board", progress=True)                    # doctest: +SKIP
    >>> print(board.page())                                                                # doctest: +SKIP

=====================  =====================================================================
:mod:`.manifest`       the manifest: :class:`BoardEntry`, :class:`BoardSettings`, :func:`load_manifest`
:mod:`.board`          :func:`run_leaderboard`, :func:`plan_leaderboard`, :class:`LeaderboardResult`
:mod:`.page`           ``leaderboard.md``, ``leaderboard.html``, ``share.png``; the cards' cells
=====================  =====================================================================

Its command line is ``torchrl-abs leaderboard MANIFEST --out DIR`` (:mod:`torchrl_abs.cli.leaderboard`).
"""

from torchrl_abs import lazy

#: where each name lives, imported on first use: the manifest (:mod:`.manifest`, what the command
#: line checks first) loads without TorchRL, torch or MuJoCo
_LAZY = {
    "BUDGET_KEYS": "manifest",
    "ENTRY_KEYS": "manifest",
    "MANIFEST_KEYS": "manifest",
    "TRAINED": "manifest",
    "BoardEntry": "manifest",
    "BoardSettings": "manifest",
    "Manifest": "manifest",
    "load_manifest": "manifest",
    "manifest_from_dict": "manifest",
    "manifest_of": "manifest",
    "parse_asset_roots": "manifest",
    "LEADERBOARD_KIND": "board",
    "EntryPlan": "board",
    "LeaderboardResult": "board",
    "plan_leaderboard": "board",
    "run_leaderboard": "board",
    "COLUMNS": "page",
    "certificate_text": "page",
    "html_page": "page",
    "markdown_page": "page",
    "plot_share": "page",
    "read_cards": "page",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy.attach(__name__, _LAZY)
