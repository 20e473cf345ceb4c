"""What a Mesh bind costs as a function of surface size, run headless by scripts/bench.sh:

    blender -b --factory-startup --python-exit-code 1 --python scripts/bench_bind.py -- \
        --out bench/results/bind.jsonl [--sizes 64 128 ...] [--repeats 1]

UV spheres of radius 1 (Blender's primitive, `size` segments and size/2 rings), each bound as a
mesh at the default Quality 2 (TetGen in the mesher process) and in the default Voxel Cage
(resolution 16). Per sphere: vertices, triangles, tets and tet vertices, the seconds of the
surface check, of TetGen (the mesher's wall time) and of the whole Bind operator, the mesher's
peak memory, and the Voxel Cage Bind's seconds; for the sizes in --solve-sizes also a Solve (the
bottom cap anchored, the top cap turned 30 degrees) with its seconds and the memory it added to
Blender's peak. These rows are what binding.py's cost estimate is fitted to (docs/addon.md,
"What a bind costs").

Memory: the mesher's peak is its VmHWM (/proc), read every 20 ms while it runs (a child's
getrusage would count the Blender it was forked from); the solve's is Blender's VmHWM above its
resident size before, after resetting the peak (/proc/self/clear_refs).
"""
import argparse
import os
import statistics
import sys
import threading
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import demo_scene as scene  # noqa: E402

addon = scene.enable_addon()
api, helpers = addon.api, addon.helpers


def sphere(segments):
    scene.clear_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=segments // 2, radius=1.0)
    obj = bpy.context.active_object
    obj.tetdeform.bind_time_limit = 1800.0  # what is measured is the time, whatever the load
    return obj


def _status_kb(path, field):
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:  # the process ended between the listing and the read
        pass
    return 0


def _cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read()
    except OSError:
        return b""


class MesherPeak:
    """The largest VmHWM of a tetdeform_mesher child seen while the body runs (MB)."""

    def __enter__(self):
        self.peak_kb, self._done = 0, threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def _poll(self):
        me, child = os.getpid(), None
        while not self._done.wait(0.05):
            if child is None:
                child = next((pid for pid in filter(str.isdigit, os.listdir("/proc"))
                              if _status_kb(f"/proc/{pid}/status", "PPid") == me and
                              b"tetdeform_mesher" in _cmdline(pid)), None)
            if child is not None:
                hwm = _status_kb(f"/proc/{child}/status", "VmHWM")
                if hwm == 0:  # it ended: the next run starts another
                    child = None
                self.peak_kb = max(self.peak_kb, hwm)

    def __exit__(self, *_exc):
        self._done.set()
        self._thread.join()

    @property
    def mb(self):
        return self.peak_kb / 1024.0


def added_peak_mb(run):
    """(seconds, value, MB) of run(): the time and how far it raised Blender's peak memory."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    before = _status_kb("/proc/self/status", "VmRSS")
    start = time.perf_counter()
    value = run()
    seconds = time.perf_counter() - start
    return seconds, value, (_status_kb("/proc/self/status", "VmHWM") - before) / 1024.0


def median_seconds(run, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        value = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def bind_seconds(obj, mode, repeats):
    """Median seconds of the Bind operator on obj in mode (the bind is removed after each)."""
    obj.tetdeform.bind_mode = mode

    def run():
        scene.activate(obj)
        if bpy.ops.object.tetdeform_bind() != {'FINISHED'}:
            raise RuntimeError(f"Bind ({mode}) failed on {obj.name}")
        tets = helpers.bind_summary(obj)[1]
        helpers.remove_bind(obj)
        return tets
    return median_seconds(run, repeats)


def solve_cost(obj):
    """(seconds, MB added to the peak, status, inverted) of a Solve turning the top cap 30
    degrees about x with the bottom cap anchored."""
    z = helpers.vertex_positions(obj.data)[:, 2]
    for name, members in (("Bottom", np.flatnonzero(z < -0.8)), ("Top", np.flatnonzero(z > 0.8))):
        obj.vertex_groups.new(name=name).add(members.tolist(), 1.0, 'REPLACE')
    obj.tetdeform.anchor_group = "Bottom"
    bpy.ops.object.empty_add(location=(0.0, 0.0, 0.9))
    empty = bpy.context.active_object
    handle = obj.tetdeform.handles.add()
    handle.vertex_group, handle.control = "Top", empty
    empty.rotation_euler = (np.radians(30.0), 0.0, 0.0)
    bpy.context.view_layer.update()
    scene.activate(obj)
    seconds, result, mb = added_peak_mb(bpy.ops.object.tetdeform_solve)
    if result != {'FINISHED'}:
        raise RuntimeError(f"Solve failed on {obj.name}")
    return seconds, mb, obj.tetdeform.stat_status, obj.tetdeform.stat_inverted


def measure(segments, repeats, solve):
    obj = sphere(segments)
    V, F = helpers.object_surface(obj)
    check_seconds, _report = median_seconds(lambda: api.check_surface(V, F), repeats)
    with MesherPeak() as peak:
        mesher_seconds, mesh = median_seconds(
            lambda: api.tetrahedralize(V, F, quality=2.0, time_limit=1800.0), repeats)
    operator_seconds, _tets = bind_seconds(obj, 'TETRAHEDRALIZE', repeats)
    cage_seconds, cage_tets = bind_seconds(obj, 'VOXEL_CAGE', repeats)
    row = {"case": "bind_uv_sphere", "segments": segments, "vertices": len(V),
           "triangles": len(F), "quality": 2.0, "tets": mesh.num_tets,
           "tet_vertices": mesh.num_vertices, "check_seconds": round(check_seconds, 4),
           "mesher_seconds": round(mesher_seconds, 3),
           "bind_seconds": round(operator_seconds, 3), "mesher_peak_mb": round(peak.mb, 1),
           "voxel_cage_tets": cage_tets, "voxel_cage_bind_seconds": round(cage_seconds, 3),
           "repeats": repeats, "threads": os.cpu_count(),
           "load_average": round(os.getloadavg()[0], 1)}
    if solve:
        obj.tetdeform.bind_mode = 'TETRAHEDRALIZE'
        bpy.ops.object.tetdeform_bind()
        seconds, mb, status, inverted = solve_cost(obj)
        row.update({"solve_seconds": round(seconds, 2), "solve_added_peak_mb": round(mb, 1),
                    "solve_status": status, "solve_inverted": inverted})
    print(row, flush=True)
    return row


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 200, 284, 400, 632])
    parser.add_argument("--solve-sizes", type=int, nargs="*", default=[64, 128, 200])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_known_args(scene.script_args())[0]
    rows = [measure(segments, args.repeats, segments in args.solve_sizes)
            for segments in sorted(args.sizes)]
    scene.append_rows(args.out, rows)


main()
