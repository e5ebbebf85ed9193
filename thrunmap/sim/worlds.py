"""The world catalogue: bundled worlds, the procedural office (``office:SEED``) and world files."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import WorldError
from .generator import office_world
from .world import World, world_from_text

__all__ = ["bundled_world_names", "load_world"]


def bundled_world_names() -> list[str]:
    """Return the names of the worlds shipped inside the package, sorted.

    Returns
    -------
    list of str
        Names accepted by :func:`load_world` (``thrunmap/worlds/NAME.yaml``).
    """
    folder = resources.files("thrunmap") / "worlds"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_world(spec: str | Path) -> World:
    """Load a world by bundled name (``map1``), procedural spec (``office:SEED``) or file path.

    Parameters
    ----------
    spec : str or Path
        A bundled world's name, ``office:SEED`` (integer seed), or a path to a world file.

    Returns
    -------
    World
        The validated world.

    Raises
    ------
    WorldError
        When the seed is not an integer, the file is missing, unreadable or invalid, or the
        name is not a bundled world.
    """
    text_spec = str(spec)
    if text_spec.startswith("office:"):
        seed_text = text_spec.split(":", 1)[1]
        try:
            seed = int(seed_text)
        except ValueError:
            raise WorldError(
                f"World '{text_spec}': the seed must be an integer, as in office:7."
            ) from None
        return office_world(seed)
    path = Path(text_spec)
    names = bundled_world_names()
    if path.is_dir():
        # A folder named like a bundled world (a run's output, say) does not hide the world.
        if text_spec not in names:
            raise WorldError(
                f"World '{path}' is a folder; give a world file (.yaml), a bundled name "
                f"({', '.join(names)}) or office:SEED."
            )
    elif path.suffix in (".yaml", ".yml") or path.exists():
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise WorldError(f"World file '{path}' does not exist.") from None
        except (OSError, UnicodeDecodeError) as err:
            raise WorldError(f"World file '{path}' cannot be read: {err}.") from err
        return world_from_text(text, origin=str(path))
    if text_spec not in names:
        raise WorldError(
            f"Unknown world '{text_spec}'; bundled: {', '.join(names)}; "
            "or give office:SEED or a path to a world file."
        )
    text = (resources.files("thrunmap") / "worlds" / f"{text_spec}.yaml").read_text()
    return world_from_text(text, origin=text_spec)
