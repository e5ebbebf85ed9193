"""extract-topology on the 20 room-segmentation benchmark maps of Bormann et al. (ICRA 2016).

Data: $THRUNMAP_DATA/room_segmentation/ (THRUNMAP_DATA defaults to ../shared/data, see
bench/_data.py; academic and non-commercial use, see its README). Skipped when absent.
Each map is segmented without and with furniture, at 0.05 m per pixel, free = grey >= 250.
Recall and precision exactly as the README defines them (the benchmark's own evaluation):
GT rooms are the 8-connected components of GT pixels with grey > 250, segments and rooms of
<= 100 px are ignored; recall = mean over rooms of max_s overlap(s, g) / |g|, precision = mean
over segments of max_g overlap(s, g) / |s|. One parameter set for all maps: the defaults.
Published: the benchmark's Voronoi segmentation about 95.0 % recall / 94.8 % precision without
furniture and 86.6 % / 94.5 % with, about 13 s per map; MAORIS about 94.6 % / 97.7 %.
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

import numpy as np
from _data import data_dir, skipped
from PIL import Image
from scipy import ndimage

from thrunmap.topology import extract_topology

RESOLUTION = 0.05
MIN_PX = 100  # segments and rooms of at most this many pixels are ignored


def grey(path: Path) -> np.ndarray:
    with Image.open(path) as img:
        return np.asarray(img.convert("L"))


def ground_truth(path: Path) -> np.ndarray:
    labels, _ = ndimage.label(grey(path) > 250, structure=np.ones((3, 3), bool))
    return labels


def score(segments: np.ndarray, rooms: np.ndarray) -> tuple[float, float]:
    """Per-room mean recall and per-segment mean precision (the README's definitions)."""
    seg_ids, seg_sizes = np.unique(segments[segments > 0], return_counts=True)
    room_ids, room_sizes = np.unique(rooms[rooms > 0], return_counts=True)
    seg_ids, seg_sizes = seg_ids[seg_sizes > MIN_PX], seg_sizes[seg_sizes > MIN_PX]
    room_ids, room_sizes = room_ids[room_sizes > MIN_PX], room_sizes[room_sizes > MIN_PX]
    both = (segments > 0) & (rooms > 0)
    pairs, counts = np.unique(np.stack([segments[both], rooms[both]]), axis=1, return_counts=True)
    overlap: dict[tuple[int, int], int] = {
        (int(s), int(g)): int(k) for (s, g), k in zip(pairs.T, counts, strict=True)
    }
    best_for_room = {int(g): 0 for g in room_ids}
    best_for_seg = {int(s): 0 for s in seg_ids}
    for (s, g), k in overlap.items():
        if g in best_for_room and s in best_for_seg:
            best_for_room[g] = max(best_for_room[g], k)
            best_for_seg[s] = max(best_for_seg[s], k)
    recall = float(
        np.mean([best_for_room[int(g)] / n for g, n in zip(room_ids, room_sizes, strict=True)])
    )
    precision = float(
        np.mean([best_for_seg[int(s)] / n for s, n in zip(seg_ids, seg_sizes, strict=True)])
    )
    return recall, precision


def main() -> int:
    data = data_dir() / "room_segmentation"
    if not (data / "maps.csv").exists():
        return skipped("room_segmentation/maps.csv")
    with open(data / "maps.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    results = []
    print(
        f"{'map':18s} {'rooms':>5s} | {'segs':>4s} {'recall':>7s} {'prec.':>7s} {'s':>5s} | "
        f"furnished: {'segs':>4s} {'recall':>7s} {'prec.':>7s} {'s':>5s}"
    )
    for row in rows:
        rooms = ground_truth(data / row["gt_file"])
        line = [row["map"], row["gt_rooms"]]
        per_map = []
        for key in ("map_file", "furnished_file"):
            free = grey(data / row[key])[::-1] >= 250
            t0 = time.perf_counter()
            topo = extract_topology(free, RESOLUTION)
            seconds = time.perf_counter() - t0
            segments = (topo.labels[::-1] + 1).astype(np.int64)  # back to image rows; 0 = none
            recall, precision = score(segments, rooms)
            per_map += [topo.regions, recall, precision, seconds]
        results.append(per_map)
        print(
            f"{line[0]:18s} {line[1]:>5s} | {per_map[0]:4d} {per_map[1]:7.1%} {per_map[2]:7.1%} "
            f"{per_map[3]:5.2f} | furnished: {per_map[4]:4d} {per_map[5]:7.1%} "
            f"{per_map[6]:7.1%} {per_map[7]:5.2f}"
        )
    a = np.array(results, dtype=float)
    print(
        f"{'mean':18s} {'':>5s} | {a[:, 0].mean():4.1f} {a[:, 1].mean():7.1%} "
        f"{a[:, 2].mean():7.1%} {a[:, 3].mean():5.2f} | furnished: {a[:, 4].mean():4.1f} "
        f"{a[:, 5].mean():7.1%} {a[:, 6].mean():7.1%} {a[:, 7].mean():5.2f}"
    )
    print(
        "published: Voronoi (benchmark) 95.0 % / 94.8 % without furniture, 86.6 % / 94.5 % "
        "with, about 13 s per map; MAORIS 94.6 % / 97.7 %"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
