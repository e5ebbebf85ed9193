"""Training and evaluating sonar interpretations with simulated scans in known worlds.

Examples come from the simulator ([Thr98] section 2.1): robot poses drawn in the free
configuration space of procedural office worlds, a simulated scan at each, and for every cell
of the local grid within range the network's inputs with a target from ground truth.

Target of a cell: its C-space occupancy (1 unless the robot can reach and stand at the cell's
centre) where the scan could have told it, i.e. where the cell lies no more than a robot radius
behind the first surface in its direction; 0.5 (a soft label) for cells hidden further behind
a surface. So the network learns to say "don't know" behind walls instead of guessing from the
share of free space in other rooms. Scores (cross-entropy, AUC, accuracy) are taken on the
cells with a definite target.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..evaluation.metrics import accuracy, auc, cross_entropy
from ..geometry import Pose
from ..sim.raster import reachable_free, world_grid_spec
from ..sim.simulator import SimConfig
from ..sim.sonar import SonarModel, simulate_sonar
from ..sim.world import World
from ..sim.worlds import load_world
from .local_grid import Interpreter, LocalGrid
from .map_objective import (
    TourCells,
    fine_tune_on_maps,
    join_tours,
    map_scores,
    tour_cells,
    visible,
)
from .network import SonarNetwork, sonar_features

__all__ = [
    "EVALUATION_WORLDS",
    "OBJECTIVES",
    "ScanSet",
    "TrainConfig",
    "evaluate_interpreters",
    "sample_scans",
    "train_network",
]

# Worlds the network is judged on and never trained on.
EVALUATION_WORLDS = ("map1", "map2", "map3", "loop", "campus", "door")
OBJECTIVES = ("map", "scan")


@dataclass(frozen=True)
class ScanSet:
    """Simulated scans with the ground truth of their local grids.

    Attributes
    ----------
    ranges : (S, count) ndarray of float32
        The S simulated sonar scans, metres.
    occupied : (S, C) ndarray of bool
        Ground-truth C-space occupancy of the grid's C in-range cells, per scan.
    seen : (S, C) ndarray of bool
        Whether the scan could know it: the cell lies at most a robot radius behind the first
        surface in its direction.
    poses : (S, 3) ndarray of float64
        The robot pose of each scan, x and y in metres and theta in radians, world frame.
    grid : LocalGrid
        The local grid the cells belong to.
    """

    ranges: NDArray[np.float32]
    occupied: NDArray[np.bool_]
    seen: NDArray[np.bool_]
    poses: NDArray[np.float64]
    grid: LocalGrid

    def targets(self, hidden: str) -> NDArray[np.float32]:
        """Return the training targets: the occupancy where seen; behind surfaces by ``hidden``.

        Parameters
        ----------
        hidden : str
            The target of cells the scan could not know: "soft", 0.5; "true", their
            occupancy; "cautious", 1 where occupied and 0.5 where free (never free unseen).

        Returns
        -------
        (S, C) ndarray of float32
            Targets in [0, 1] per scan and in-range cell.
        """
        occ = self.occupied.astype(np.float32)
        if hidden == "true":
            return occ
        if hidden == "cautious":
            return np.where(self.seen | self.occupied, occ, np.float32(0.5))
        return np.where(self.seen, occ, np.float32(0.5))


def sample_scans(
    world: World,
    sonar: SonarModel,
    count: int,
    grid: LocalGrid,
    rng: np.random.Generator,
    *,
    truth_resolution: float = 0.05,
) -> ScanSet:
    """Simulate scans from poses drawn uniformly in the reachable free C-space of a world.

    The training and test examples of [Thr98] section 2.1.

    Parameters
    ----------
    world : World
        The simulated world.
    sonar : SonarModel
        The sonar ring simulated.
    count : int
        Scans to simulate.
    grid : LocalGrid
        The local grid whose in-range cells get ground truth.
    rng : numpy.random.Generator
        The source of the poses and the sonar noise (advanced).
    truth_resolution : float
        Cell size of the ground-truth raster, metres.

    Returns
    -------
    ScanSet
        ``count`` scans with their ground truth and poses (world frame).

    Raises
    ------
    ThrunmapError
        The world has no free space around its start.
    """
    spec = world_grid_spec(world, truth_resolution)
    free = reachable_free(world, spec)
    cells = np.flatnonzero(free)
    if len(cells) == 0:
        raise ThrunmapError(f"World '{world.name}' has no free space around its start to sample.")
    obstacles = world.obstacles(0.0)
    pick = rng.choice(cells, size=count)
    rows, cols = np.divmod(pick, spec.cols)
    jitter = rng.uniform(-0.5, 0.5, size=(count, 2)) * truth_resolution
    xs = spec.xs_of_cols(cols) + jitter[:, 0]
    ys = spec.ys_of_rows(rows) + jitter[:, 1]
    thetas = rng.uniform(-math.pi, math.pi, size=count)
    ranges = np.empty((count, sonar.count), dtype=np.float32)
    occupied_all = np.empty((count, len(grid.distance)), dtype=bool)
    seen_all = np.empty((count, len(grid.distance)), dtype=bool)
    for i in range(count):
        pose = Pose(float(xs[i]), float(ys[i]), float(thetas[i]))
        ranges[i] = simulate_sonar(sonar, obstacles, pose, rng)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        wx = pose.x + c * grid.x - s * grid.y
        wy = pose.y + s * grid.x + c * grid.y
        occupied = ~spec.lookup(free, wx, wy, outside=False)
        occupied_all[i] = occupied
        seen_all[i] = visible(
            obstacles,
            pose,
            grid.bearing,
            grid.distance,
            max_range=grid.max_range,
            radius=world.robot_radius,
        )
    poses = np.stack([xs, ys, thetas], axis=1)
    return ScanSet(ranges, occupied_all, seen_all, poses, grid)


def _examples(
    sets: Sequence[ScanSet],
    sonar: SonarModel,
    per_scan: int,
    rng: np.random.Generator,
    hidden: str,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Return inputs (N, 6) and targets (N,) for up to ``per_scan`` random cells per scan."""
    xs, ys = [], []
    for scan_set in sets:
        g = scan_set.grid
        targets = scan_set.targets(hidden)
        for i in range(len(scan_set.ranges)):
            idx = rng.choice(len(g.distance), size=min(per_scan, len(g.distance)), replace=False)
            x, _ = sonar_features(
                g.bearing[idx],
                g.distance[idx],
                scan_set.ranges[i : i + 1],
                count=sonar.count,
                max_range=sonar.max_range,
            )
            xs.append(x[0])
            ys.append(targets[i, idx])
    return np.concatenate(xs), np.concatenate(ys)


@dataclass(frozen=True)
class TrainConfig:
    """What ``thrunmap train-net`` trains on and how.

    Attributes
    ----------
    sonars : int
        Sonars in the simulated ring.
    train_seeds, validation_seeds : tuple of int
        Seeds of the procedural office worlds trained on and validated on.
    scans_per_world : int
        Training scans per world.
    cells_per_scan : int
        Cells drawn per scan as examples (training and validation).
    validation_scans_per_world : int
        Validation scans per world.
    hidden : tuple of int
        Widths of the hidden layers.
    epochs : int
        Most epochs to train.
    batch_size : int
        Examples per gradient step.
    learning_rate : float
        Adam's learning rate.
    patience : int
        Epochs without a better validation loss before training stops.
    resolution : float
        Cell size of the local grid, metres.
    seed : int
        The one source of randomness (data, shuffling, initial weights).
    test_worlds : tuple of str
        Named worlds the result is scored on; each one of :data:`EVALUATION_WORLDS`.
    test_scans_per_world : int
        Test scans per world.
    hidden_target : str
        Target of cells the scan could not know (:meth:`ScanSet.targets`): "soft", "true"
        or "cautious".
    objective : str
        "map": train scan by scan, then on the integrated maps of simulated tours
        (:mod:`thrunmap.sensing.map_objective`); "scan": scan by scan only, as [Thr98].
    tour_cells : int
        World cells drawn per tour for the map objective.
    tour_stride : int
        One scan in this many of each tour is kept for the map objective.
    map_epochs : int
        Epochs on the map objective (cosine learning-rate schedule; best validation kept).
    map_learning_rate : float
        Adam's starting learning rate on the map objective.
    map_batch_cells : int
        Cells per gradient step on the map objective.
    scan_weight : float
        Weight of the per-scan term in the map objective.

    Raises
    ------
    ThrunmapError
        A test world is not one of :data:`EVALUATION_WORLDS`, or the objective is unknown.
    """

    sonars: int = 24
    train_seeds: tuple[int, ...] = tuple(range(32))
    validation_seeds: tuple[int, ...] = tuple(range(1000, 1008))
    scans_per_world: int = 150
    cells_per_scan: int = 1500
    validation_scans_per_world: int = 60
    hidden: tuple[int, ...] = (32, 16)
    epochs: int = 60
    batch_size: int = 4096
    learning_rate: float = 1e-3
    patience: int = 6
    resolution: float = 0.15
    seed: int = 0
    test_worlds: tuple[str, ...] = ("map1", "map2", "map3")
    test_scans_per_world: int = 60
    hidden_target: str = "soft"
    objective: str = "map"
    tour_cells: int = 3000
    tour_stride: int = 5
    map_epochs: int = 20
    map_learning_rate: float = 1e-3
    map_batch_cells: int = 256
    scan_weight: float = 1.0

    def __post_init__(self) -> None:
        """Reject test worlds that are not evaluation worlds, and unknown objectives."""
        if self.objective not in OBJECTIVES:
            raise ThrunmapError(
                f"Unknown objective '{self.objective}'; use one of {', '.join(OBJECTIVES)}."
            )
        for name in ("tour_cells", "tour_stride", "map_epochs", "map_batch_cells"):
            if getattr(self, name) < 1:
                raise ThrunmapError(f"{name} must be at least 1, got {getattr(self, name)}.")
        if not (math.isfinite(self.map_learning_rate) and self.map_learning_rate > 0):
            raise ThrunmapError(f"map_learning_rate must be > 0, got {self.map_learning_rate}.")
        if not (math.isfinite(self.scan_weight) and self.scan_weight >= 0):
            raise ThrunmapError(f"scan_weight must be >= 0, got {self.scan_weight}.")
        bad = sorted(set(self.test_worlds) - set(EVALUATION_WORLDS))
        if bad:
            raise ThrunmapError(
                f"Test worlds must be evaluation worlds ({', '.join(EVALUATION_WORLDS)}); "
                f"got {', '.join(bad)}."
            )


@dataclass
class TrainReport:
    """What training did and how well the result interprets held-out scans.

    Attributes
    ----------
    config : dict
        The :class:`TrainConfig` as a dictionary.
    examples, validation_examples : int
        Training and validation examples (cells).
    epochs_run : int
        Epochs trained before stopping.
    best_epoch : int
        The epoch whose weights were kept (lowest validation loss).
    history : list of dict
        Per epoch: ``epoch``, ``train_loss`` and ``validation_loss`` (cross-entropy, nats).
    map_history : list of dict
        Per epoch of the map objective: ``epoch``, ``train_map_loss``, ``train_scan_loss``
        and ``validation_map_loss`` (empty for the scan objective).
    seconds : float
        Wall-clock time of the whole run, seconds.
    scores : dict
        Per evaluation set, per interpreter (``network``, ``classic``), the scores of
        :func:`evaluate_interpreters`.
    """

    config: dict[str, Any]
    examples: int = 0
    validation_examples: int = 0
    epochs_run: int = 0
    best_epoch: int = 0
    history: list[dict[str, float]] = field(default_factory=list)
    map_history: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0
    scores: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)

    def as_dict(self, *, seconds: bool = True) -> dict[str, Any]:
        """Return the report as plain, JSON-ready data.

        Parameters
        ----------
        seconds : bool
            Include the wall-clock time (left out of the report files, which must not
            change between identical runs).

        Returns
        -------
        dict
            ``dataclasses.asdict`` of the report.
        """
        data = asdict(self)
        if not seconds:
            del data["seconds"]
        return data

    def summary(self, *, seconds: bool = True) -> str:
        """Summarise the report for people.

        Parameters
        ----------
        seconds : bool
            Say how long the training took.

        Returns
        -------
        str
            One line on the training, then one line of scores per evaluation set.
        """
        took = f" in {self.seconds:.0f} s" if seconds else ""
        lines = [
            f"trained on {self.examples:,} cells from {len(self.config['train_seeds'])} "
            f"office worlds{took}; best epoch {self.best_epoch} of {self.epochs_run}"
        ]
        if self.map_history:
            best = min(self.map_history, key=lambda h: h["validation_map_loss"])
            lines[0] += (
                f"; then {len(self.map_history)} epochs on the integrated maps of "
                f"{len(self.config['train_seeds'])} tours, best epoch {int(best['epoch'])}"
            )
        for where, by_model in self.scores.items():
            parts = [
                f"{name}: CE {m['cross_entropy']:.3f}, AUC {m['auc']:.3f}, acc {m['accuracy']:.3f}"
                for name, m in by_model.items()
            ]
            lines.append(f"{where}: " + "; ".join(parts))
        return "\n".join(lines)


def evaluate_interpreters(
    interpreters: dict[str, Interpreter], sets: Sequence[ScanSet]
) -> dict[str, dict[str, float]]:
    """Score interpreters' local maps on simulated scans.

    Cross-entropy, AUC and accuracy on the cells of ``sets`` that have a definite target (the
    same cells for every interpreter).

    Parameters
    ----------
    interpreters : dict of str to Interpreter
        The interpreters by name.
    sets : sequence of ScanSet
        The scans and their ground truth, on each interpreter's local grid.

    Returns
    -------
    dict of str to dict of str to float
        Per interpreter: ``cross_entropy`` (nats), ``auc``, ``accuracy`` and ``cells`` (the
        number of cells scored).
    """
    out: dict[str, dict[str, float]] = {}
    for name, model in interpreters.items():
        ps, ys = [], []
        for scan_set in sets:
            maps = model.local_maps(scan_set.ranges)
            p = maps[:, scan_set.grid.in_range]
            ps.append(p[scan_set.seen])
            ys.append(scan_set.occupied[scan_set.seen].astype(np.float32))
        p_all, y_all = np.concatenate(ps), np.concatenate(ys)
        out[name] = {
            "cross_entropy": cross_entropy(p_all, y_all),
            "auc": auc(p_all, y_all),
            "accuracy": accuracy(p_all, y_all),
            "cells": float(len(y_all)),
        }
    return out


def train_network(
    config: TrainConfig,
    *,
    progress: Callable[[str, float, float], None] | None = None,
    worlds: Callable[[int], World] | None = None,
) -> tuple[SonarNetwork, TrainReport]:
    """Generate data, train the MLP with early stopping, score it against the classic model.

    The learned sonar interpretation of [Thr98] section 2.1, trained on simulated scans.

    Parameters
    ----------
    config : TrainConfig
        What to train on and how.
    progress : callable or None
        ``progress(stage, done, total)``, called as work advances.
    worlds : callable or None
        Maps a seed to a training world (the procedural office by default).

    Returns
    -------
    model : SonarNetwork
        The network with the best validation loss, its scores in ``metadata``.
    report : TrainReport
        What training did and the scores of the network and the classic model.

    Raises
    ------
    ThrunmapError
        A world to sample has no free space around its start, or torch is not installed.
    """
    # Strategy: all randomness from config.seed (numpy for data and shuffling, torch for the
    # initial weights); full-batch validation after every epoch, keeping the best weights.
    try:
        import torch  # training alone needs torch, the extra thrunmap[train]
    except ImportError as err:
        raise ThrunmapError(
            f"training needs torch ({err}); install it with: pip install 'thrunmap[train]'"
        ) from err

    from .classic import ClassicSonarModel

    t0 = time.perf_counter()
    make_world = worlds or (lambda s: load_world(f"office:{s}"))
    rng = np.random.default_rng(config.seed)
    sonar = SonarModel(count=config.sonars)
    grid = LocalGrid(config.resolution, sonar.max_range)
    tick = progress or (lambda stage, done, total: None)

    def scan_sets(
        seeds: Sequence[Any], per_world: int, stage: str, loader: Callable[[Any], World]
    ) -> list[ScanSet]:
        """Sample ``per_world`` scans in each world ``loader`` makes of a seed."""
        out = []
        for i, s in enumerate(seeds):
            out.append(sample_scans(loader(s), sonar, per_world, grid, rng))
            tick(stage, i + 1, len(seeds))
        return out

    def tour_set(seeds: Sequence[int], stage: str) -> TourCells:
        """Simulate a tour of each world ``make_world`` makes of a seed; join their cells."""
        out = []
        for i, s in enumerate(seeds):
            out.append(
                tour_cells(
                    make_world(s),
                    sonar,
                    SimConfig(seed=int(rng.integers(2**31))),
                    rng,
                    resolution=config.resolution,
                    cells=config.tour_cells,
                    stride=config.tour_stride,
                )
            )
            tick(stage, i + 1, len(seeds))
        return join_tours(out)

    train_sets = scan_sets(config.train_seeds, config.scans_per_world, "training scans", make_world)
    val_sets = scan_sets(
        config.validation_seeds, config.validation_scans_per_world, "validation scans", make_world
    )
    x_train, y_train = _examples(
        train_sets, sonar, config.cells_per_scan, rng, config.hidden_target
    )
    x_val, y_val = _examples(val_sets, sonar, config.cells_per_scan, rng, config.hidden_target)
    mean = x_train.mean(axis=0)
    std = np.maximum(x_train.std(axis=0), 1e-6)

    torch.manual_seed(config.seed)
    layers: list[torch.nn.Module] = []
    width = x_train.shape[1]
    for h in config.hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, 1))
    net = torch.nn.Sequential(*layers)
    optimiser = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    xt = torch.from_numpy((x_train - mean) / std)
    yt = torch.from_numpy(y_train)
    xv = torch.from_numpy((x_val - mean) / std)
    yv = torch.from_numpy(y_val)
    report = TrainReport(
        config=asdict(config), examples=len(y_train), validation_examples=len(y_val)
    )
    best = (math.inf, 0, [p.detach().clone() for p in net.parameters()])
    for epoch in range(1, config.epochs + 1):
        net.train()
        order = torch.from_numpy(rng.permutation(len(yt)))
        total = 0.0
        for start in range(0, len(order), config.batch_size):
            idx = order[start : start + config.batch_size]
            optimiser.zero_grad()
            loss = loss_fn(net(xt[idx])[:, 0], yt[idx])
            loss.backward()
            optimiser.step()
            total += loss.item() * len(idx)
        net.eval()
        with torch.no_grad():
            val = float(loss_fn(net(xv)[:, 0], yv))
        report.history.append(
            {"epoch": epoch, "train_loss": total / len(yt), "validation_loss": val}
        )
        report.epochs_run = epoch
        tick("epochs", epoch, config.epochs)
        if val < best[0] - 1e-5:
            best = (val, epoch, [p.detach().clone() for p in net.parameters()])
        elif epoch - best[1] >= config.patience:
            break
    with torch.no_grad():
        for p, saved in zip(net.parameters(), best[2], strict=True):
            p.copy_(saved)
    report.best_epoch = best[1]
    linear = [m for m in net if isinstance(m, torch.nn.Linear)]

    def snapshot(meta: dict[str, Any]) -> SonarNetwork:
        """Return the network as it stands, as a numpy model."""
        return SonarNetwork(
            [m.weight.detach().numpy().astype(np.float32).copy() for m in linear],
            [m.bias.detach().numpy().astype(np.float32).copy() for m in linear],
            mean.astype(np.float32),
            std.astype(np.float32),
            meta,
            config.resolution,
        )

    metadata = {
        "count": sonar.count,
        "max_range": sonar.max_range,
        "radius": 0.25,
        "hidden": list(config.hidden),
        "train_worlds": [f"office:{s}" for s in config.train_seeds],
        "validation_worlds": [f"office:{s}" for s in config.validation_seeds],
        "seed": config.seed,
        "sonar": sonar.as_dict(),
        "examples": len(y_train),
        "hidden_target": config.hidden_target,
        "objective": config.objective,
    }
    judges: dict[str, Interpreter] = {}
    tour_scores: dict[str, dict[str, float]] = {}
    if config.objective == "map":
        scan_model = snapshot(dict(metadata, objective="scan"))
        train_tours = tour_set(config.train_seeds, "training tours")
        val_tours = tour_set(config.validation_seeds, "validation tours")
        report.map_history = fine_tune_on_maps(
            net,
            mean,
            std,
            train_tours,
            val_tours,
            rng,
            epochs=config.map_epochs,
            learning_rate=config.map_learning_rate,
            batch_cells=config.map_batch_cells,
            scan_weight=config.scan_weight,
            progress=lambda epoch: tick("map epochs", epoch, config.map_epochs),
        )
        judges["network, scan objective"] = scan_model
    model = snapshot(metadata)
    if config.objective == "map":
        tour_scores = {
            "network": map_scores(model, val_tours),
            "network, scan objective": map_scores(scan_model, val_tours),
        }
    judges = {"network": model, **judges}
    judges["classic"] = ClassicSonarModel(
        count=sonar.count, max_range=sonar.max_range, resolution=config.resolution
    )
    report.scores["validation (held-out office worlds)"] = evaluate_interpreters(judges, val_sets)
    if config.test_worlds:
        test_sets = scan_sets(
            config.test_worlds, config.test_scans_per_world, "test scans", load_world
        )
        report.scores[f"test ({', '.join(config.test_worlds)})"] = evaluate_interpreters(
            judges, test_sets
        )
    if tour_scores:
        report.scores["validation tours (integrated maps)"] = tour_scores
    report.seconds = time.perf_counter() - t0
    model.metadata["validation"] = report.scores
    return model, report
