"""Training the sonar network for the maps it makes: the integrated-map objective.

A network trained scan by scan ([Thr98] section 2.1) gives P(occupied | one scan), calibrated
per scan. Bayesian integration then adds the log-odds of thousands of scans as if their errors
were independent. They are not: a robot driving along a corridor sees each cell of the wall's
C-space margin from hundreds of nearly equal poses, and where the four readings cannot tell the
margin from free space the scan-trained network says "probably free" (P about 0.3) every time.
The sum of those votes is a confident, wrong "free" along every wall seen at a slant; on map1
those cells carried 97 % of the map's cross-entropy.

The integrated-map objective trains the network on what it is used for. Simulated tours of the
training worlds are cut into, per sampled world cell, the network's inputs for every scan that
covers the cell; the loss is the binary cross-entropy of the *integrated* log-odds
``stride * sum_t e(z_t)`` against the cell's true C-space occupancy, where ``z_t`` is the
network's logit and ``e`` is the occupancy grid's evidence rule (probabilities clipped to
[p_clip, 1 - p_clip], nothing where ``|p - 0.5| < update_margin``; a smooth version of the margin
so it has a gradient). A per-scan term keeps the local maps meaningful: the per-scan
cross-entropy against the true occupancy where the scan could know the cell and 0.5 where the
cell is hidden behind a surface (the soft target of :mod:`thrunmap.sensing.training`). The
network learns to say little where one scan cannot tell, and to speak up where it can.

No library trains a per-cell model through a sum over observations, so the segment sums and
the loss are written here over torch's ``index_add_``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..geometry import Pose
from ..io.records import OdomRecord, Record, ScanRecord
from ..sim.raster import reachable_free, world_grid_spec
from ..sim.raycast import cast_rays
from ..sim.simulator import SimConfig, run_simulation
from ..sim.sonar import SonarModel
from ..sim.world import Obstacles, World
from .network import SonarNetwork, sonar_features

if TYPE_CHECKING:
    import torch

__all__ = [
    "P_CLIP",
    "UPDATE_MARGIN",
    "TourCells",
    "fine_tune_on_maps",
    "join_tours",
    "map_scores",
    "tour_cells",
    "visible",
]

# The occupancy grid's evidence rule (thrunmap.mapping.occupancy.OccupancyGrid's defaults; a
# test keeps them equal): local probabilities clipped to [P_CLIP, 1 - P_CLIP], and nothing
# counted within UPDATE_MARGIN of 0.5.
P_CLIP = 0.02
UPDATE_MARGIN = 0.15
_Z_CLIP = math.log((1.0 - P_CLIP) / P_CLIP)
_Z_MARGIN = math.log((0.5 + UPDATE_MARGIN) / (0.5 - UPDATE_MARGIN))
# Steepness (per unit of logit) of the smooth update margin used for the gradient.
_MARGIN_STEEPNESS = 8.0
_VISIBILITY_RAYS = 720


@dataclass(frozen=True)
class TourCells:
    """World cells of simulated tours and, per cell, the network's inputs from every scan.

    Attributes
    ----------
    cell : (N,) ndarray of int64
        The cell each observation belongs to, sorted (observations of a cell are contiguous).
    inputs : (N, 6) ndarray of float32
        The network's raw inputs (:func:`sonar_features`) of each observation.
    seen : (N,) ndarray of bool
        Whether that scan could know the cell (at most a robot radius behind the first
        surface in its direction).
    occupied : (C,) ndarray of bool
        Ground-truth C-space occupancy of the C cells.
    centres : (C, 2) ndarray of float64
        The cells' centres, metres, world frame.
    stride : int
        One scan in ``stride`` of each tour was kept; the integrated log-odds of a cell is
        ``stride`` times the sum over its kept observations.
    """

    cell: NDArray[np.int64]
    inputs: NDArray[np.float32]
    seen: NDArray[np.bool_]
    occupied: NDArray[np.bool_]
    centres: NDArray[np.float64]
    stride: int

    @property
    def offsets(self) -> NDArray[np.int64]:
        """(C + 1,) start of each cell's observations in :attr:`cell`, and the end."""
        return np.searchsorted(self.cell, np.arange(len(self.occupied) + 1)).astype(np.int64)


def _tour(world: World, config: SimConfig) -> tuple[list[ScanRecord], dict[float, Any]]:
    """Simulate one tour; return its sonar scans and the true pose by time."""
    records: list[Record] = []
    run_simulation(world, config, records.append)
    truth = {r.t: r.pose for r in records if isinstance(r, OdomRecord) and r.source == "truth"}
    scans = [r for r in records if isinstance(r, ScanRecord) and r.kind == "sonar"]
    return [s for s in scans if s.t in truth], truth


def tour_cells(
    world: World,
    sonar: SonarModel,
    config: SimConfig,
    rng: np.random.Generator,
    *,
    resolution: float = 0.15,
    cells: int = 3000,
    stride: int = 5,
) -> TourCells:
    """Simulate a tour of ``world`` and gather the observations of randomly drawn cells.

    Parameters
    ----------
    world : World
        The training world (its obstacles at time 0 are the ground truth).
    sonar : SonarModel
        The sonar ring the tour simulates (it replaces ``config.sonar``).
    config : SimConfig
        The tour's seed and settings.
    rng : numpy.random.Generator
        Draws the cells (advanced).
    resolution : float
        Cell size of the world grid the cells are drawn from, metres.
    cells : int
        Cells drawn, uniformly among those within the sonar's range of some scan's pose.
    stride : int
        Keep one scan in ``stride``.

    Returns
    -------
    TourCells
        The drawn cells' truth and observations.
    """
    scans, truth = _tour(world, replace(config, sonar=sonar))
    scans = scans[::stride]
    poses = np.array([[truth[s.t].x, truth[s.t].y, truth[s.t].theta] for s in scans])
    ranges = np.stack([s.ranges for s in scans]).astype(np.float32)
    spec = world_grid_spec(world, resolution)
    fine = world_grid_spec(world, 0.05)
    free = reachable_free(world, fine)
    xs, ys = spec.cell_centres()
    cx, cy = xs.ravel(), ys.ravel()
    visited = np.zeros(spec.shape, dtype=bool)
    rows, cols = spec.cells_from_points(poses[:, :2]).T
    inside = (rows >= 0) & (rows < spec.rows) & (cols >= 0) & (cols < spec.cols)
    visited[rows[inside], cols[inside]] = True
    reach = ndimage.distance_transform_edt(~visited) * resolution
    candidates = np.flatnonzero(reach.ravel() <= sonar.max_range)
    pick = np.sort(rng.choice(candidates, size=min(cells, len(candidates)), replace=False))
    px, py = cx[pick], cy[pick]
    occupied = ~fine.lookup(free, px, py, outside=False)
    obstacles = world.obstacles(0.0)
    ids, inputs, seen = [], [], []
    for t, (x, y, theta) in enumerate(poses):
        dx, dy = px - x, py - y
        distance = np.hypot(dx, dy)
        idx = np.flatnonzero(distance <= sonar.max_range)
        if len(idx) == 0:
            continue
        bearing = np.mod(np.arctan2(dy[idx], dx[idx]) - theta, 2 * math.pi)
        feats, _ = sonar_features(
            bearing, distance[idx], ranges[t : t + 1], count=sonar.count, max_range=sonar.max_range
        )
        ok = ~np.isnan(feats[0]).any(axis=1)  # the network says 0.5 there: no evidence
        known = visible(
            obstacles,
            Pose(float(x), float(y), float(theta)),
            bearing,
            distance[idx],
            max_range=sonar.max_range,
            radius=world.robot_radius,
        )
        ids.append(idx[ok])
        inputs.append(feats[0][ok])
        seen.append(known[ok])
    cell = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
    order = np.argsort(cell, kind="stable")
    return TourCells(
        cell=cell[order].astype(np.int64),
        inputs=(np.concatenate(inputs) if inputs else np.zeros((0, 6), np.float32))[order],
        seen=(np.concatenate(seen) if seen else np.zeros(0, dtype=bool))[order],
        occupied=occupied,
        centres=np.stack([px, py], axis=1),
        stride=stride,
    )


def visible(
    obstacles: Obstacles,
    pose: Pose,
    bearing: NDArray[np.float64],
    distance: NDArray[np.float64],
    *,
    max_range: float,
    radius: float,
) -> NDArray[np.bool_]:
    """Tell which cells a scan at ``pose`` could know: at most ``radius`` behind the first surface.

    The first surface in each cell's direction comes from 720 rays cast from the pose against
    the true obstacles, out to ``max_range`` plus 1 m.

    Parameters
    ----------
    obstacles : Obstacles
        The world's obstacles.
    pose : Pose
        The scan's pose, world frame.
    bearing, distance : (C,) ndarray of float64
        Each cell's direction from the heading (radians in [0, 2 pi)) and distance (metres).
    max_range : float
        The sensor's range, metres.
    radius : float
        The robot's radius, metres.

    Returns
    -------
    (C,) ndarray of bool
        Whether each cell is within ``radius`` behind the first surface, or before it.
    """
    step = 2 * math.pi / _VISIBILITY_RAYS
    hit, _ = cast_rays(
        obstacles,
        np.repeat([[pose.x, pose.y]], _VISIBILITY_RAYS, axis=0),
        pose.theta + np.arange(_VISIBILITY_RAYS, dtype=np.float64) * step,
        max_range=max_range + 1.0,
    )
    ray = np.rint(bearing / step).astype(np.int64) % _VISIBILITY_RAYS
    return np.asarray(distance <= hit[ray] + radius)


def join_tours(sets: Sequence[TourCells]) -> TourCells:
    """Join tours into one set (cell numbers offset, so every tour keeps its own cells).

    Parameters
    ----------
    sets : sequence of TourCells
        Tours gathered with the same stride.

    Returns
    -------
    TourCells
        All their cells and observations.
    """
    base = np.cumsum([0] + [len(s.occupied) for s in sets])
    return TourCells(
        cell=np.concatenate([s.cell + b for s, b in zip(sets, base, strict=False)]),
        inputs=np.concatenate([s.inputs for s in sets]),
        seen=np.concatenate([s.seen for s in sets]),
        occupied=np.concatenate([s.occupied for s in sets]),
        centres=np.concatenate([s.centres for s in sets]),
        stride=sets[0].stride,
    )


def map_scores(model: SonarNetwork, cells: TourCells) -> dict[str, float]:
    """Score the maps a model's local maps integrate to, on tour cells.

    The exact evidence rule of the occupancy grid (clip, then nothing within the update
    margin of 0.5), summed per cell without decay.

    Parameters
    ----------
    model : SonarNetwork
        The network.
    cells : TourCells
        Cells and their observations.

    Returns
    -------
    dict of str to float
        ``cross_entropy`` (nats), ``accuracy`` and ``auc`` of the integrated maps over the
        cells some observation said something of (the grid's explored cells), and ``cells``,
        their number.
    """
    from ..evaluation.metrics import accuracy, auc, cross_entropy

    p = np.clip(model.predict(cells.inputs).astype(np.float64), P_CLIP, 1.0 - P_CLIP)
    z = np.log(p / (1.0 - p))
    z[np.abs(p - 0.5) < UPDATE_MARGIN] = 0.0
    n = len(cells.occupied)
    total = np.bincount(cells.cell, weights=z, minlength=n) * cells.stride
    # Explored as the occupancy grid counts it: some observation said something.
    has = np.bincount(cells.cell, weights=(z != 0.0).astype(np.float64), minlength=n) > 0
    prob = 1.0 / (1.0 + np.exp(-np.clip(total[has], -700.0, 700.0)))
    y = cells.occupied[has].astype(np.float64)
    return {
        "cross_entropy": cross_entropy(prob, y),
        "accuracy": accuracy(prob, y),
        "auc": auc(prob, y),
        "cells": float(has.sum()),
    }


def _losses(
    net: torch.nn.Module,
    cells: TourCells,
    offsets: NDArray[np.int64],
    mean: NDArray[np.float32],
    std: NDArray[np.float32],
    c0: int,
    c1: int,
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """Map and per-scan losses of cells ``c0 .. c1 - 1``, and how many of them were observed."""
    import torch

    r0, r1 = int(offsets[c0]), int(offsets[c1])
    x = torch.from_numpy((cells.inputs[r0:r1] - mean) / std)
    segment = torch.from_numpy(cells.cell[r0:r1] - c0)
    y = torch.from_numpy(cells.occupied[c0:c1].astype(np.float32))
    z = net(x)[:, 0]
    clipped = torch.clamp(z, -_Z_CLIP, _Z_CLIP)
    evidence = clipped * torch.sigmoid(_MARGIN_STEEPNESS * (clipped.abs() - _Z_MARGIN))
    total = torch.zeros(c1 - c0).index_add_(0, segment, evidence) * cells.stride
    observed = torch.from_numpy(np.diff(offsets[c0 : c1 + 1]) > 0)
    bce = torch.nn.functional.binary_cross_entropy_with_logits
    map_loss = bce(total[observed], y[observed])
    target = torch.where(torch.from_numpy(cells.seen[r0:r1]), y[segment], torch.full_like(z, 0.5))
    scan_loss = bce(z, target)
    return map_loss, scan_loss, int(observed.sum())


def fine_tune_on_maps(
    net: torch.nn.Module,
    mean: NDArray[np.float32],
    std: NDArray[np.float32],
    train: TourCells,
    validation: TourCells,
    rng: np.random.Generator,
    *,
    epochs: int = 20,
    learning_rate: float = 1e-3,
    batch_cells: int = 256,
    scan_weight: float = 1.0,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, float]]:
    """Train ``net`` in place on the integrated-map objective; keep the best validation weights.

    Adam with a cosine learning-rate schedule; batches of ``batch_cells`` consecutive cells
    (one tour's), in an order drawn per epoch from ``rng``.

    Parameters
    ----------
    net : torch.nn.Module
        The MLP (raw logits out), usually trained scan by scan first.
    mean, std : (6,) ndarray of float32
        The input normalisation.
    train, validation : TourCells
        Tour cells to train on and to choose the epoch by.
    rng : numpy.random.Generator
        Orders the batches.
    epochs : int
        Passes over the training cells.
    learning_rate : float
        Adam's starting learning rate.
    batch_cells : int
        Cells per gradient step.
    scan_weight : float
        Weight of the per-scan term.
    progress : callable or None
        Called with the epoch just done.

    Returns
    -------
    list of dict
        Per epoch: ``epoch``, ``train_map_loss``, ``train_scan_loss``, ``validation_map_loss``
        (cross-entropy of the integrated maps, nats).
    """
    import torch

    optimiser = torch.optim.Adam(net.parameters(), lr=learning_rate)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, T_max=epochs)
    train_offsets, val_offsets = train.offsets, validation.offsets
    starts = np.arange(0, len(train.occupied), batch_cells)
    history: list[dict[str, float]] = []

    def validation_loss() -> float:
        net.eval()
        total = observed = 0.0
        with torch.no_grad():
            for c0 in range(0, len(validation.occupied), 4096):
                c1 = min(len(validation.occupied), c0 + 4096)
                loss, _, n = _losses(net, validation, val_offsets, mean, std, c0, c1)
                if n:
                    total += float(loss) * n
                    observed += n
        net.train()
        return total / max(observed, 1.0)

    best = (validation_loss(), 0, [p.detach().clone() for p in net.parameters()])
    for epoch in range(1, epochs + 1):
        map_sum = scan_sum = 0.0
        steps = 0
        for c0 in rng.permutation(starts):
            c1 = min(len(train.occupied), int(c0) + batch_cells)
            map_loss, scan_loss, n = _losses(net, train, train_offsets, mean, std, int(c0), c1)
            if n == 0:
                continue
            optimiser.zero_grad()
            (map_loss + scan_weight * scan_loss).backward()  # type: ignore[no-untyped-call]
            optimiser.step()
            map_sum += map_loss.item()
            scan_sum += scan_loss.item()
            steps += 1
        schedule.step()
        val = validation_loss()
        history.append(
            {
                "epoch": float(epoch),
                "train_map_loss": map_sum / max(steps, 1),
                "train_scan_loss": scan_sum / max(steps, 1),
                "validation_map_loss": val,
            }
        )
        if val < best[0]:
            best = (val, epoch, [p.detach().clone() for p in net.parameters()])
        if progress is not None:
            progress(epoch)
    with torch.no_grad():
        for p, saved in zip(net.parameters(), best[2], strict=True):
            p.copy_(saved)
    return history
