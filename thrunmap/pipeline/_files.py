"""Writing output folders and files atomically."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ThrunmapError
from ..io.maps import MapData, write_map
from ..mapping.occupancy import OccupancyGrid

if TYPE_CHECKING:
    from ..evaluation.scoring import MapScore


@contextmanager
def output_folder(out: Path, *, force: bool) -> Iterator[Path]:
    """Yield a temporary folder ``out.part`` to fill, moved to ``out`` on success.

    On success it replaces ``out`` (which
    may exist only with ``force``), on failure it is removed and ``out`` is left as it was.

    Parameters
    ----------
    out : Path
        The output folder.
    force : bool
        Replace ``out`` if it exists.

    Yields
    ------
    Path
        The temporary folder ``out.part``, empty.

    Raises
    ------
    ThrunmapError
        When ``out`` exists and ``force`` is not given.
    """
    import shutil

    if out.exists() and not force:
        raise ThrunmapError(f"Output folder '{out}' exists; pass --force to replace it.")
    part = out.with_name(out.name + ".part")
    if part.exists():
        shutil.rmtree(part)
    part.mkdir(parents=True)
    try:
        yield part
        if out.exists():
            old = out.with_name(out.name + ".old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(out, old)
            os.replace(part, out)
            shutil.rmtree(old)
        else:
            os.replace(part, out)
    finally:
        if part.exists():
            shutil.rmtree(part)


def write_map_folder(
    out: Path,
    grid: OccupancyGrid,
    metadata: dict[str, Any],
    picture: Any,
    score: MapScore | None,
    *,
    force: bool,
) -> None:
    """Write a map folder atomically: map_server files, npz, pictures and the score.

    Parameters
    ----------
    out : Path
        The folder, written through ``out.part``.
    grid : OccupancyGrid
        The map.
    metadata : dict
        JSON values stored with the map (map.npz, map.yaml).
    picture : PIL.Image.Image
        The map picture (map.png).
    score : MapScore or None
        Written to map_score.json when given.
    force : bool
        Replace ``out`` if it exists.
    """
    with output_folder(out, force=force) as part:
        write_map_files(part, grid, metadata, picture, score)


def write_map_files(
    folder: Path,
    grid: OccupancyGrid,
    metadata: dict[str, Any],
    picture: Any,
    score: MapScore | None,
) -> None:
    """Write the files of a map folder into ``folder`` (a temporary one from output_folder).

    Parameters
    ----------
    folder : Path
        An existing folder.
    grid : OccupancyGrid
        The map.
    metadata : dict
        JSON values stored with the map.
    picture : PIL.Image.Image
        The map picture (map.png).
    score : MapScore or None
        Written to map_score.json (``MapScore.as_dict``, sorted keys) when given.
    """
    import io

    from ..render import render_relief

    buf = io.BytesIO()
    picture.save(buf, format="PNG")
    write_map(folder, grid, metadata, png=buf.getvalue())
    render_relief(grid.probabilities).save(folder / "map_relief.png", format="PNG")
    if score is not None:
        (folder / "map_score.json").write_text(
            json.dumps(score.as_dict(), indent=2, sort_keys=True) + "\n"
        )


def map_data(grid: OccupancyGrid, metadata: dict[str, Any]) -> MapData:
    """Return a grid as the map files hold it (for scoring before it is written).

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    metadata : dict
        JSON values stored with the map.

    Returns
    -------
    MapData
        Probabilities and log-odds as float32, as map.npz holds them.
    """
    import numpy as np

    return MapData(
        grid.spec,
        grid.probabilities.astype(np.float32),
        grid.log_odds.astype(np.float32),
        grid.explored,
        metadata,
    )
