# SPDX-License-Identifier: GPL-3.0-or-later
"""What the sidebar panels share: the tab, labelled rows and wrapped messages. Labels are kept
short and put in a split column of their own, so that nothing is cut at the sidebar's default
width."""
import textwrap

from . import helpers


# Characters per line of a wrapped message at the sidebar's default width.
_WRAP = 26


def labelled(layout, text, data, name, search=None):
    """A row with the label in a column of its own and the field (or search field) after it."""
    split = layout.split(factor=0.38)
    split.label(text=text)
    if search is None:
        split.prop(data, name, text="")
    else:
        split.prop_search(data, name, search[0], search[1], text="")


def message(layout, text, icon):
    """A sentence wrapped over several label rows (a label row does not wrap by itself)."""
    lines = textwrap.wrap(text, _WRAP)
    for number, line in enumerate(lines):
        layout.label(text=line, icon=icon if number == 0 else 'BLANK1')


class Sidebar:
    """The TetDeform tab of the 3D viewport's sidebar, shown for mesh objects."""
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "TetDeform"

    @classmethod
    def poll(cls, context):
        return helpers.is_mesh_object(context.active_object)
