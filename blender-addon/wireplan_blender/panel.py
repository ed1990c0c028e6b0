"""The add-on's UI: the Object menu entry, the sidebar panel, the operator's dialog layout
and the preferences. Draws only; the work is in operators.py.
"""

import shutil

import bpy
from bpy.props import BoolProperty, StringProperty

from . import operators


class WireplanPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    executable: StringProperty(
        name="wireplan executable",
        description="Path to the wireplan command line tool; empty to find `wireplan` on PATH",
        subtype="FILE_PATH",
        default="",
    )
    keep_graphs: BoolProperty(
        name="Keep collision graphs",
        description="Keep each model's collision graph so that planning it again with other strips, field or outputs "
        "skips the slowest stage (needs a wireplan with --graph-cache)",
        default=True,
    )
    graph_folder: StringProperty(
        name="Graph folder",
        description="Where the collision graphs are kept; empty for the add-on's own user folder",
        subtype="DIR_PATH",
        default="",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "executable")
        layout.prop(self, "keep_graphs")
        row = layout.row()
        row.active = self.keep_graphs
        row.prop(self, "graph_folder")
        if not self.executable.strip():
            found = shutil.which("wireplan")
            if found:
                layout.label(text=f"Using wireplan on PATH: {found}", icon="CHECKMARK")
            else:
                layout.label(text="wireplan is not on PATH: set its path above", icon="ERROR")


def draw_plan_options(layout, op):
    """The operator's dialog and redo panel."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column()
    col.prop(op, "printer")
    col.prop(op, "height")
    col.prop(op, "up_axis")
    col.prop(op, "auto_orient")
    col.prop(op, "cut_base")
    col.prop(op, "flatten_base")
    col.prop(op, "field")
    col.prop(op, "strips")
    col.separator()
    col.prop(op, "remesh")
    sub = col.column()
    sub.active = op.remesh
    sub.prop(op, "remesh_faces")
    col.separator()
    heading = col.column(heading="Write")
    heading.prop(op, "write_gcode")
    heading.prop(op, "write_3mf")
    heading.prop(op, "write_json")
    sub = col.column()
    sub.active = op.write_gcode or op.write_3mf or op.write_json
    sub.prop(op, "output_dir")
    col.separator()
    col.prop(op, "tubes")
    col.prop(op, "hide_source")
    col.prop(op, "compare_wireprint")


def comparison_rows(comparison):
    """The lines the sidebar shows for `wireplan_comparison` (method → figures), in the
    order of cli.COMPARED: a heading per method, then its figures."""
    from . import cli

    lines = []
    for method, label in cli.COMPARED:
        f = comparison.get(method)
        if f is None:
            continue
        f = {k: f[k] for k in f.keys()}
        lines.append((label, True))
        if "printed" in f and "edges" in f:
            lines.append((f"Printed: {f['printed']} / {f['edges']} edges ({f['unprinted']} unprinted)", False))
        if "strips" in f:
            lines.append((f"Strips: {f['strips']}", False))
        if "wire_mm" in f:
            lines.append((f"Wire: {f['wire_mm']:.0f} mm", False))
        if "time_s" in f:
            lines.append((f"Time: {f['time_s'] / 60:.1f} min", False))
    return lines


def draw_comparison(box, comparison):
    box.label(text="WirePrint comparison", icon="ARROW_LEFTRIGHT")
    col = box.column(align=True)
    for text, heading in comparison_rows(comparison):
        col.label(text=text, icon="DOT" if heading else "NONE")


def menu_func(self, context):
    self.layout.separator()
    self.layout.operator(operators.OBJECT_OT_plan_wireframe_print.bl_idname, text="Plan wireframe print", icon="MOD_WIREFRAME")


class VIEW3D_PT_wireplan(bpy.types.Panel):
    """Sidebar ▸ wireplan: the button and the figures of the active result object."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "wireplan"
    bl_label = "Wireframe print"

    def draw(self, context):
        layout = self.layout
        layout.operator(operators.OBJECT_OT_plan_wireframe_print.bl_idname, icon="MOD_WIREFRAME")
        run = operators.BACKGROUND.run
        if run is not None:
            what, fraction = run.progress()
            box = layout.box()
            box.label(text=f"Planning {run.object_name}: {what}" + (f" ({fraction:.0%})" if fraction is not None else ""), icon="TIME")
            box.operator(operators.OBJECT_OT_wireplan_cancel.bl_idname, icon="CANCEL")
        obj = context.active_object
        if obj is None or "wireplan_status" not in obj:
            return
        box = layout.box()
        if obj.get("wireplan_role") == "wireprint":
            box.label(text=f"WirePrint-style wireframe of {obj.get('wireplan_source', '?')}")
        else:
            status = obj["wireplan_status"]
            box.label(text=f"Status: {status}", icon="CHECKMARK" if status == "complete" else "ERROR")
            box.label(text=f"Printed: {obj.get('wireplan_printed', 0)} / {obj.get('wireplan_edges', 0)} edges")
            box.label(text=f"Strips: {obj.get('wireplan_strips', 0)}")
            box.label(text=f"Total rotation: {obj.get('wireplan_total_rotation_deg', 0.0):.1f}\u00b0")
            if obj.get("wireplan_blocking_edges"):
                box.label(text=f"Blocking edges (selected): {obj['wireplan_blocking_edges']}")
        comparison = obj.get("wireplan_comparison")
        if comparison:
            draw_comparison(layout.box(), comparison)
        mod = obj.modifiers.get("wireplan reveal")
        if mod is not None:
            box.label(text="Scrub the timeline to play the print")
            box.prop(mod, "show_viewport", text="Reveal")


classes = (WireplanPreferences, VIEW3D_PT_wireplan)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_object.append(menu_func)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(menu_func)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
