"""The sidebar panels draw without a window: each panel's draw() runs against a stand-in layout
(support.CheckingLayout) that checks every property, operator and list it is asked to show
really exists."""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import support  # noqa: E402
from support import addon, check, draw_all, scene  # noqa: E402


scene.clear_scene()
bpy.ops.mesh.primitive_monkey_add()
unbound = draw_all(bpy.context)
check(("label", "Not bound") in unbound and ("operator", "object.tetdeform_bind") in unbound,
      "an unbound mesh shows 'Not bound' and the Bind button")
scene.clear_scene()
bar, _ = scene.bar_scene(degrees=45)
scene.activate(bar)
scene.solve(bar)
shown = draw_all(bpy.context)
labels = [text for kind, text in shown if kind == "label"]
check(any(text.startswith("Bound:") for text in labels), "a bound mesh shows its tets")
check("Inverted tets" in labels and "Volume ratio" in labels, "the last solve's figures are shown")
check(("list", "handles") in shown and ("prop_search", "anchor_group") in shown,
      "anchors and the handle list are shown")
check(("prop", "volume_stiffness") in shown and ("operator", "wm.context_set_float") in shown,
      "Volume Stiffness is shown with its Pure LSD button")
bar.data.vertices.add(1)
check(any(text.startswith("Stale bind") for kind, text in draw_all(bpy.context) if kind == "label"),
      "a stale bind is flagged in the panel")
check(("operator", "object.tetdeform_bake") in shown and ("prop", "output") in shown,
      "the Bake Handles panel shows its settings and button")
check(("operator", "object.tetdeform_morph") in shown and ("list", "targets") in shown,
      "the Morph panel shows its To list and button")
check(("operator", "object.tetdeform_morph_bake") in shown
      and ("operator", "object.tetdeform_morph_bake_clear") in shown,
      "the Bake Morph panel shows its buttons")
check(("operator", "object.tetdeform_live") in shown and ("prop", "budget") in shown,
      "the Live panel shows its button and budget")
scene.clear_scene()
bar, _ = scene.bar_scene(degrees=45)
scene.activate(bar)
scene.simple_deform_key(bar, 'TWIST', 45.0)
shown = draw_all(bpy.context)
check(("operator", "object.tetdeform_example_toggle") in shown and ("prop", "include_rest") in shown,
      "Learn from Examples lists the shape keys to tick and the rest-pose option")
bar.tetdeform_learning.use = True
bpy.ops.object.tetdeform_example_toggle(key="Twist")
scene.solve(bar)
labels = [text for kind, text in draw_all(bpy.context) if kind == "label"]
check("Rest" in labels and "Twist" in labels, "Last Solve lists the learned weights")
check(("prop_search", "bone") not in draw_all(bpy.context), "an Empty control has no Bone field")
rig = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
bpy.context.collection.objects.link(rig)
bar.tetdeform.handles[0].control = rig
check(("prop_search", "bone") in draw_all(bpy.context),
      "an armature control shows the Bone field, searched among its bones")
scene.clear_scene()
bar, _ = scene.bar_scene(degrees=0)
scene.activate(bar)
bar.tetdeform_morph.targets.add().shape_key = scene.simple_deform_key(bar, 'TWIST', 45.0)
bar.tetdeform_morph.inbetweens, bar.tetdeform_morph.crossfade_tolerance = 1, 0.0
bpy.ops.object.tetdeform_morph()
shown = draw_all(bpy.context)
check(("operator", "object.tetdeform_morph_clear") in shown
      and ("operator", "object.tetdeform_morph_clean") not in shown,
      "the Morph panel shows Clear Morph, and no broken drivers")
support.delete_key_by_hand(bar, f"{addon.morph.DEFAULT_NAME} 001")
shown = draw_all(bpy.context)
check(("label", "Broken drivers: 1 (in-betweens deleted by hand)") in shown
      and ("operator", "object.tetdeform_morph_clean") in shown,
      "an in-between deleted by hand: the panel counts its broken driver and offers the button")
print("test_ui: all passed")
