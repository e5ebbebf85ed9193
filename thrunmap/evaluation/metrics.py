"""Scores of probabilistic occupancy against ground truth: cross-entropy, AUC, accuracy."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["accuracy", "auc", "cross_entropy"]

_EPS = 1e-6


def cross_entropy(p: NDArray[np.floating], y: NDArray[np.floating]) -> float:
    """Mean binary cross-entropy (nats) of probabilities ``p`` for targets ``y`` in [0, 1]."""
    q = np.clip(np.asarray(p, dtype=np.float64), _EPS, 1.0 - _EPS)
    t = np.asarray(y, dtype=np.float64)
    return float(np.mean(-(t * np.log(q) + (1.0 - t) * np.log1p(-q))))


def auc(p: NDArray[np.floating], y: NDArray[np.floating]) -> float:
    """Area under the ROC curve of scores ``p`` for binary targets ``y`` (ties count half);
    NaN when only one class is present."""
    from scipy.stats import rankdata  # scipy.stats takes a second to import: only here

    t = np.asarray(y) > 0.5
    n_pos, n_neg = int(t.sum()), int((~t).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(np.asarray(p, dtype=np.float64))
    return float((ranks[t].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def accuracy(p: NDArray[np.floating], y: NDArray[np.floating], *, threshold: float = 0.5) -> float:
    """Fraction of cells whose thresholded probability equals the binary target."""
    return float(np.mean((np.asarray(p) > threshold) == (np.asarray(y) > 0.5)))
