"""wireplan for Blender: Object ▸ Plan wireframe print runs the wireplan CLI on the active
object and builds the print order as a wireframe object. Plans nothing in Python.

Loads as a Blender 4.2+ extension (blender_manifest.toml) and as a legacy add-on
(bl_info below).
"""

bl_info = {
    "name": "wireplan",
    "author": "wireplan developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D Viewport > Object > Plan wireframe print",
    "description": "Plan a wireframe print for a 5-axis printer with the wireplan CLI",
    "category": "Object",
}

if "bpy" in locals():
    import importlib

    for _m in (cli, build, operators, panel):  # noqa: F821 - reloading
        importlib.reload(_m)

import bpy

from . import build, cli, operators, panel


def register():
    for cls in operators.classes:
        bpy.utils.register_class(cls)
    panel.register()
    bpy.app.handlers.load_pre.append(operators.cancel_on_load)


def unregister():
    operators.BACKGROUND.cancel()
    if operators.cancel_on_load in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(operators.cancel_on_load)
    panel.unregister()
    for cls in reversed(operators.classes):
        bpy.utils.unregister_class(cls)
