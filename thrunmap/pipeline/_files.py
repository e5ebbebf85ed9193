"""Writing output folders and files atomically.

One rule for every command: an output that exists is replaced only with ``--force``
(:func:`check_outputs`, before any work), and a run with several outputs stages them under
temporary names and puts them in place together when it succeeds (:func:`staged_outputs`), so
a run that fails, or is stopped by SIGINT or SIGTERM, leaves no output and no temporary file.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ThrunmapError
from ..io.maps import MapData, write_map
from ..mapping.occupancy import OccupancyGrid

if TYPE_CHECKING:
    from ..evaluation.scoring import MapScore


def world_name(world_text: str | None) -> str | None:
    """Return the name a world's text gives itself (its ``name:``), or None.

    Maps from simulated logs keep it in their metadata (``world``), so that score-map and
    ``--init-map`` can refuse a map of another world instead of using it against the wrong
    walls. The name, not the text: a variant of a world (doors open or closed, people left
    out, another robot radius) is the same building.

    Parameters
    ----------
    world_text : str or None
        The world's YAML text, as a log's ``world.yaml`` attachment holds it.

    Returns
    -------
    str or None
        The name; None without a text, or when the text names no world.
    """
    if not world_text:
        return None
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        data = yaml.load(world_text, Loader=loader)  # a safe loader, the C one where built
    except yaml.YAMLError:
        return None
    name = data.get("name") if isinstance(data, dict) else None
    return str(name) if name is not None else None


def other_world(data: MapData, name: str | None) -> bool:
    """Tell whether a map was made in another world than the one named.

    Parameters
    ----------
    data : MapData
        The map; its metadata's ``world`` says where it was made.
    name : str or None
        The world's name; None when unknown.

    Returns
    -------
    bool
        True only when both are known and differ.
    """
    made_in = data.metadata.get("world")
    return made_in is not None and name is not None and str(made_in) != name


def refuse_other_world(init: MapData, name: str | None, folder: Path | None) -> None:
    """Refuse to continue a map (``--init-map``) made in another world than the one named.

    Parameters
    ----------
    init : MapData
        The initial map.
    name : str or None
        The world the run is in (None when unknown: nothing is refused).
    folder : Path or None
        Where the map was read from, for the message.

    Raises
    ------
    ThrunmapError
        When the map's metadata names another world.
    """
    if other_world(init, name):
        raise ThrunmapError(
            f"Initial map '{folder}' was made in world '{init.metadata['world']}', not "
            f"'{name}'; continue a map in the world it was made in."
        )


def check_outputs(*paths: Path | None, force: bool) -> None:
    """Refuse outputs that exist (unless ``force``) or whose parent is not a folder.

    Commands call it before any work, so a refused run costs nothing and writes nothing.

    Parameters
    ----------
    *paths : Path or None
        The run's outputs (files or folders); None entries are skipped.
    force : bool
        Existing outputs may be replaced.

    Raises
    ------
    ThrunmapError
        When an output exists without ``force``, or a parent of it is a file.
    """
    for path in paths:
        if path is None:
            continue
        if (path.exists() or path.is_symlink()) and not force:
            raise ThrunmapError(f"Output '{path}' exists; pass --force to replace it.")
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise ThrunmapError(
                        f"Cannot write '{path}': '{parent}' is a file, not a folder."
                    )
                break


class StagedOutputs:
    """The outputs of one run, staged under temporary names (``NAME.part``).

    :meth:`path` gives the temporary name to write an output to (any writer; those that are
    atomic themselves write ``NAME.part.part`` and rename it); :meth:`commit` puts every staged
    output in place, replacing what was there; :meth:`discard` removes what is still staged.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []

    def path(self, target: Path) -> Path:
        """Return the temporary name of ``target`` (nothing there yet)."""
        part = target.with_name(target.name + ".part")
        _remove(part)
        self._staged.append((part, target))
        return part

    def commit(self) -> None:
        """Put every staged output in place (replacing existing ones)."""
        for part, target in self._staged:
            if not (part.exists() or part.is_symlink()):
                continue  # an optional output the run did not write
            if target.is_dir() and not target.is_symlink():
                old = target.with_name(target.name + ".old")
                _remove(old)
                os.replace(target, old)
                os.replace(part, target)
                _remove(old)
            else:
                os.replace(part, target)
        self._staged = []

    def discard(self) -> None:
        """Remove every output still staged."""
        for part, _ in self._staged:
            _remove(part)
        self._staged = []


@contextmanager
def staged_outputs(*paths: Path | None, force: bool) -> Iterator[StagedOutputs]:
    """Check ``paths`` (:func:`check_outputs`), then yield a :class:`StagedOutputs`.

    Its outputs are committed when the block ends normally and discarded when it ends by any
    exception (errors, KeyboardInterrupt from SIGINT, SystemExit from SIGTERM).

    Parameters
    ----------
    *paths : Path or None
        The run's outputs, checked before the block runs.
    force : bool
        Existing outputs may be replaced.

    Yields
    ------
    StagedOutputs
        Where to write each output.
    """
    check_outputs(*paths, force=force)
    staged = StagedOutputs()
    try:
        yield staged
        staged.commit()
    finally:
        staged.discard()


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


@contextmanager
def output_folder(out: Path, *, force: bool) -> Iterator[Path]:
    """Yield a temporary folder ``out.part`` to fill, moved to ``out`` on success.

    The one-output case of :func:`staged_outputs`: on success it replaces ``out`` (which may
    exist only with ``force``), on failure it is removed and ``out`` is left as it was.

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
        When ``out`` exists and ``force`` is not given, or its parent is a file.
    """
    with staged_outputs(out, force=force) as staged:
        part = staged.path(out)
        part.mkdir(parents=True)
        yield part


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
