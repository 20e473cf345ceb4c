"""Benchmark of deformation transfer (Eq. 7) through the Python API: a ~100k-tet bar bent 90
degrees and twisted 90 degrees (bottom anchored) transferred onto a 1.5x thicker compatible bar
(same tets) and, by overlap, onto a TetGen bar of other tets; against the plain edit of the same
mesh in the same run. Appends JSON lines to the file given (bench/results/apps.jsonl).

    PYTHONPATH=addon /usr/bin/python3.11 scripts/bench_transfer.py bench/results/apps.jsonl
"""
import json
import statistics
import sys
import time

import numpy as np

import tetdeform as td

REPEATS = 3


def bend_twist(length, width=1.0, bend=90.0, twist=90.0):
    a, b = np.radians(bend), np.radians(twist)
    r = length / a
    twist_m = np.eye(4)
    twist_m[:3, :3] = [[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]]
    bend_m = np.eye(4)
    bend_m[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    to_origin, to_end = np.eye(4), np.eye(4)
    to_origin[:3, 3] = (-width / 2, -width / 2, -length)
    to_end[:3, 3] = (width / 2 + r * (1 - np.cos(a)), width / 2, r * np.sin(a))
    return to_end @ bend_m @ twist_m @ to_origin


def median_run(function):
    times, result = [], None
    for _ in range(REPEATS):
        started = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


def main(out):
    length = 4.0
    source = td.bar((16, 16, 64), (1.0, 1.0, length))
    z = source.vertices[:, 2]
    bottom, top = np.flatnonzero(z < 1e-9), np.flatnonzero(z > length - 1e-9)
    edit_seconds, edit = median_run(lambda: td.deform(source, bottom, top, bend_twist(length)))
    assert edit.ok
    thick = source.vertices.copy()
    thick[:, :2] = 0.5 + 1.5 * (thick[:, :2] - 0.5)
    compatible = td.TetMesh(thick, source.tets)
    faces = td.boundary_faces(source.tets)
    used = np.unique(faces)
    remap = np.zeros(source.num_vertices, dtype=np.int32)
    remap[used] = np.arange(len(used))
    other = td.tetrahedralize(source.vertices[used], remap[faces],
                              max_volume=source.volume / source.num_tets)
    cases = [("compatible 1.5x", compatible, bottom, "compatible"),
             ("overlap, TetGen tets", other,
              np.flatnonzero(other.vertices[:, 2] < 1e-9), "overlap")]
    rows = []
    for name, target, anchors, correspondence in cases:
        seconds, result = median_run(lambda: td.transfer(
            source, edit.positions, target, anchors=anchors, correspondence=correspondence))
        s = result.stats
        rows.append({"bench": "transfer", "case": name, "source_tets": source.num_tets,
                     "target_tets": target.num_tets, "status": s["status"],
                     "iterations": s["iterations"], "seconds": round(seconds, 3),
                     "plain_edit_seconds": round(edit_seconds, 3),
                     "ratio_to_edit": round(seconds / edit_seconds, 2),
                     "inverted": s["inverted"], "volume_ratio": round(s["volume_ratio"], 4),
                     "unmatched": s["unmatched"], "repeats": REPEATS})
        print(json.dumps(rows[-1]))
    with open(out, "a") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "bench/results/apps.jsonl")
