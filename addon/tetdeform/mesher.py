"""TetGen in a child process: the tetdeform_mesher executable next to this file.

A crash, abort, failed assert or endless loop inside TetGen would take the calling process down
with it (Blender, with the user's unsaved work). Here it ends the child only and becomes an
error: the signal by name, "TetGen did not finish within N s", or TetGen's own message. Input
errors (the surface check, options) come back as ValueError and TetGen's failures as
RuntimeError, with the same text the in-process call throws.

The request and reply formats are those of native/tools/tetdeform_mesher.cpp.
"""
import os
import signal
import stat
import struct
import subprocess
import threading
import time

import numpy as np

# Seconds a tetrahedralization may take before the mesher is stopped. Minutes-long runs are
# almost always a refinement that does not end (tests/python/test_mesher_isolation.py has one).
DEFAULT_TIME_LIMIT = 120.0
EXECUTABLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "tetdeform_mesher")



class TimeLimitReached(RuntimeError):
    """The mesher was stopped at its time limit (the limit in seconds is .limit)."""

    def __init__(self, message, limit):
        super().__init__(message)
        self.limit = limit


_MAGIC = b"TDMESH1\n"
_KINDS = {"tetrahedralize": 0, "user_cage": 1}
_POLL_SECONDS = 0.1  # how often a cancel token is looked at while the mesher runs
_STDERR_CHARS = 600  # of the mesher's own stderr (e.g. an assert) quoted in the message


def _request(kind, V, F, quality, max_volume, max_relative_volume, weld_tolerance,
             preserve_surface):
    header = _MAGIC + struct.pack("<i4di", _KINDS[kind], quality, max_volume, max_relative_volume,
                                  weld_tolerance, int(preserve_surface))
    return b"".join((header, struct.pack("<qq", len(V), len(F)),
                     np.ascontiguousarray(V, "<f8").tobytes(),
                     np.ascontiguousarray(F, "<i4").tobytes()))


def _reply(data):
    """(vertices, tets, num_surface_vertices), or raises the error the mesher reported."""
    def malformed():
        return RuntimeError(f"tetrahedralize: the mesher gave a malformed reply ({len(data)} bytes)")
    if len(data) < 20 or data[:8] != _MAGIC:
        raise malformed()
    status, = struct.unpack_from("<i", data, 8)
    if status in (1, 2):
        length, = struct.unpack_from("<q", data, 12)
        if length != len(data) - 20:
            raise malformed()
        raise (ValueError if status == 1 else RuntimeError)(data[20:].decode("utf-8", "replace"))
    if status != 0 or len(data) < 32:
        raise malformed()
    nv, nt, num_surface = struct.unpack_from("<qqi", data, 12)
    if nv < 0 or nt < 0 or len(data) != 32 + 24 * nv + 16 * nt:
        raise malformed()
    vertices = np.frombuffer(data, "<f8", 3 * nv, 32).reshape(nv, 3).astype(np.float64)
    tets = np.frombuffer(data, "<i4", 4 * nt, 32 + 24 * nv).reshape(nt, 4).astype(np.int32)
    return vertices, tets, num_surface


def _executable():
    """The mesher's path, made executable if an installer dropped the mode bits (Python's
    zipfile, which Blender installs add-ons with, does)."""
    if not os.path.isfile(EXECUTABLE):
        raise RuntimeError(f"tetrahedralize: the mesher {EXECUTABLE} is missing: build it with "
                           "bash scripts/setup.sh, or install a zip that contains it")
    if not os.access(EXECUTABLE, os.X_OK):
        try:
            mode = os.stat(EXECUTABLE).st_mode
            os.chmod(EXECUTABLE, mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        except OSError as error:
            raise RuntimeError(f"tetrahedralize: the mesher {EXECUTABLE} is not executable and "
                               f"cannot be made so ({error})") from None
    return EXECUTABLE


def _crash_message(who, code, stderr):
    try:
        name = signal.Signals(-code).name
        what = signal.strsignal(-code)
    except ValueError:
        name, what = f"signal {-code}", "unknown signal"
    said = stderr.decode("utf-8", "replace").strip()[-_STDERR_CHARS:]
    return (f"{who}: TetGen crashed ({name}: {what}); the mesher process ended, this one "
            "is unaffected. The surface probably has nearly touching or nearly flat parts, or "
            "extreme coordinates: "
            "remesh, smooth or rescale it, change the quality or volume bounds, or use a cage"
            + (f". TetGen said: {said}" if said else ""))


def run(kind, V, F, quality, max_volume, max_relative_volume, weld_tolerance=0.0,
        preserve_surface=True, time_limit=None, cancel=None):
    """Runs the mesher on the surface V, F (checked arrays) and returns (vertices, tets,
    num_surface_vertices). kind: "tetrahedralize" or "user_cage". time_limit: seconds (None: the
    DEFAULT_TIME_LIMIT); cancel: a CancelToken whose cancel() stops the mesher."""
    limit = DEFAULT_TIME_LIMIT if time_limit is None else float(time_limit)
    if not limit > 0:
        raise ValueError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    who = "cage: tetrahedralize" if kind == "user_cage" else "tetrahedralize"
    request = _request(kind, V, F, quality, max_volume, max_relative_volume, weld_tolerance,
                       preserve_surface)
    child = subprocess.Popen([_executable()], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    # One communicate() in a thread of its own writes the whole request and reads the reply;
    # this one waits for it in steps to look at the token. (Called again after a timeout,
    # communicate() would not go on writing: a request larger than the pipe never arrived.)
    talk = {}

    def talker():
        try:
            talk["reply"] = child.communicate(request)
        except BaseException as error:  # re-raised below, in the caller's thread
            talk["error"] = error
    thread = threading.Thread(target=talker, name="tetdeform mesher pipe", daemon=True)
    thread.start()
    deadline = time.monotonic() + limit
    try:
        while True:
            left = deadline - time.monotonic()
            thread.join(min(_POLL_SECONDS, left) if cancel is not None else left)
            if not thread.is_alive():
                break
            if cancel is not None and cancel.cancelled:
                raise RuntimeError(f"{who}: cancelled")
            if time.monotonic() >= deadline:
                raise TimeLimitReached(
                    f"{who}: TetGen did not finish within {limit:g} s (its "
                    "refinement may not end on this surface): lower the quality, raise the "
                    "volume bounds, simplify the surface or use a cage; or allow more "
                    "time (time_limit)", limit)
    finally:
        if child.poll() is None:
            child.kill()  # communicate() then sees the pipes close and returns
        thread.join()
    if "error" in talk:
        raise talk["error"]
    out, err = talk["reply"]
    if child.returncode < 0:
        raise RuntimeError(_crash_message(who, child.returncode, err))
    if child.returncode != 0 or not out:
        said = err.decode("utf-8", "replace").strip()[-_STDERR_CHARS:]
        raise RuntimeError(f"{who}: the mesher exited with status {child.returncode}"
                           + (f": {said}" if said else " without a reply"))
    return _reply(out)
