"""Morph refusals that say what was found (issue 19, item 9): a To key that is the Basis mirrored
is inside out, and is called so, with how to fix it (it was refused with "Press Bind again" or
blamed on self-intersection, "...intersect itself there?. Does the shape intersect itself?"); a
To key that passes through itself is refused naming where. Nothing is changed by either."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import check, positions, scene  # noqa: E402

helpers = support.helpers


def bound_bar():
    scene.clear_scene()
    bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16), size=(1.0, 1.0, 4.0))
    bar = bpy.context.active_object
    scene.bind(bar, 'TETRAHEDRALIZE', quality=2.0, max_volume=0.0005)
    bar.shape_key_add(name="Basis")
    return bar


def add_key(bar, name, points):
    key = bar.shape_key_add(name=name, from_mix=False)
    key.data.foreach_set("co", np.asarray(points, dtype=np.float32).ravel())
    return key


def morph_refusal(bar, key_name):
    """The message Morph to key_name is refused with; checks that nothing was changed."""
    settings = bar.tetdeform_morph
    settings.targets.clear()
    settings.targets.add().shape_key = key_name
    settings.inbetweens = 3
    keys_before = [k.name for k in bar.data.shape_keys.key_blocks]
    scene.activate(bar)
    try:
        bpy.ops.object.tetdeform_morph()
    except RuntimeError as error:
        message = str(error).strip()
        print(f"  refused: {message}")
    else:
        raise AssertionError(f"Morph to '{key_name}' was not refused")
    check([k.name for k in bar.data.shape_keys.key_blocks] == keys_before,
          "no shape key was added or removed")
    check(settings.name not in bar.keys(), "no slider was made")
    return message


def mirrored_key():
    print("morph refusals 1: a To key that is the Basis mirrored is called mirrored")
    bar = bound_bar()
    add_key(bar, "Mirrored", positions(bar) * [-1.0, 1.0, 1.0])
    message = morph_refusal(bar, "Mirrored")
    check(message.startswith("Error: The key 'Mirrored' is mirrored (inside out), so no "
                             "flip-free tets fill it: "), "it says the key is mirrored")
    check("the target surface is inside out (mirrored): it encloses a volume of -4 where the "
          "rest shape encloses 4." in message, "with the volumes found")
    check("Shape Key Specials > Mirror Shape Key" in message and "scale by -1" in message,
          "and how to fix it")
    check("intersect" not in message and "Press Bind again" not in message,
          "blaming neither self-intersection nor the bind")
    check("?" not in message and message.endswith("Nothing was changed"),
          "no question, no stray punctuation")


def self_intersecting_key():
    print("morph refusals 2: a To key that passes through itself is refused saying where")
    bar = bound_bar()
    folded = positions(bar)
    top = folded[:, 2] > 2.9
    folded[top] += [0.3, 0.0, -2.5]  # the top pushed down into the bar
    add_key(bar, "Folded", folded)
    message = morph_refusal(bar, "Folded")
    check(message.startswith("Error: No flip-free tets fill the key 'Folded': compatible_state: "
                             "no flip-free interior found for the target: the target surface "
                             "intersects itself: "), "it says the key intersects itself first")
    found = message.split("first the triangles through vertices ")[1].split(";")[0].split()
    vertices = [int(v) for v in found if v != "and"]
    check(len(vertices) == 6 and max(vertices) < len(bar.data.vertices),
          f"naming the two faces by vertices of the mesh ({' '.join(found)})")
    check(message.endswith("Move those faces apart in the shape (the vertex numbers are the "
                           "mesh's). Nothing was changed"), "and what to do")
    check("?" not in message and "mirrored" not in message, "no question, no other cause")


mirrored_key()
self_intersecting_key()
print("test_morph_refusals: all passed")
