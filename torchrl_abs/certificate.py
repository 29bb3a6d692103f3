"""A bound from the other side: how much of the ε-box a policy survives, with an exact binomial bound.

An attack's strongest body bounds the worst-case return from above: the worst body within ε
is at most as good as it. It says nothing about the rest of the box. The certificate does:
N bodies drawn uniformly from the box, each played for M episodes on seeds no search used;
a body *fails* when its M-episode mean return is below ``threshold`` × the clean return. From
the k failures among N, the exact one-sided Clopper–Pearson bound says, with confidence
``1 - alpha``, what share of the box at least keeps ``threshold`` of the clean return:

    >>> from torchrl_abs.certificate import failure_upper_bound
    >>> round(1 - failure_upper_bound(0, 299, 0.95), 4)   # no failure among 299 bodies
    0.99

What the statement is: about a body drawn uniformly at random from the box and the M-episode
test (its mean return over M episodes with fresh seeds). What it is not: a proof for every body
in the box. The attack's corners are in the box and may fail; a set of such bodies whose
volume is below the bound's margin is invisible to it. Read the two together: the attack says
how bad the worst body found is, the certificate how rare bodies at least that bad are.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from torchrl_abs.seeds import CERTIFICATE_SEED_BASE, CERTIFICATE_SEED_STRIDE

__all__ = [
    "CERTIFICATE_SEED_BASE",
    "DEFAULT_BODIES",
    "certify",
    "failure_lower_bound",
    "failure_upper_bound",
]

#: N by default: with no failure among 299 bodies, at least 99% of the box passes at 95% confidence
DEFAULT_BODIES = 299


def _binom_cdf(k: int, n: int, p: float) -> float:
    """P(X <= k) for X ~ Binomial(n, p), summed in log space (exact to double precision)."""
    if p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 1.0 if k >= n else 0.0
    lp, lq = math.log(p), math.log1p(-p)
    terms = [
        math.lgamma(n + 1) - math.lgamma(i + 1) - math.lgamma(n - i + 1) + i * lp + (n - i) * lq for i in range(k + 1)
    ]
    top = max(terms)
    return min(1.0, math.exp(top) * math.fsum(math.exp(t - top) for t in terms))


def _check(failures: int, n: int, confidence: float) -> None:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(failures, bool) or not isinstance(failures, int) or not 0 <= failures <= n:
        raise ValueError(f"failures must be an integer in [0, {n}], got {failures!r}")
    if not (isinstance(confidence, float | int) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def failure_upper_bound(failures: int, n: int, confidence: float = 0.95) -> float:
    """The exact one-sided Clopper–Pearson upper bound on a failure probability: the p with
    P(X <= failures | n, p) = 1 - confidence (1 when every trial failed); equal to
    ``scipy.stats.beta.ppf(confidence, failures + 1, n - failures)``."""
    _check(failures, n, confidence)
    if failures == n:
        return 1.0
    alpha = 1.0 - confidence
    lo, hi = 0.0, 1.0
    for _ in range(200):  # bisection: the CDF falls with p
        mid = 0.5 * (lo + hi)
        if _binom_cdf(failures, n, mid) > alpha:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


def failure_lower_bound(failures: int, n: int, confidence: float = 0.95) -> float:
    """The exact one-sided Clopper–Pearson lower bound (0 with no failure): the p with
    P(X >= failures | n, p) = 1 - confidence; ``scipy.stats.beta.ppf(1 - confidence, failures, n - failures + 1)``."""
    _check(failures, n, confidence)
    if failures == 0:
        return 0.0
    return 1.0 - failure_upper_bound(n - failures, n, confidence)


def certify(
    evaluator,
    clean_return: float,
    *,
    bodies: int = DEFAULT_BODIES,
    episodes: int = 8,
    threshold: float = 0.5,
    confidence: float = 0.95,
    seed: int = 0,
    progress=None,
) -> dict:
    """The certificate over ``evaluator``'s ε-box (module docstring).

    Args:
        evaluator: an evaluator of the box (``evaluator.space``, ``evaluate(deltas, M, seeds=...)``).
        clean_return: the policy's mean return on the nominal body (the threshold's reference).
        bodies: N, bodies drawn uniformly from the box (from ``seed``).
        episodes: M, episodes per body (seeds of :data:`CERTIFICATE_SEED_BASE`, distinct per body).
        threshold: a body fails below ``threshold * clean_return`` (its M-episode mean).
        confidence: of the one-sided bound.
        seed: the bodies' and the episodes' seed.
        progress: ``progress(episodes_done)``.

    Returns a dict (JSON-ready): the settings, ``returns`` and ``fall_rates`` per body,
    ``quantiles`` of the body means, ``failures`` and ``share_below``, ``falling_bodies`` (a fall
    in more than half of the episodes) and ``share_falling``, the bounds ``keep_share_lower`` and
    ``no_fall_share_lower`` (at least this share of the box passes, at ``confidence``), the worst
    body sampled, and ``statement``, the result in words.
    """
    for name, value in (("bodies", bodies), ("episodes", episodes)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if not (isinstance(threshold, float | int) and 0.0 < threshold <= 1.0):
        raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
    if not (isinstance(clean_return, float | int) and math.isfinite(clean_return) and clean_return > 0):
        raise ValueError(f"clean_return must be a finite positive return, got {clean_return!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 100_000:
        raise ValueError(f"seed must be an integer in [0, 99999], got {seed!r}")
    _check(0, bodies, confidence)
    space = evaluator.space
    rng = np.random.default_rng(10_007 + seed)
    deltas = torch.as_tensor(space.sample(bodies, rng), dtype=torch.float64)
    base = CERTIFICATE_SEED_BASE + seed * CERTIFICATE_SEED_STRIDE
    seeds = base + torch.arange(bodies * episodes, dtype=torch.int64).reshape(bodies, episodes)
    out = evaluator.evaluate(deltas, episodes, seeds=seeds, progress=progress)
    means = out["return"].mean(-1).numpy().astype(float)
    falls = out["fell"].double().mean(-1).numpy()
    limit = threshold * float(clean_return)
    failures = int((means < limit).sum())
    falling = int((falls > 0.5).sum())
    keep = 1.0 - failure_upper_bound(failures, bodies, confidence)
    no_fall = 1.0 - failure_upper_bound(falling, bodies, confidence)
    worst = int(np.argmin(means))
    qs = (0.0, 0.01, 0.05, 0.10, 0.25, 0.50)
    quantiles = {f"q{round(100 * q):02d}": float(np.quantile(means, q)) for q in qs}
    statement = (
        f"With {100 * confidence:.0f}% confidence, at least {100 * keep:.1f}% of the ε = {space.eps:g} "
        f"{space.attack} box keeps ≥ {100 * threshold:.0f}% of the clean return ({limit:.4g}) in the "
        f"{episodes}-episode test, and at least {100 * no_fall:.1f}% falls in at most half of its episodes "
        f"({failures} and {falling} of {bodies} uniform bodies failed). A statement about a random body of "
        "the box, not about every body: the attack's bodies are in the box too."
    )
    return {
        "bodies": bodies,
        "episodes": episodes,
        "threshold": float(threshold),
        "confidence": float(confidence),
        "seed": seed,
        "clean_return": float(clean_return),
        "threshold_return": limit,
        "mean": float(means.mean()),
        "quantiles": quantiles,
        "failures": failures,
        "share_below": failures / bodies,
        "falling_bodies": falling,
        "share_falling": falling / bodies,
        "keep_share_lower": keep,
        "no_fall_share_lower": no_fall,
        "worst": {"delta": deltas[worst].tolist(), "return": float(means[worst]), "fall_rate": float(falls[worst])},
        "returns": means.tolist(),
        "fall_rates": falls.tolist(),
        "statement": statement,
    }
