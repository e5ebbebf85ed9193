"""Every file a stage reads is checked: damaged files give one-line errors naming the file.

For each reader (map folders, map_server yaml and images, topology folders and plan tables,
sonar models, TUM and relation files) and each kind of damage (truncated, NaN, wrong shape,
wrong dtype, missing key, inconsistent sibling, absurd size) the reader raises a
:class:`ThrunmapError` whose message is one line and names the damaged file; the good files
still load as they were written.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from thrunmap.errors import GridError, MapError, ModelError, ThrunmapError
from thrunmap.geometry import MAX_GRID_CELLS, GridSpec
from thrunmap.io.maps import read_map, read_map_server
from thrunmap.io.relations import read_relations
from thrunmap.io.topology import TopologyFormatError, read_plan_tables, read_topology
from thrunmap.io.tum import read_tum
from thrunmap.pipeline.topo import load_free_space
from thrunmap.sensing.network import SonarNetwork, default_model_path
from thrunmap.trajectory import TrajectoryError
from thrunmap_cli.main import main

Arrays = dict[str, np.ndarray]


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ground-truth map folder ``map`` and its topology ``topo`` (with --prune)."""
    root = tmp_path_factory.mktemp("valid")
    runner = CliRunner()
    for args in (
        ["worlds", "map1", "--export-map", str(root / "map"), "--resolution", "0.3"],
        ["extract-topology", str(root / "map"), "--prune", "--out", str(root / "topo")],
    ):
        result = runner.invoke(main, args)
        assert result.exit_code == 0, result.output
    return root


def copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def fails(call: Callable[[], object], kind: type[ThrunmapError], name: str, *needles: str) -> str:
    """Run ``call``; it must raise ``kind`` with a one-line message naming ``name``."""
    with pytest.raises(kind) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    assert name in message, message
    for needle in needles:
        assert needle in message, message
    return message


def truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def npz_edit(path: Path, change: Callable[[Arrays], None]) -> None:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    with path.open("wb") as f:
        np.savez(f, **arrays)


def huge_header(dtype: str = "<f4", shape: tuple[int, ...] = (100_000, 100_000)) -> bytes:
    """An .npy header declaring an array too large to allocate, followed by a few bytes."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return buf.getvalue() + b"\0" * 64


def npz_replace(path: Path, name: str, member: bytes) -> None:
    """Rewrite an .npz with one member's bytes replaced."""
    with zipfile.ZipFile(path) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    members[f"{name}.npy"] = member
    with zipfile.ZipFile(path, "w") as z:
        for key, data in members.items():
            z.writestr(key, data)


def set_item(key: str, value: Any) -> Callable[[Arrays], None]:
    def change(a: Arrays) -> None:
        a[key] = np.asarray(value)

    return change


def first_nan(key: str) -> Callable[[Arrays], None]:
    def change(a: Arrays) -> None:
        v = a[key].copy()
        v.flat[0] = np.nan
        a[key] = v

    return change


# -- map folders: map.npz ------------------------------------------------------------------------


def _drop(key: str) -> Callable[[dict[str, Any]], None]:
    def change(a: dict[str, Any]) -> None:
        del a[key]

    return change


NPZ_DAMAGE: dict[str, Callable[[Path], object]] = {
    "truncated": truncate,
    "empty file": lambda p: p.write_bytes(b""),
    "empty zip": lambda p: zipfile.ZipFile(p, "w").close(),
    "not a zip": lambda p: p.write_bytes(b"hello, not a map" * 10),
    "NaN probability": lambda p: npz_edit(p, first_nan("probabilities")),
    "probability above 1": lambda p: npz_edit(
        p, lambda a: a["probabilities"].flat.__setitem__(0, 1.5)
    ),
    "inf log-odds": lambda p: npz_edit(p, lambda a: a["log_odds"].flat.__setitem__(0, np.inf)),
    "int probabilities": lambda p: npz_edit(
        p, lambda a: a.update(probabilities=(a["probabilities"] > 0.5).astype(np.int64))
    ),
    "float explored": lambda p: npz_edit(p, lambda a: a.update(explored=a["explored"] * 1.0)),
    "1-D probabilities": lambda p: npz_edit(
        p, lambda a: a.update(probabilities=a["probabilities"].ravel())
    ),
    "explored of another shape": lambda p: npz_edit(
        p, lambda a: a.update(explored=a["explored"][:-1])
    ),
    "log-odds of another shape": lambda p: npz_edit(
        p, lambda a: a.update(log_odds=a["log_odds"].T)
    ),
    "missing log_odds": lambda p: npz_edit(p, _drop("log_odds")),
    "missing resolution": lambda p: npz_edit(p, _drop("resolution")),
    "missing metadata": lambda p: npz_edit(p, _drop("metadata")),
    "resolution 0": lambda p: npz_edit(p, set_item("resolution", 0.0)),
    "resolution NaN": lambda p: npz_edit(p, set_item("resolution", np.nan)),
    "resolution negative": lambda p: npz_edit(p, set_item("resolution", -0.3)),
    "resolution 1e-9": lambda p: npz_edit(p, set_item("resolution", 1e-9)),
    "origin NaN": lambda p: npz_edit(p, set_item("origin", [np.nan, 0.0])),
    "origin of 3": lambda p: npz_edit(p, set_item("origin", [0.0, 0.0, 0.0])),
    "metadata not JSON": lambda p: npz_edit(
        p, set_item("metadata", np.frombuffer(b"{not json", dtype=np.uint8))
    ),
    "metadata a list": lambda p: npz_edit(
        p, set_item("metadata", np.frombuffer(b"[1, 2]", dtype=np.uint8))
    ),
    "absurd size": lambda p: npz_replace(p, "probabilities", huge_header()),
    "declared larger than its data": lambda p: npz_replace(
        p, "probabilities", huge_header(shape=(10, 10))
    ),
}


@pytest.mark.parametrize("damage", list(NPZ_DAMAGE))
def test_damaged_map_npz_is_refused_naming_it(made: Path, tmp_path: Path, damage: str) -> None:
    folder = copy(made / "map", tmp_path / "map")
    NPZ_DAMAGE[damage](folder / "map.npz")
    fails(lambda: read_map(folder), MapError, "map.npz")
    # extract-topology reads the same folder through the same reader
    fails(lambda: load_free_space(folder), MapError, "map.npz")


def test_map_npz_must_match_its_map_server_siblings(made: Path, tmp_path: Path) -> None:
    folder = copy(made / "map", tmp_path / "map")
    doc = yaml.safe_load((folder / "map.yaml").read_text())
    doc["resolution"] = 0.25
    (folder / "map.yaml").write_text(yaml.safe_dump(doc))
    fails(lambda: read_map(folder), MapError, "map.yaml", "does not match")
    folder = copy(made / "map", tmp_path / "map2")
    pgm = (folder / "map.pgm").read_bytes()
    (folder / "map.pgm").write_bytes(b"P5\n3 2\n255\n" + pgm[-6:])
    fails(lambda: read_map(folder), MapError, "map.pgm", "pixels")


def test_a_missing_map_names_the_folder(tmp_path: Path) -> None:
    fails(lambda: read_map(tmp_path / "nothing"), MapError, "nothing", "has no map.npz")


# -- map folders: map.yaml and its image ---------------------------------------------------------

YAML_DAMAGE: dict[str, dict[str, Any] | str] = {
    "resolution 0": {"resolution": 0},
    "resolution NaN": {"resolution": float("nan")},
    "resolution negative": {"resolution": -0.3},
    "resolution 1e-9": {"resolution": 1e-9},
    "resolution text": {"resolution": "fine"},
    "origin NaN": {"origin": [float("nan"), 0.0, 0.0]},
    "origin of 2": {"origin": [0.0, 0.0]},
    "origin rotated": {"origin": [0.0, 0.0, 0.5]},
    "origin not a list": {"origin": 3},
    "occupied_thresh above 1": {"occupied_thresh": 2.0},
    "free_thresh negative": {"free_thresh": -0.1},
    "free above occupied": {"free_thresh": 0.9, "occupied_thresh": 0.5},
    "negate 3": {"negate": 3},
    "mode raw": {"mode": "raw"},
    "image empty": {"image": ""},
    "image missing": {"image": None},
    "resolution missing": {"resolution": None},
    "syntax error": "image: [\n",
    "not a mapping": "- 1\n- 2\n",
}


@pytest.mark.parametrize("damage", list(YAML_DAMAGE))
def test_damaged_map_yaml_is_refused_naming_it(made: Path, tmp_path: Path, damage: str) -> None:
    folder = copy(made / "map", tmp_path / "map")
    change = YAML_DAMAGE[damage]
    if isinstance(change, str):
        (folder / "map.yaml").write_text(change)
    else:
        doc = yaml.safe_load((folder / "map.yaml").read_text())
        for key, value in change.items():
            if value is None:
                del doc[key]
            else:
                doc[key] = value
        (folder / "map.yaml").write_text(yaml.safe_dump(doc))
    fails(lambda: read_map_server(folder / "map.yaml"), MapError, "map.yaml")
    fails(lambda: read_map(folder), MapError, "map.yaml")  # the folder's npz is checked with it
    (folder / "map.npz").unlink()  # a map_server folder alone, as extract-topology reads it
    fails(lambda: load_free_space(folder), MapError, "map.yaml")


PGM_DAMAGE: dict[str, Callable[[bytes], bytes]] = {
    "truncated": lambda raw: raw[: len(raw) // 2],
    "zero size": lambda raw: b"P5\n0 0\n255\n",
    "absurd size": lambda raw: b"P5\n100000 100000\n255\n" + raw[-100:],
    "damaged header": lambda raw: b"P5\nabc 12\n255\n" + raw[-100:],
    "not an image": lambda raw: b"this is no image at all",
    "empty": lambda raw: b"",
}


@pytest.mark.parametrize("damage", list(PGM_DAMAGE))
def test_damaged_map_image_is_refused_naming_it(made: Path, tmp_path: Path, damage: str) -> None:
    folder = copy(made / "map", tmp_path / "map")
    pgm = folder / "map.pgm"
    pgm.write_bytes(PGM_DAMAGE[damage](pgm.read_bytes()))
    fails(lambda: read_map_server(folder / "map.yaml"), MapError, "map.pgm")
    fails(lambda: read_map(folder), MapError, "map.pgm")  # a sibling of map.npz
    # the same bytes as an image given to extract-topology with --resolution
    fails(lambda: load_free_space(pgm, resolution=0.3), MapError, "map.pgm")


def test_map_server_images_must_be_8_bit(made: Path, tmp_path: Path) -> None:
    folder = copy(made / "map", tmp_path / "map")
    (folder / "map.pgm").write_bytes(b"P5\n3 2\n65535\n" + b"\0" * 12)
    fails(lambda: read_map_server(folder / "map.yaml"), MapError, "map.pgm", "8-bit")


def test_a_missing_image_is_named(made: Path, tmp_path: Path) -> None:
    folder = copy(made / "map", tmp_path / "map")
    (folder / "map.pgm").unlink()
    fails(lambda: read_map_server(folder / "map.yaml"), MapError, "map.pgm", "does not exist")
    fails(lambda: read_map(folder), MapError, "map.pgm", "does not exist")


def test_image_resolution_must_be_a_map_resolution(made: Path) -> None:
    pgm = made / "map" / "map.pgm"
    for bad in (1e-9, float("nan"), 0.0):
        fails(
            partial(load_free_space, pgm, resolution=bad),
            ThrunmapError,
            "map.pgm",
            "resolution",
        )


def test_map_server_images_other_than_pgm_are_read_alike(made: Path, tmp_path: Path) -> None:
    from PIL import Image

    folder = copy(made / "map", tmp_path / "map")
    with Image.open(folder / "map.pgm") as img:
        img.save(folder / "map.png")
    doc = yaml.safe_load((folder / "map.yaml").read_text())
    doc["image"] = "map.png"
    (folder / "map.yaml").write_text(yaml.safe_dump(doc))
    spec, grid = read_map_server(folder / "map.yaml")
    want_spec, want = read_map_server(made / "map" / "map.yaml")
    assert spec == want_spec
    np.testing.assert_array_equal(grid, want)


def test_good_maps_load_as_written(made: Path) -> None:
    folder = made / "map"
    data = read_map(folder)
    with np.load(folder / "map.npz") as z:
        np.testing.assert_array_equal(data.probabilities, z["probabilities"])
        np.testing.assert_array_equal(data.log_odds, z["log_odds"])
        np.testing.assert_array_equal(data.explored, z["explored"])
        assert data.spec.resolution == float(z["resolution"])
        assert (data.spec.origin_x, data.spec.origin_y) == tuple(z["origin"].tolist())
    spec, grid = read_map_server(folder / "map.yaml")
    assert spec == data.spec
    assert ((grid == 0) == (data.explored & (data.probabilities < 0.5))).all()
    assert read_map(folder / "map.npz").spec == data.spec


# -- grids too large to allocate -----------------------------------------------------------------


def test_grids_beyond_the_cell_limit_are_refused_before_allocation() -> None:
    message = fails(
        lambda: GridSpec.covering(-1e6, -1e6, 1e6, 1e6, 0.15), GridError, "cells", "--resolution"
    )
    assert "--extent" in message and f"{MAX_GRID_CELLS:.0e}" in message
    fails(lambda: GridSpec.covering(0.0, 0.0, 20.0, 20.0, 1e-9), GridError, "cells")
    fails(lambda: GridSpec.covering(0.0, 0.0, 1e308, 1e308, 1e-300), GridError, "cells")
    fails(lambda: GridSpec.covering(0.0, 0.0, float("inf"), 1.0, 0.1), GridError, "not finite")
    fails(lambda: GridSpec(0.1, 0.0, 0.0, 100_000, 100_000), GridError, "cells")
    fails(lambda: GridSpec(0.0, 0.0, 0.0, 10, 10), GridError, "resolution")
    fails(lambda: GridSpec(float("nan"), 0.0, 0.0, 10, 10), GridError, "resolution")
    fails(lambda: GridSpec(0.1, float("nan"), 0.0, 10, 10), GridError, "origin")
    # a real map is far below the limit
    assert GridSpec.covering(0.0, 0.0, 200.0, 200.0, 0.05).shape == (4000, 4000)


def test_build_grid_refuses_an_absurd_extent(tmp_path: Path, small_log: Path) -> None:
    args = [
        "build-grid",
        str(small_log),
        "--poses",
        "truth",
        "--no-score",
        "-o",
        str(tmp_path / "m"),
    ]
    result = CliRunner().invoke(main, [*args, "--extent", "-1e6,-1e6,1e6,1e6"])
    assert result.exit_code == 1, result.output
    assert result.output.startswith("Error: ") and "cells" in result.output
    assert "--resolution" in result.output and "--extent" in result.output
    assert not (tmp_path / "m").exists()


# -- topology folders ----------------------------------------------------------------------------


def _labels_edit(change: Callable[[np.ndarray], np.ndarray]) -> Callable[[Path], str]:
    def damage(folder: Path) -> str:
        np.save(folder / "regions.npy", change(np.load(folder / "regions.npy")))
        return "regions.npy"

    return damage


def _json_edit(change: Callable[[dict[str, Any]], None]) -> Callable[[Path], str]:
    def damage(folder: Path) -> str:
        doc = json.loads((folder / "topology.json").read_text())
        change(doc)
        (folder / "topology.json").write_text(json.dumps(doc))
        return "topology.json"

    return damage


def _plans_edit(change: Callable[[Arrays], None]) -> Callable[[Path], str]:
    def damage(folder: Path) -> str:
        npz_edit(folder / "plans.npz", change)
        return "plans.npz"

    return damage


def _raw(name: str, data: Callable[[bytes], bytes]) -> Callable[[Path], str]:
    def damage(folder: Path) -> str:
        (folder / name).write_bytes(data((folder / name).read_bytes()))
        return name

    return damage


def _raw_npz(name: str, member: str, data: bytes) -> Callable[[Path], str]:
    def damage(folder: Path) -> str:
        npz_replace(folder / name, member, data)
        return name

    return damage


def _ids_beyond(labels: np.ndarray) -> np.ndarray:
    out = labels.copy()
    out[out >= 0] = out.max() + 50
    return out


def _shift_cells(a: Arrays) -> None:
    a["cells"] = a["cells"] + 1


def _far_next(a: Arrays) -> None:
    a["next"] = a["next"].copy()
    a["next"][0] = a["cells"][0] + 500


def _wrong_end(a: Arrays) -> None:
    offsets, regions = a["plan_offsets"], a["plan_regions"].copy()
    i = int(np.flatnonzero(np.diff(offsets) > 1)[0])  # a plan of two regions or more
    end = offsets[i + 1] - 1
    regions[end] = regions[offsets[i]]
    a["plan_regions"] = regions


def _drop_triple(a: Arrays) -> None:
    co = a["cell_offsets"]
    k = int(co[1])
    a["triples"], a["cells"], a["next"] = a["triples"][1:], a["cells"][k:], a["next"][k:]
    a["cell_offsets"] = co[1:] - k


def _node_key(key: str) -> Callable[[dict[str, Any]], None]:
    def change(d: dict[str, Any]) -> None:
        del d["nodes"][0][key]

    return change


def _stat_key(key: str) -> Callable[[dict[str, Any]], None]:
    def change(d: dict[str, Any]) -> None:
        del d["graph"]["statistics"][key]

    return change


def _set_link(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    return lambda d: d["links"][0].__setitem__(key, value)


TOPOLOGY_DAMAGE: dict[str, Callable[[Path], str]] = {
    "regions.npy truncated": _raw("regions.npy", lambda b: b[: len(b) // 2]),
    "regions.npy empty": _raw("regions.npy", lambda b: b""),
    "regions.npy not npy": _raw("regions.npy", lambda b: b"not an array" * 20),
    "regions.npy absurd size": _raw("regions.npy", lambda b: huge_header("<i4")),
    "regions.npy NaN": _labels_edit(lambda x: np.where(x == 0, np.nan, x.astype(float))),
    "regions.npy float": _labels_edit(lambda x: x.astype(np.float64)),
    "regions.npy wrong shape": _labels_edit(lambda x: x[:-3, :-2]),
    "regions.npy transposed": _labels_edit(lambda x: np.ascontiguousarray(x.T)),
    "regions.npy 1-D": _labels_edit(lambda x: x.ravel()),
    "regions.npy ids beyond": _labels_edit(_ids_beyond),
    "regions.npy ids below -1": _labels_edit(lambda x: np.where(x < 0, -7, x)),
    "regions.npy shifted": _labels_edit(lambda x: np.roll(x, 1, axis=1)),
    "topology.json truncated": _raw("topology.json", lambda b: b[: len(b) // 2]),
    "topology.json not UTF-8": _raw("topology.json", lambda b: b"\xff\xfe" + b),
    "topology.json missing directed": _json_edit(_drop("directed")),
    "topology.json missing nodes": _json_edit(_drop("nodes")),
    "topology.json missing graph": _json_edit(_drop("graph")),
    "topology.json missing statistics field": _json_edit(_stat_key("triplets")),
    "topology.json resolution NaN": _json_edit(
        lambda d: d["graph"].update(resolution=float("nan"))
    ),
    "topology.json resolution 0": _json_edit(lambda d: d["graph"].update(resolution=0)),
    "topology.json resolution text": _json_edit(lambda d: d["graph"].update(resolution="0.3")),
    "topology.json origin inf": _json_edit(lambda d: d["graph"].update(origin=[float("inf"), 0])),
    "topology.json node without centroid": _json_edit(_node_key("centroid")),
    "topology.json node cells wrong": _json_edit(lambda d: d["nodes"][0].update(cells=1)),
    "topology.json node id bool": _json_edit(lambda d: d["nodes"][1].update(id=True)),
    "topology.json centroid NaN": _json_edit(
        lambda d: d["nodes"][0].update(centroid=[float("nan"), 1.0])
    ),
    "topology.json link beyond nodes": _json_edit(_set_link("target", 99)),
    "topology.json link width inf": _json_edit(_set_link("width", float("inf"))),
    "topology.json link ends wrong": _json_edit(_set_link("ends", [[0.0, 0.0]])),
    "topology.json link far away": _json_edit(_set_link("critical_point", [1e4, 1e4])),
    "topology.json nodes dropped": _json_edit(lambda d: d.update(nodes=d["nodes"][:2])),
    "topology.json statistics wrong": _json_edit(
        lambda d: d["graph"]["statistics"].update(regions=99)
    ),
    "topology.json undirected": _json_edit(lambda d: d.update(directed=True)),
    "plans.npz truncated": _raw("plans.npz", lambda b: b[: len(b) // 2]),
    "plans.npz empty": _raw("plans.npz", lambda b: b""),
    "plans.npz missing next": _plans_edit(_drop("next")),
    "plans.npz other format": _plans_edit(set_item("format", "thrunmap-plans/0")),
    "plans.npz float cells": _plans_edit(lambda a: a.update(cells=a["cells"] * 1.0)),
    "plans.npz pair beyond": _plans_edit(lambda a: a["pairs"].flat.__setitem__(0, 99)),
    "plans.npz plan ends elsewhere": _plans_edit(_wrong_end),
    "plans.npz offsets damaged": _plans_edit(
        lambda a: a.update(plan_offsets=a["plan_offsets"][:-1])
    ),
    "plans.npz cells shifted": _plans_edit(_shift_cells),
    "plans.npz next far away": _plans_edit(_far_next),
    "plans.npz triple missing": _plans_edit(_drop_triple),
    "plans.npz absurd size": _raw_npz("plans.npz", "cells", huge_header("<i8")),
}


@pytest.mark.parametrize("damage", list(TOPOLOGY_DAMAGE))
def test_damaged_topology_is_refused_naming_the_file(
    made: Path, tmp_path: Path, damage: str
) -> None:
    folder = copy(made / "topo", tmp_path / "topo")
    name = TOPOLOGY_DAMAGE[damage](folder)
    for pruned in (False, True):  # the unpruned files are checked for the pruned topology too
        fails(partial(read_topology, folder, pruned=pruned), TopologyFormatError, name)
        fails(
            partial(read_plan_tables, folder, pruned=pruned),
            TopologyFormatError,
            name,
        )


def test_regions_of_another_map_are_refused(made: Path, tmp_path: Path) -> None:
    """Regions of another map beside stale plan tables no longer plan a path on a mismatch."""
    other = tmp_path / "other"
    runner = CliRunner()
    for args in (
        ["worlds", "map2", "--export-map", str(other / "map"), "--resolution", "0.3"],
        ["extract-topology", str(other / "map"), "--out", str(other / "topo")],
    ):
        assert runner.invoke(main, args).exit_code == 0
    folder = copy(made / "topo", tmp_path / "topo")
    shutil.copy(other / "topo" / "regions.npy", folder / "regions.npy")
    fails(lambda: read_topology(folder), TopologyFormatError, "regions.npy", "topology.json")


def test_pruned_files_must_cover_the_same_grid(made: Path, tmp_path: Path) -> None:
    folder = copy(made / "topo", tmp_path / "topo")
    labels = np.load(folder / "regions_pruned.npy")
    np.save(folder / "regions_pruned.npy", labels[:, :-1])
    fails(lambda: read_topology(folder, pruned=True), TopologyFormatError, "regions_pruned.npy")
    read_topology(folder)  # the unpruned topology is still good
    folder = copy(made / "topo", tmp_path / "topo2")
    (folder / "topology_pruned.json").unlink()
    fails(lambda: read_topology(folder, pruned=True), TopologyFormatError, "--prune")


def test_good_topologies_load_as_written(made: Path) -> None:
    folder = made / "topo"
    for pruned, suffix in ((False, ""), (True, "_pruned")):
        topo = read_topology(folder, pruned=pruned)
        np.testing.assert_array_equal(topo.labels, np.load(folder / f"regions{suffix}.npy"))
        doc = json.loads((folder / f"topology{suffix}.json").read_text())
        assert list(topo.nodes) == doc["nodes"] and list(topo.links) == doc["links"]
        assert topo.statistics.as_dict() == doc["graph"]["statistics"]
        assert topo.spec.resolution == doc["graph"]["resolution"]
        tables = read_plan_tables(folder, pruned=pruned)
        assert tables is not None and topo.tables is not None
        assert tables.plans == topo.tables.plans
        with np.load(folder / f"plans{suffix}.npz") as z:
            assert len(tables.plans) == len(z["pairs"]) and len(tables.moves) == len(z["triples"])
            cells = np.concatenate([c for c, _ in tables.moves.values()])
            np.testing.assert_array_equal(np.sort(cells), np.sort(z["cells"]))


def test_a_folder_without_plan_tables_still_reads(made: Path, tmp_path: Path) -> None:
    folder = copy(made / "topo", tmp_path / "topo")
    (folder / "plans.npz").unlink()
    assert read_plan_tables(folder) is None
    assert read_topology(folder).regions == read_topology(made / "topo").regions


# -- sonar models --------------------------------------------------------------------------------


def _meta_edit(**changes: Any) -> Callable[[Arrays], None]:
    def change(a: Arrays) -> None:
        meta = json.loads(a["metadata"].tobytes())
        meta.update(changes)
        a["metadata"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)

    return change


MODEL_DAMAGE: dict[str, Callable[[Path], object]] = {
    "empty file": lambda p: p.write_bytes(b""),
    "empty zip": lambda p: zipfile.ZipFile(p, "w").close(),
    "truncated": truncate,
    "NaN weight": lambda p: npz_edit(p, first_nan("w0")),
    "inf bias": lambda p: npz_edit(p, lambda a: a["b1"].flat.__setitem__(0, np.inf)),
    "NaN mean": lambda p: npz_edit(p, first_nan("mean")),
    "std 0": lambda p: npz_edit(p, lambda a: a["std"].flat.__setitem__(0, 0.0)),
    "missing w1": lambda p: npz_edit(p, _drop("w1")),
    "missing b0": lambda p: npz_edit(p, _drop("b0")),
    "missing metadata": lambda p: npz_edit(p, _drop("metadata")),
    "layers do not chain": lambda p: npz_edit(p, lambda a: a.update(w1=a["w1"][:, :-1])),
    "two outputs": lambda p: npz_edit(p, lambda a: a.update(w2=np.vstack([a["w2"], a["w2"]]))),
    "bias of another width": lambda p: npz_edit(p, lambda a: a.update(b0=a["b0"][:-1])),
    "seven inputs": lambda p: npz_edit(
        p, lambda a: a.update(w0=np.hstack([a["w0"], a["w0"][:, :1]]))
    ),
    "int weights": lambda p: npz_edit(p, lambda a: a.update(w0=a["w0"].astype(np.int32))),
    "more layers than arrays": lambda p: npz_edit(p, _meta_edit(layers=5)),
    "layers text": lambda p: npz_edit(p, _meta_edit(layers="3")),
    "ring of 2": lambda p: npz_edit(p, _meta_edit(count=2)),
    "ring missing": lambda p: npz_edit(p, _meta_edit(count=None)),
    "range NaN": lambda p: npz_edit(p, _meta_edit(max_range=float("nan"))),
    "range absurd": lambda p: npz_edit(p, _meta_edit(max_range=1e6)),
    "metadata not JSON": lambda p: npz_edit(
        p, set_item("metadata", np.frombuffer(b"{oops", dtype=np.uint8))
    ),
    "absurd size": lambda p: npz_replace(p, "w0", huge_header()),
}


@pytest.mark.parametrize("damage", list(MODEL_DAMAGE))
def test_damaged_sonar_model_is_refused_naming_it(tmp_path: Path, damage: str) -> None:
    model = tmp_path / "model.npz"
    model.write_bytes(default_model_path(24).read_bytes())
    MODEL_DAMAGE[damage](model)
    message = fails(lambda: SonarNetwork.load(model), ModelError, "model.npz")
    assert "train-net" in message


def test_good_models_load_as_written(tmp_path: Path) -> None:
    net = SonarNetwork.load(count=24)
    with np.load(default_model_path(24)) as z:
        for i, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            np.testing.assert_array_equal(w, z[f"w{i}"])
            np.testing.assert_array_equal(b, z[f"b{i}"])
        np.testing.assert_array_equal(net.mean, z["mean"])
    net.save(tmp_path / "m.npz")
    back = SonarNetwork.load(tmp_path / "m.npz", count=24)
    ranges = np.random.default_rng(0).uniform(0.3, 6.5, (2, 24)).astype(np.float32)
    np.testing.assert_array_equal(back.local_maps(ranges), net.local_maps(ranges))


# -- TUM trajectories and relation files ---------------------------------------------------------

GOOD_TUM = "".join(f"{t:.1f} {0.1 * t:.3f} 1.5 0 0 0 0 1\n" for t in range(5))
TUM_DAMAGE = {
    "NaN": ("5.0 nan 1.5 0 0 0 0 1\n", "'nan' is not finite"),
    "inf": ("5.0 1.0 inf 0 0 0 0 1\n", "'inf' is not finite"),
    "too few columns": ("5.0 1.0\n", "found 2 values"),
    "too many columns": ("5.0 1 1 0 0 0 0 1 9\n", "found 9 values"),
    "not a number": ("5.0 1.0 1.5 0 0 0 0 one\n", "'one' is not a number"),
    "time backwards": ("0.5 1.0 1.5 0 0 0 0 1\n", "does not increase"),
    "time repeated": ("4.0 1.0 1.5 0 0 0 0 1\n", "does not increase"),
    "zero quaternion": ("5.0 1.0 1.5 0 0 0 0 0\n", "quaternion"),
}


@pytest.mark.parametrize("damage", list(TUM_DAMAGE))
def test_damaged_tum_names_file_and_line(tmp_path: Path, damage: str) -> None:
    line, what = TUM_DAMAGE[damage]
    path = tmp_path / "traj.tum"
    path.write_text(GOOD_TUM + line)
    fails(lambda: read_tum(path), TrajectoryError, "traj.tum", "line 6", what)


RELATION_DAMAGE = {
    "NaN": ("3.0 4.0 nan 0 0 0 0 0\n", "'nan' is not finite"),
    "inf time": ("inf 4.0 0 0 0 0 0 0\n", "'inf' is not finite"),
    "too few columns": ("3.0 4.0\n", "found 2 values"),
    "not a number": ("3.0 4.0 x 0 0 0 0 0\n", "'x' is not a number"),
}


@pytest.mark.parametrize("damage", list(RELATION_DAMAGE))
def test_damaged_relations_name_file_and_line(tmp_path: Path, damage: str) -> None:
    line, what = RELATION_DAMAGE[damage]
    path = tmp_path / "rel.txt"
    path.write_text("1.0 2.0 0.4 0 0 0 0 0\n" + line)
    fails(lambda: read_relations(path), ThrunmapError, "rel.txt", "line 2", what)


def test_good_text_files_load_as_written(tmp_path: Path) -> None:
    path = tmp_path / "traj.tum"
    path.write_text(GOOD_TUM + "5.0 0.5 1.5 0 0 0 0.7071067812 0.7071067812\n")
    track = read_tum(path)
    assert track.times == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    assert track.poses[3].x == 0.3 and track.poses[-1].theta == pytest.approx(np.pi / 2)
    # a quaternion that is not of unit norm is normalised
    path.write_text("0 0 0 0 0 0 2 2\n")
    assert read_tum(path).poses[0].theta == pytest.approx(np.pi / 2)


# -- the commands: one line, exit 1 --------------------------------------------------------------


def test_commands_print_one_error_line_for_damaged_files(made: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    folder = copy(made / "map", tmp_path / "map")
    npz_edit(folder / "map.npz", first_nan("probabilities"))
    topo = copy(made / "topo", tmp_path / "topo")
    np.save(topo / "regions.npy", np.load(topo / "regions.npy")[:-3, :-2])
    tum = tmp_path / "t.tum"
    tum.write_text(GOOD_TUM + "5.0 nan 0 0 0 0 0 1\n")
    rel = tmp_path / "r.txt"
    rel.write_text("1.0 2.0 0.4 0 0 0 0 0\n")
    cases = [
        (["extract-topology", str(folder), "-o", str(tmp_path / "t")], "map.npz"),
        (["plan", str(topo), "--from", "3,4", "--to", "25,12"], "regions.npy"),
        (["evaluate-loss", str(topo), "-o", str(tmp_path / "loss")], "regions.npy"),
        (["score-relations", str(tum), str(rel)], "t.tum"),
    ]
    for args, name in cases:
        result = runner.invoke(main, args)
        assert result.exit_code == 1, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("Error: ") and name in lines[0], lines
    assert not (tmp_path / "t").exists() and not (tmp_path / "loss").exists()
