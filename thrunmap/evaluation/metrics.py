"""Scores of probabilistic occupancy against ground truth: cross-entropy, AUC, accuracy."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["accuracy", "auc", "cross_entropy"]

_EPS = 1e-6


def cross_entropy(p: NDArray[np.floating], y: NDArray[np.floating]) -> float:
    """Return the mean binary cross-entropy of probabilities ``p`` for targets ``y``.

    Parameters
    ----------
    p : ndarray of float
        Predicted probabilities, any shape; clipped into [1e-6, 1 - 1e-6].
    y : ndarray of float
        Targets in [0, 1] (soft targets allowed), the shape of `p`.

    Returns
    -------
    float
        Mean cross-entropy, nats.
    """
    q = np.clip(np.asarray(p, dtype=np.float64), _EPS, 1.0 - _EPS)
    t = np.asarray(y, dtype=np.float64)
    return float(np.mean(-(t * np.log(q) + (1.0 - t) * np.log1p(-q))))


def auc(p: NDArray[np.floating], y: NDArray[np.floating]) -> float:
    """Return the area under the ROC curve of scores ``p`` for binary targets ``y``.

    Ties count half.

    Parameters
    ----------
    p : ndarray of float
        Scores, any shape (higher: more likely positive).
    y : ndarray of float
        Targets, the shape of `p`; positive where above 0.5.

    Returns
    -------
    float
        AUC in [0, 1]; NaN when only one class is present.
    """
    from scipy.stats import rankdata  # scipy.stats takes a second to import: only here

    t = np.asarray(y) > 0.5
    n_pos, n_neg = int(t.sum()), int((~t).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(np.asarray(p, dtype=np.float64))
    return float((ranks[t].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def accuracy(p: NDArray[np.floating], y: NDArray[np.floating], *, threshold: float = 0.5) -> float:
    """Return the fraction of cells whose thresholded probability equals the binary target.

    Parameters
    ----------
    p : ndarray of float
        Predicted probabilities, any shape; positive where above `threshold`.
    y : ndarray of float
        Targets, the shape of `p`; positive where above 0.5.
    threshold : float
        Decision threshold on `p`.

    Returns
    -------
    float
        Accuracy in [0, 1].
    """
    return float(np.mean((np.asarray(p) > threshold) == (np.asarray(y) > 0.5)))
