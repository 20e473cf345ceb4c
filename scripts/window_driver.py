"""Driving Blender's real window from a script (the GUI tests, the window benchmarks), run as
blender --enable-event-simulate --python SCRIPT under xvfb-run: the window and its largest 3D
viewport, simulated key presses, a context for operators in that viewport, and steps run from
a timer (a generator yielding the seconds to wait) so that the window goes on drawing and
handling events between them."""
import os
import sys
import traceback

import bpy


def window():
    return bpy.context.window_manager.windows[0]


def view3d():
    """(area, window region) of the largest 3D viewport."""
    areas = [a for a in window().screen.areas if a.type == 'VIEW_3D']
    area = max(areas, key=lambda a: a.width * a.height)
    return area, next(r for r in area.regions if r.type == 'WINDOW')


def press(key, x, y, **modifiers):
    for value in ('PRESS', 'RELEASE'):
        window().event_simulate(type=key, value=value, x=x, y=y, **modifiers)


def override():
    """A context of the largest 3D viewport, for operators run as from there."""
    area, region = view3d()
    return bpy.context.temp_override(window=window(), area=area, region=region)


def run(steps):
    """Runs the generator steps from a timer, each next() after the seconds the last yielded;
    Blender exits when it ends (status 0) or raises (status 1, the traceback printed)."""
    def tick():
        try:
            return next(steps)
        except StopIteration:
            sys.stdout.flush()
            os._exit(0)
        except BaseException:
            traceback.print_exc()
            sys.stdout.flush()
            os._exit(1)
    bpy.app.timers.register(tick, first_interval=1.0)
