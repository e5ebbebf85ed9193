"""Commands around topological maps: extract-topology."""

from __future__ import annotations

from pathlib import Path

import click

from thrunmap.topology import TopologyOptions

from .options import (
    FiniteFloatRange,
    emit_json,
    err_console,
    force_option,
    json_option,
    optional_resolution_option,
    progress_bar,
    quiet_option,
)

_TOPO = TopologyOptions()  # the defaults, in one place


@click.command("extract-topology")
@click.argument("map_path", metavar="MAP", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "-o",
    type=click.Path(path_type=Path, file_okay=False),
    required=True,
    help="Topology folder to write (topology.json, regions.npy, topology.png).",
)
@click.option(
    "--prune",
    "prune_graph",
    is_flag=True,
    help="Also prune: merge adjacent regions while neither has more than two "
    "neighbours (the paper's Table 3).",
)
@click.option(
    "--threshold",
    type=FiniteFloatRange(0, 1, min_open=True, max_open=True),
    default=0.5,
    show_default=True,
    help="A map folder's cells below this P(occupied) (and explored) are free.",
)
@optional_resolution_option("Metres per pixel, for an image MAP (1 mm to 10 m).")
@click.option(
    "--free-level",
    type=click.IntRange(0, 255),
    default=250,
    show_default=True,
    help="For an image MAP: grey values of at least this are free.",
)
@click.option(
    "--min-depth",
    type=FiniteFloatRange(0),
    default=_TOPO.min_depth,
    show_default=True,
    help="Critical points: free space widens by at least this (m) on both sides.",
)
@click.option(
    "--min-rise",
    type=FiniteFloatRange(0),
    default=_TOPO.min_rise,
    show_default=True,
    help="Critical points: and by at least this fraction of the passage's clearance.",
)
@click.option(
    "--min-angle",
    type=FiniteFloatRange(0, 180),
    default=_TOPO.min_angle_deg,
    show_default=True,
    help="Degrees between a critical point's two basis points.",
)
@click.option(
    "--spur-length",
    type=FiniteFloatRange(0),
    default=_TOPO.spur_length,
    show_default=True,
    help="Drop Voronoi dead-end branches shorter than this (m).",
)
@click.option(
    "--min-region-area",
    type=FiniteFloatRange(0),
    default=_TOPO.min_region_area,
    show_default=True,
    help="Merge regions smaller than this (m^2) into a neighbour.",
)
@click.option(
    "--max-width",
    type=FiniteFloatRange(0, min_open=True),
    default=_TOPO.max_width,
    show_default=True,
    help="No critical lines across openings wider than this (m).",
)
@click.option(
    "--min-width",
    type=FiniteFloatRange(0),
    default=_TOPO.min_width,
    show_default=True,
    help="Close passages whose line crosses less free space than this (m): gaps in walls.",
)
@click.option(
    "--room-area",
    type=FiniteFloatRange(0),
    default=_TOPO.room_area,
    show_default=True,
    help="--prune never merges two regions this large (m^2), rooms; 0: the paper's rule.",
)
@click.option(
    "--all-components",
    is_flag=True,
    help="Keep every connected part of free space (default: the largest only).",
)
@force_option()
@quiet_option
@json_option
def extract_topology(
    map_path: Path,
    out: Path,
    prune_graph: bool,
    threshold: float,
    resolution: float | None,
    free_level: int,
    min_depth: float,
    min_rise: float,
    min_angle: float,
    spur_length: float,
    min_region_area: float,
    max_width: float,
    min_width: float,
    room_area: float,
    all_components: bool,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Cut a map's free space into regions at its narrow places, as a graph.

    MAP is a map folder (from build-grid or `worlds --export-map`), a map_server yaml, or an
    image with --resolution. Builds the Voronoi diagram of free space, finds the critical
    points (the narrowest cells of passages between wider spaces), draws the critical lines
    across them from wall to wall, and makes one region per part of free space they cut off
    and one graph edge per line. Writes OUT/topology.json (networkx node-link multigraph),
    regions.npy and topology.png (the paper's Fig. 13 a-f; with --prune also Fig. 14 e-f and
    the pruned files).

    \b
    Examples:
      thrunmap worlds map1 --export-map maps/gt_map1 --resolution 0.15
      thrunmap extract-topology maps/gt_map1 --prune --out topo/map1
      thrunmap extract-topology maps/run/map.yaml --out topo/run
      thrunmap extract-topology office.png --resolution 0.05 --out topo/office
    """
    from thrunmap.pipeline import extract_topology_files, load_free_space

    options = TopologyOptions(
        min_angle_deg=min_angle,
        min_depth=min_depth,
        min_rise=min_rise,
        spur_length=spur_length,
        min_region_area=min_region_area,
        max_width=max_width,
        room_area=room_area,
        min_width=min_width,
    )
    space = load_free_space(
        map_path, threshold=threshold, resolution=resolution, free_level=free_level
    )
    with progress_bar(1.0, "extracting the topology", quiet=quiet) as tick:
        result = extract_topology_files(
            space,
            out,
            options,
            prune_graph=prune_graph,
            force=force,
            largest_only=not all_components,
            progress=tick,
        )
    if as_json:
        emit_json(result.as_dict())
        return
    console = err_console(quiet)
    for name, s in (("unpruned", result.unpruned), ("pruned", result.pruned)):
        if s is not None:
            console.print(
                f"{name}: {s.regions} regions, {s.edges} edges, "
                f"{s.cycles} cycles, {s.triplets} triplets, mean plan "
                f"{s.mean_plan_regions:.2f} regions"
            )
    console.print(f"wrote {out}")
