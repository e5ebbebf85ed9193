"""Commands around sensor interpretation: train-net, interpret."""

from __future__ import annotations

from pathlib import Path

import click

from thrunmap.sensing.training import EVALUATION_WORLDS, OBJECTIVES, TrainConfig

from .options import (
    FiniteFloatRange,
    emit_json,
    err_console,
    force_option,
    json_option,
    model_option,
    out_option,
    progress_bar,
    quiet_option,
    resolution_option,
    seed_option,
    sensor_option,
    sonars_option,
    topic_options,
)


def _int_list(text: str, *, name: str, low: int, high: int) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(
            f"'{text}' is not a comma-separated list of integers.", param_hint=name
        ) from None
    if not values or any(not low <= v <= high for v in values):
        raise click.BadParameter(f"'{text}': each value must be in {low}..{high}.", param_hint=name)
    return values


_TRAIN = TrainConfig()  # the defaults of train-net, in one place


@click.command("train-net")
@out_option(help_text="Model file to write (.npz); the report goes beside it.")
@sonars_option
@click.option(
    "--train-worlds",
    type=click.IntRange(1, 1000),
    default=len(_TRAIN.train_seeds),
    show_default=True,
    help="Procedural training worlds office:0 .. office:N-1.",
)
@click.option(
    "--validation-worlds",
    type=click.IntRange(1, 100),
    default=len(_TRAIN.validation_seeds),
    show_default=True,
    help="Held-out validation worlds office:1000 .. office:1000+M-1.",
)
@click.option(
    "--scans-per-world",
    type=click.IntRange(1, 100_000),
    default=_TRAIN.scans_per_world,
    show_default=True,
    help="Simulated scans per training world.",
)
@click.option(
    "--cells-per-scan",
    type=click.IntRange(1, 100_000),
    default=_TRAIN.cells_per_scan,
    show_default=True,
    help="Training cells drawn from each scan's local grid.",
)
@click.option(
    "--hidden",
    default=",".join(map(str, _TRAIN.hidden)),
    show_default=True,
    help="Hidden layer widths, comma-separated (1 to 4 layers of 1..512).",
)
@click.option(
    "--epochs",
    type=click.IntRange(1, 10_000),
    default=_TRAIN.epochs,
    show_default=True,
    help="At most this many passes over the data.",
)
@click.option(
    "--patience",
    type=click.IntRange(1, 1000),
    default=_TRAIN.patience,
    show_default=True,
    help="Stop after this many epochs without a better validation loss.",
)
@click.option(
    "--batch-size", type=click.IntRange(16, 1_000_000), default=_TRAIN.batch_size, show_default=True
)
@click.option(
    "--learning-rate",
    type=FiniteFloatRange(0, 1, min_open=True),
    default=_TRAIN.learning_rate,
    show_default=True,
)
@resolution_option(
    _TRAIN.resolution, "Local grid resolution (m) of the training cells.", low=0.02, high=1.0
)
@click.option(
    "--test-worlds",
    default=",".join(_TRAIN.test_worlds),
    show_default=True,
    help="Evaluation worlds to score on after training (comma-separated, or 'none').",
)
@click.option(
    "--hidden-target",
    type=click.Choice(["soft", "true", "cautious"]),
    default="soft",
    show_default=True,
    help="Target of cells hidden behind the first surface: 0.5 (soft), their true occupancy "
    "(true), or 1 where occupied and 0.5 where free (cautious).",
)
@click.option(
    "--objective",
    type=click.Choice(list(OBJECTIVES)),
    default=_TRAIN.objective,
    show_default=True,
    help="map: train scan by scan, then on the integrated maps of simulated tours of the "
    "training worlds; scan: scan by scan only, as the paper.",
)
@click.option(
    "--tour-cells",
    type=click.IntRange(1, 1_000_000),
    default=_TRAIN.tour_cells,
    show_default=True,
    help="World cells drawn per training tour (--objective map).",
)
@click.option(
    "--map-epochs",
    type=click.IntRange(1, 10_000),
    default=_TRAIN.map_epochs,
    show_default=True,
    help="Epochs on the integrated maps (--objective map).",
)
@seed_option
@force_option("Replace the model and its report if they exist.")
@quiet_option
@json_option
def train_net(
    out: Path,
    sonars: str,
    train_worlds: int,
    validation_worlds: int,
    scans_per_world: int,
    cells_per_scan: int,
    hidden: str,
    epochs: int,
    patience: int,
    batch_size: int,
    learning_rate: float,
    resolution: float,
    test_worlds: str,
    hidden_target: str,
    objective: str,
    tour_cells: int,
    map_epochs: int,
    seed: int,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Train the neural sonar interpretation on simulated scans.

    Simulates scans in procedural office worlds (never in the evaluation worlds map1, map2,
    map3, loop, campus, door), trains a small MLP on binary cross-entropy to give P(occupied)
    for each configuration-space cell from the four readings nearest in direction, stops early
    on held-out worlds, and scores the result against the classic inverse sonar model. With
    --objective map (the default) it then simulates a tour of each world and trains on the
    maps the local maps integrate to, so that many scans of one cell do not add up to a
    confident error (docs/sensor_model.md). Writes OUT (weights, normalisation, layout,
    provenance, scores) and OUT.report.json/.txt.

    \b
    Examples:
      thrunmap train-net --out sonar24.npz
      thrunmap train-net --sonars 16 --out sonar16.npz --seed 3
      thrunmap train-net --objective scan --out paper_sonar24.npz
      thrunmap train-net --train-worlds 4 --scans-per-world 20 --epochs 3 --out tiny.npz
    """
    from thrunmap.pipeline import train_model

    if out.suffix != ".npz":
        raise click.UsageError(f"--out '{out}' must end in .npz.")
    layers = _int_list(hidden, name="--hidden", low=1, high=512)
    if len(layers) > 4:
        raise click.BadParameter("at most 4 hidden layers.", param_hint="--hidden")
    tests = (
        ()
        if test_worlds.strip().lower() == "none"
        else tuple(w.strip() for w in test_worlds.split(",") if w.strip())
    )
    unknown = sorted(set(tests) - set(EVALUATION_WORLDS))
    if unknown:
        raise click.BadParameter(
            f"{', '.join(unknown)}: test worlds must be among {', '.join(EVALUATION_WORLDS)}.",
            param_hint="--test-worlds",
        )
    config = TrainConfig(
        sonars=int(sonars),
        train_seeds=tuple(range(train_worlds)),
        validation_seeds=tuple(range(1000, 1000 + validation_worlds)),
        scans_per_world=scans_per_world,
        cells_per_scan=cells_per_scan,
        validation_scans_per_world=max(
            1, round(scans_per_world * _TRAIN.validation_scans_per_world / _TRAIN.scans_per_world)
        ),
        hidden=layers,
        epochs=epochs,
        batch_size=batch_size,
        learning_rate=learning_rate,
        patience=patience,
        resolution=resolution,
        seed=seed,
        hidden_target=hidden_target,
        test_worlds=tests,
        objective=objective,
        tour_cells=tour_cells,
        map_epochs=map_epochs,
    )
    console = err_console(quiet or as_json)
    with progress_bar(1.0, "training", quiet=quiet) as tick:

        def progress(stage: str, done: float, total: float) -> None:
            tick(done / max(total, 1.0))

        report, json_path, text_path = train_model(config, out, progress=progress, force=force)
    if as_json:
        emit_json({"model": str(out), "report": str(json_path), **report.as_dict()})
        return
    console.print(f"[bold]{out}[/]: {report.summary()}")
    console.print(f"report: {json_path}, {text_path}")


@click.command()
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--scan",
    "scans",
    type=click.IntRange(min=0),
    multiple=True,
    required=True,
    help="Index of a scan to show (0 = first); repeat for several.",
)
@out_option(help_text="PNG to write.")
@model_option
@sensor_option(
    "Which interpretation to draw: network (the sonar network beside the classic model, as "
    "Fig. 3), classic (the classic inverse sonar model alone), or laser (the beam model, /scan)."
)
@resolution_option(help_text="Local grid resolution (m).", low=0.02, high=1.0)
@topic_options
@force_option("Replace --out if it exists.")
@json_option
def interpret(
    log: Path,
    scans: tuple[int, ...],
    out: Path,
    model: Path | None,
    sensor: str,
    resolution: float,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    force: bool,
    as_json: bool,
) -> None:
    """Draw scans and their local interpretations, as the paper's Fig. 3.

    For each chosen scan: the readings from above (with the true obstacles when the log carries
    its world), then the local occupancy maps of the network and of the classic inverse sonar
    model (for --sensor laser: the beam model). White is free, black occupied, grey unknown.

    \b
    Examples:
      thrunmap interpret sample_logs/map1_sonar.mcap --scan 40 --scan 300 --out fig3.png
      thrunmap interpret run.mcap --scan 10 --model my_model.npz --out scan10.png
      thrunmap interpret loop.mcap --sensor laser --scan 5 --out laser5.png
    """
    from thrunmap.io.records import TopicNames
    from thrunmap.pipeline import interpret_log

    if out.suffix != ".png":
        raise click.UsageError(f"--out '{out}' must end in .png.")
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    result = interpret_log(
        log,
        list(scans),
        out,
        model=model,
        resolution=resolution,
        sensor=sensor,
        topics=topics,
        force=force,
    )
    if as_json:
        emit_json(result.as_dict())
        return
    err_console(False).print(
        f"wrote {out}: scans {', '.join(map(str, scans))}, {' beside '.join(result.interpreters)}"
    )
