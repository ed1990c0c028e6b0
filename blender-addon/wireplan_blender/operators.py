"""The operator Object ▸ Plan wireframe print: exports the active object, runs the
wireplan CLI on it and builds the result object. Plans nothing itself; its layout is
drawn by panel.py.
"""

import io
import os
import re
import shutil
import sys
import tempfile
import traceback

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from mathutils import Vector

from . import build, cli

UP_AXIS_ITEMS = [
    ("+z", "+Z", "Blender's up axis (the OBJ is exported with Z up)"),
    ("-z", "-Z", ""),
    ("+y", "+Y", ""),
    ("-y", "-Y", ""),
    ("+x", "+X", ""),
    ("-x", "-X", ""),
]


#: The reports of the last run, (type, message), newest last: what the report area
#: showed, kept for the sidebar and for tests (the report area itself is not readable).
LAST_REPORTS = []


class AddonError(Exception):
    """A failure to show the user as it is."""


def addon_preferences(context):
    """The add-on's preferences, or None when it was registered without being enabled."""
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def configured_executable(context):
    prefs = addon_preferences(context)
    return prefs.executable if prefs else ""


def file_name(name):
    """`name` as a file name that keeps it as it is where the filesystem allows: the CLI
    names its input file in the G-code header and the schedule's `source`."""
    name = re.sub(r"[/\\\x00-\x1f:*?\"<>|]+", "_", name).strip(" .")
    return name or "model"


def safe_name(name):
    return re.sub(r"[^\w.-]+", "_", name).strip("._") or "model"


def world_width_x(obj):
    xs = [(obj.matrix_world @ Vector(corner)).x for corner in obj.bound_box]
    return max(xs) - min(xs)


#: The OBJ exporter's options: the required ones make the file what wireplan expects.
OBJ_REQUIRED = {
    "export_selected_objects": True,
    "export_triangulated_mesh": False,  # quads stay quads
    "apply_modifiers": True,
    "forward_axis": "Y",  # with up Z: the file's axes are Blender's
    "up_axis": "Z",
    "global_scale": 1.0,
}
#: Options that only trim the file, or that some Blender versions lack
#: (Blender 4.2 has no `apply_transform`: its exporter always writes world space).
OBJ_OPTIONAL = {
    "check_existing": False,
    "apply_transform": True,
    "export_eval_mode": "DAG_EVAL_VIEWPORT",
    "export_uv": False,
    "export_normals": False,
    "export_colors": False,
    "export_materials": False,
    "export_vertex_groups": False,
    "export_animation": False,
}


def obj_export_options(path):
    """Arguments for bpy.ops.wm.obj_export that this Blender has."""
    known = {p.identifier for p in bpy.ops.wm.obj_export.get_rna_type().properties}
    missing = sorted(set(OBJ_REQUIRED) - known)
    if missing:
        raise AddonError(f"this Blender's OBJ exporter lacks {', '.join(missing)}")
    opts = {"filepath": path, **OBJ_REQUIRED}
    opts.update({k: v for k, v in OBJ_OPTIONAL.items() if k in known})
    return opts


def export_obj(context, obj, path):
    """Writes `obj` alone to `path` as OBJ: modifiers applied, world space, quads kept,
    Blender's Z up and Y forward (so the file's axes are Blender's), no UVs or normals."""
    view_layer = context.view_layer
    prev_active = view_layer.objects.active
    prev_selected = [o for o in view_layer.objects if o.select_get()]
    was_hidden = obj.hide_get()
    try:
        if was_hidden:  # a source hidden by an earlier run ("Hide source"): selectable again
            obj.hide_set(False)
        for o in prev_selected:
            o.select_set(False)
        obj.select_set(True)
        view_layer.objects.active = obj
        result = bpy.ops.wm.obj_export(**obj_export_options(path))
    finally:
        obj.select_set(False)
        if was_hidden:
            obj.hide_set(True)
        for o in prev_selected:
            try:
                o.select_set(True)
            except (ReferenceError, RuntimeError):
                pass
        view_layer.objects.active = prev_active
    if "FINISHED" not in result or not os.path.isfile(path):
        raise AddonError(f"could not export {obj.name} as OBJ")


class console_captured:
    """Captures what Blender writes to the console (file descriptors 1 and 2) while the
    block runs, and writes it on afterwards: an operator that is cancelled tells its reason
    only there (QuadriFlow's "The mesh needs to be manifold…" is a console warning)."""

    def __enter__(self):
        self.text = ""
        self._file = tempfile.TemporaryFile()
        # Blender writes an operator's reports through Python's sys.stdout, the rest of
        # the console goes to the file descriptors: both are captured.
        self._py = (sys.stdout, sys.stderr)
        self._buf = io.StringIO()
        sys.stdout = sys.stderr = self._buf
        try:
            self._py[0].flush()
            self._py[1].flush()
            self._saved = (os.dup(1), os.dup(2))
        except OSError:
            self._saved = None
            return self
        os.dup2(self._file.fileno(), 1)
        os.dup2(self._file.fileno(), 2)
        return self

    def __exit__(self, *exc):
        sys.stdout, sys.stderr = self._py
        if self._saved is not None:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os.dup2(self._saved[0], 1)
                os.dup2(self._saved[1], 2)
                os.close(self._saved[0])
                os.close(self._saved[1])
        self._file.seek(0)
        self.text = self._file.read().decode("utf-8", "replace") + self._buf.getvalue()
        self._file.close()
        if self.text:
            sys.stdout.write(self.text)
            sys.stdout.flush()
        return False


def quadriflow_reason(console_text):
    """QuadriFlow's own words from the console: the last warning or error it reported."""
    found = re.findall(r"(?:Warning|Error)[^:\n]*:\s*(?:QuadriFlow:\s*)?(.+)", console_text or "")
    return found[-1].strip() if found else ""


def remeshed_copy(context, src, target_faces):
    """A temporary object with `src`'s evaluated mesh remeshed to quads by QuadriFlow.

    The caller removes it (object and mesh). `src` is not changed.
    """
    depsgraph = context.evaluated_depsgraph_get()
    mesh = bpy.data.meshes.new_from_object(src.evaluated_get(depsgraph), depsgraph=depsgraph)
    tmp = bpy.data.objects.new(f"{src.name} (wireplan remesh)", mesh)
    tmp.matrix_world = src.matrix_world
    context.scene.collection.objects.link(tmp)
    try:
        before = len(mesh.polygons)
        with context.temp_override(active_object=tmp, object=tmp, selected_objects=[tmp], selected_editable_objects=[tmp]):
            with console_captured() as console:
                result = bpy.ops.object.quadriflow_remesh(mode="FACES", target_faces=target_faces, use_mesh_symmetry=False)
        if "FINISHED" not in result:
            reason = quadriflow_reason(console.text)
            raise AddonError(f"QuadriFlow remesh failed: {reason}" if reason else "QuadriFlow remesh did not finish (no reason given)")
        new_mesh = tmp.data
        if new_mesh is mesh and len(new_mesh.polygons) == before:
            raise AddonError("QuadriFlow remesh left the mesh unchanged")
        if len(tmp.data.polygons) == 0:
            raise AddonError("QuadriFlow remesh produced no faces")
    except RuntimeError as e:
        remove_object(tmp)
        raise AddonError(f"QuadriFlow remesh failed: {str(e).strip()}") from e
    except Exception:
        remove_object(tmp)
        raise
    return tmp


def non_manifold_edges(mesh):
    """Edges with more than two faces, or with two faces whose normals disagree (the edge
    runs the same way in both): what QuadriFlow and a closed surface do not allow. Boundary
    and wire edges are not counted (open meshes and wireframes are printable)."""
    uses = {}
    for poly in mesh.polygons:
        vs = poly.vertices
        for i in range(len(vs)):
            a, b = vs[i], vs[(i + 1) % len(vs)]
            key = (a, b) if a < b else (b, a)
            uses.setdefault(key, []).append(a < b)
    return sum(1 for dirs in uses.values() if len(dirs) > 2 or (len(dirs) == 2 and dirs[0] == dirs[1]))


#: What to do in Blender about the CLI's input warnings, by kind.
BLENDER_HINTS = {
    "welded-vertices": "in Edit Mode, Mesh ▸ Clean Up ▸ Merge by Distance merges them in the object",
    "degenerate-face": "Mesh ▸ Clean Up ▸ Degenerate Dissolve removes them",
    "degenerate-edge": "Mesh ▸ Clean Up ▸ Degenerate Dissolve removes them",
    "duplicate-face": "Mesh ▸ Clean Up ▸ Merge by Distance, then Select ▸ Select All by Trait ▸ Interior Faces shows them",
    "unused-vertices": "Mesh ▸ Clean Up ▸ Delete Loose removes them",
}


def loose_parts_message(n, auto_orient):
    parts = "1 loose part does" if n == 1 else f"{n} loose parts do"
    fix = "Mesh ▸ Separate ▸ By Loose Parts to plan it on its own" if n == 1 else "Mesh ▸ Separate ▸ By Loose Parts to plan them on their own"
    if not auto_orient:
        fix += ", or enable Automatic orientation"
    return f"{parts} not touch the platform and cannot be printed: {fix}"


#: "edge 12", "edges 3, 4 and 5", "vertex 7": indices mean nothing in Blender's UI.
_INDICES = re.compile(r"\b(edges?|vertex|vertices|step|face|faces)\s+\d+(?:\s*(?:,|and|->|→)\s*\d+)*", re.IGNORECASE)


def user_words(message, temp_dir=None, object_name=None, mesh_name=None):
    """A message as the user should read it: the temporary folder's files, and the
    exported mesh file, named by the object they came from, and no element indices."""
    name = object_name or "the object"
    if temp_dir:
        message = re.sub(re.escape(temp_dir) + r"[/\\][^\s:'\"),]*", name, message)
        message = message.replace(temp_dir, name)
    if mesh_name:
        message = message.replace(mesh_name, name)

    def words(m):
        kind = m.group(1).lower()
        return {"edge": "an edge", "edges": "edges", "vertex": "a vertex", "vertices": "vertices", "step": "a step", "face": "a face", "faces": "faces"}[kind]

    return _INDICES.sub(words, message)


def source_object(active):
    """The object to plan: the active object, or, when that is a result of an earlier run
    (`NAME.wireplan` or `NAME.wireprint`), the source it was planned from."""
    if active is not None and "wireplan_status" in active:
        name = active.get("wireplan_source", "")
        src = bpy.data.objects.get(name)
        if src is None or src.type != "MESH":
            raise AddonError(f"{active.name} is a wireplan result and its source {name or '(unnamed)'} is gone; select a mesh to plan")
        return src
    return active


def reused_material(previous):
    """The order material of the result being replaced, to keep (None when there is none)."""
    if previous is None or previous.data is None or not previous.data.materials:
        return None
    mat = previous.data.materials[0]
    return mat if build.is_order_material(mat) else None


def remove_object(obj):
    meshes = {obj.data} if obj.type == "MESH" else set()
    bpy.data.objects.remove(obj)
    for m in meshes:
        if m.users == 0:
            bpy.data.meshes.remove(m)
    bpy.context.view_layer.update()


#: '//' paths are resolved by the operator (bpy.path.abspath); Blender 4.5+ wants to be told.
PATH_OPTIONS = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


class OBJECT_OT_plan_wireframe_print(bpy.types.Operator):
    """Plan a wireframe print of the active object with wireplan and show the print order"""

    bl_idname = "object.plan_wireframe_print"
    bl_label = "Plan wireframe print"
    bl_options = {"REGISTER", "UNDO"}

    printer: StringProperty(
        name="Printer profile",
        description="wireplan printer profile (TOML); empty for the built-in profile",
        subtype="FILE_PATH",
        default="",
        options=PATH_OPTIONS,
    )
    height: FloatProperty(
        name="Target height (mm)",
        description="Scale the model to this height in mm; 0 keeps its size (1 unit = 1 mm)",
        default=80.0,
        min=0.0,
        soft_max=500.0,
    )
    up_axis: EnumProperty(name="Up axis", items=UP_AXIS_ITEMS, default="+z", description="Which axis of the object points up when printed")
    auto_orient: BoolProperty(
        name="Automatic orientation",
        description="When the object as placed does not plan complete, try its stable resting orientations, largest contact first (wireplan plan --orient auto)",
        default=False,
    )
    cut_base: FloatProperty(
        name="Cut base (mm)",
        description="Cut the placed model this far above its lowest point and rest it on the cut, closed by platform edges; 0: no cut (--cut-base)",
        default=0.0,
        min=0.0,
        soft_max=50.0,
    )
    flatten_base: FloatProperty(
        name="Flatten base (mm)",
        description="Move the vertices within this distance of the lowest point down onto the platform; 0: none (--flatten-base)",
        default=0.0,
        min=0.0,
        soft_max=20.0,
    )
    field: EnumProperty(
        name="Guiding field",
        items=[
            ("height", "Height", "Contours by height above the platform (the paper's)"),
            ("geodesic", "Geodesic", "Contours by the distance from the platform along the surface"),
        ],
        default="height",
        description="The field that guides the contours of the print order (--field)",
    )
    strips: EnumProperty(
        name="Strips",
        items=[
            ("long", "Long", "Strips run on across edge sets and contour steps, one platform pose per strip: fewer extrusion starts"),
            ("paper", "Paper", "The paper's strips, inside each edge set (for comparison)"),
        ],
        default="long",
        description="How the print order is cut into strips (--strips)",
    )
    remesh: BoolProperty(name="Remesh to quads first", description="Run QuadriFlow on a copy before planning (the object is not changed)", default=False)
    remesh_faces: IntProperty(name="Target faces", description="QuadriFlow's target face count", default=500, min=8, soft_max=20000)
    write_gcode: BoolProperty(name="G-code", description="Write the 5-axis G-code (needs a wireplan with --gcode)", default=False)
    write_3mf: BoolProperty(name="Annotated 3MF", description="Write the annotated 3MF (needs a wireplan with --3mf)", default=False)
    write_json: BoolProperty(name="Schedule JSON", description="Write the schedule JSON", default=False)
    output_dir: StringProperty(
        name="Output folder",
        description="Where the chosen outputs go ('//' is the .blend file's folder)",
        subtype="DIR_PATH",
        default="//",
        options=PATH_OPTIONS,
    )
    tubes: BoolProperty(
        name="Strands as tubes",
        description="Show the strands as tubes of the wire's width, so the order colours show in Material Preview and renders (the reveal modifier's Tubes input)",
        default=True,
    )
    hide_source: BoolProperty(
        name="Hide source",
        description="Hide the source object once planned (planning again, from the source or its result, replaces the result and keeps it hidden)",
        default=False,
    )
    compare_wireprint: BoolProperty(
        name="Compare with WirePrint",
        description="Also import a WirePrint-style wireframe from `wireplan compare`, beside the object",
        default=False,
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None:
            cls.poll_message_set("Select a mesh object to plan")
            return False
        if obj.type != "MESH":
            cls.poll_message_set(f"{obj.name} is a{'n' if obj.type[0] in 'AEIOU' else ''} {obj.type.lower().replace('_', ' ')} object; wireplan plans mesh objects (Object ▸ Convert ▸ Mesh first)")
            return False
        return True

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self, width=420)

    def draw(self, context):
        from . import panel

        panel.draw_plan_options(self.layout, self)

    def tell(self, kind, message):
        message = user_words(message, getattr(self, "_temp_dir", None), getattr(self, "_object_name", None), getattr(self, "_mesh_name", None))
        LAST_REPORTS.append((kind, message))
        self.report({kind}, message)

    def execute(self, context):
        LAST_REPORTS.clear()
        self._temp_dir = self._object_name = self._mesh_name = None
        self._comparison = []
        try:
            return self.plan(context)
        except (AddonError, cli.CliError) as e:
            self.tell("ERROR", str(e))
            return {"CANCELLED"}
        except Exception as e:  # noqa: BLE001 - every failure reaches the user
            traceback.print_exc()
            self.tell("ERROR", f"wireplan add-on failed: {type(e).__name__}: {e}")
            return {"CANCELLED"}

    def output_folder(self):
        if not (self.write_gcode or self.write_3mf or self.write_json):
            return None
        raw = self.output_dir.strip() or "//"
        if raw.startswith("//") and not bpy.data.filepath:
            raise AddonError("choose an output folder, or save the .blend file first ('//' is its folder)")
        return os.path.abspath(bpy.path.abspath(raw))

    def plan(self, context):
        src = source_object(context.active_object)
        if src is None or src.type != "MESH":
            raise AddonError("select a mesh object to plan")
        if not src.visible_get() and not src.hide_get():
            raise AddonError(f"{src.name} is hidden; make it visible to plan it")
        exe = cli.find_executable(configured_executable(context))
        out_dir = self.output_folder()
        # Absolute: the CLI runs in the temporary folder.
        printer = os.path.abspath(bpy.path.abspath(self.printer.strip())) if self.printer.strip() else None
        height = self.height if self.height > 0 else None
        caps = cli.capabilities(exe)
        notes = []
        if self.write_gcode and not caps.gcode:
            notes.append("G-code not written: this wireplan has no --gcode (update the CLI)")
        if self.write_3mf and not caps.threemf:
            notes.append("annotated 3MF not written: this wireplan has no --3mf (update the CLI)")
        if self.compare_wireprint and not caps.compare:
            notes.append("WirePrint comparison unavailable: this wireplan has no `compare` command")

        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        base = safe_name(src.name)
        height = self.preflight(context, src, height)
        created = build.Created()
        try:
            with tempfile.TemporaryDirectory(prefix="wireplan-") as tmp:
                self._temp_dir, self._object_name = tmp, src.name
                # Named after the object: the CLI names its input file in the outputs
                # (the G-code's `; source:` line, the schedule's `source`).
                mesh_name = f"{file_name(src.name)}.obj"
                mesh_path = os.path.join(tmp, mesh_name)
                self._mesh_name = mesh_name
                if self.remesh:
                    remeshed = remeshed_copy(context, src, self.remesh_faces)
                    try:
                        export_obj(context, remeshed, mesh_path)
                    finally:
                        remove_object(remeshed)
                else:
                    export_obj(context, src, mesh_path)

                plan = cli.run_plan(
                    exe,
                    mesh_name,
                    os.path.join(tmp, f"{base}.plan.json"),
                    height_mm=height,
                    up=self.up_axis,
                    printer=printer,
                    gcode=os.path.join(tmp, f"{base}.gcode") if self.write_gcode and caps.gcode else None,
                    threemf=os.path.join(tmp, f"{base}.3mf") if self.write_3mf and caps.threemf else None,
                    orient="auto" if self.auto_orient else "keep",
                    field=self.field,
                    strips=self.strips,
                    cut_base_mm=self.cut_base or None,
                    flatten_base_mm=self.flatten_base or None,
                    cwd=tmp,
                )
                schedule = plan.schedule
                collection = src.users_collection[0] if src.users_collection else context.scene.collection
                name = f"{src.name}.wireplan"
                previous = build.previous_result(name, "plan")
                if previous is not None and previous.users_collection:
                    collection = previous.users_collection[0]
                result, build_notes = build.build_result(
                    context, name, schedule, src, collection, created, tubes=self.tubes, material=reused_material(previous)
                )
                notes += build_notes

                blocking = []
                if not plan.complete:
                    blocking = cli.blocking_edges(schedule)
                    build.select_edges(result, blocking)
                    result["wireplan_blocking_edges"] = len(blocking)
                else:
                    build.select_edges(result, [])

                wireprint = None
                wireprint_previous = build.previous_result(f"{src.name}.wireprint", "wireprint")
                if self.compare_wireprint and caps.compare:
                    wireprint, more = self.import_wireprint(context, exe, mesh_path, height, printer, src, collection, schedule, created, wireprint_previous)
                    notes += more

                written = []
                if out_dir is not None:
                    written, more = self.copy_outputs(plan, out_dir, base)
                    notes += more
        except Exception:
            created.discard()
            raise

        build.replace_previous(previous, result, name)
        if wireprint is not None:
            build.replace_previous(wireprint_previous, wireprint, f"{src.name}.wireprint")
        if self.hide_source:
            src.hide_set(True)
        for o in context.selected_objects:
            o.select_set(False)
        result.select_set(True)
        if wireprint is not None:
            wireprint.select_set(True)
        context.view_layer.objects.active = result

        for note in self.preflight_notes:
            self.tell("WARNING", note)
        for kind, message, wkind in cli.input_warnings(schedule):
            hint = BLENDER_HINTS.get(wkind)
            self.tell(kind, f"wireplan: {message}" + (f" ({hint})" if hint else ""))
        loose = cli.off_platform_parts(schedule)
        if loose:
            self.tell("WARNING", loose_parts_message(loose, self.auto_orient))
        text = cli.summary_text(schedule)
        if plan.complete:
            self.tell("INFO", text)
        else:
            why = cli.unprinted_reasons_text(schedule)
            self.tell(
                "WARNING",
                f"{text}; {len(schedule.get('unprinted') or [])} edges unprinted, "
                f"{len(blocking)} blocking edges selected in {result.name} (Tab into Edit Mode to see them)"
                + (f": {why}" if why else ""),
            )
        if self._comparison:
            figures = {f["method"]: f for f in self._comparison}
            for obj in (result, wireprint):
                if obj is not None:
                    obj["wireplan_comparison"] = figures
            for f in self._comparison:
                self.tell("INFO", "WirePrint comparison: " + cli.figures_text(f))
        elif "wireplan_comparison" in result:
            del result["wireplan_comparison"]
        if written:
            self.tell("INFO", "wrote " + ", ".join(written))
        for note in notes:
            self.tell("WARNING", note)
        result["wireplan_summary"] = "\n".join(m for _, m in LAST_REPORTS)
        return {"FINISHED"}

    def preflight(self, context, src, height):
        """What can be said about `src` in Blender's terms before the CLI runs: a flat mesh
        asked to be scaled to a height is refused with the fix; non-manifold edges are a
        warning (kept in `preflight_notes`). Returns the height to pass."""
        self.preflight_notes = []
        depsgraph = context.evaluated_depsgraph_get()
        ev = src.evaluated_get(depsgraph)
        me = ev.to_mesh()
        try:
            axis = "xyz".index(self.up_axis[1])
            coords = [(src.matrix_world @ v.co)[axis] for v in me.vertices]
            if not coords or not me.edges:
                raise AddonError(f"{src.name} has no edges to print")
            extent = max(coords) - min(coords)
            size = max(src.dimensions) if max(src.dimensions) > 0 else 1.0
            if height is not None and extent <= 1e-9 * size:
                raise AddonError(
                    f"{src.name} is flat along {self.up_axis.upper()}: it has no height to scale to "
                    f"{self.height:g} mm; set Target height to 0 to keep its size, or choose another Up axis"
                )
            bad = non_manifold_edges(me)
            if bad:
                self.preflight_notes.append(
                    f"{src.name} has {bad} non-manifold edge{'s' if bad != 1 else ''} (more than two faces, or faces "
                    "with opposite normals): in Edit Mode, Select ▸ Select All by Trait ▸ Non Manifold shows them; "
                    "the plan may leave edges there unprinted"
                )
        finally:
            ev.to_mesh_clear()
        return height

    def import_wireprint(self, context, exe, mesh_path, height, printer, src, collection, schedule, created, previous=None):
        """The WirePrint-style wireframe from `wireplan compare`, beside `src`; failures
        here are notes, and whatever this step made is removed again."""
        own = build.Created()
        try:
            comparison = cli.run_compare(
                exe, os.path.basename(mesh_path), height_mm=height, up=self.up_axis, printer=printer,
                cut_base_mm=self.cut_base or None, flatten_base_mm=self.flatten_base or None,
                cwd=os.path.dirname(mesh_path),
            )
            self._comparison = cli.comparison_figures(comparison)
            wf = cli.wireprint_wireframe(comparison)
            if wf is None:
                return None, ["WirePrint comparison unavailable: this wireplan's `compare --json` carries no WirePrint-style wireframe"]
            notes = []
            if not wf["steps"]:
                wf["steps"] = [{"edge": i, "strip": 0} for i in range(len(wf["edges"]))]
                notes.append("the WirePrint-style wireframe has no print order; it is revealed in the listed edge order")
            wf["placement"] = wf.get("placement") or schedule.get("placement")
            wf.setdefault("status", None)
            wf.setdefault("stats", {})
            offset = Vector((world_width_x(src) * 1.2, 0.0, 0.0))
            obj, build_notes = build.build_result(
                context, f"{src.name}.wireprint", wf, src, collection, own, world_offset=offset, tubes=self.tubes, material=reused_material(previous)
            )
            obj["wireplan_role"] = "wireprint"
            created.items.extend(own.items)
            return obj, notes + build_notes
        except Exception as e:  # noqa: BLE001 - the plan itself stands
            own.discard()
            if not isinstance(e, (cli.CliError, AddonError)):
                traceback.print_exc()
            return None, [f"WirePrint comparison failed: {e}"]

    def copy_outputs(self, plan, out_dir, base):
        """Copies the outputs asked for from the temporary folder to `out_dir`; returns
        (paths written, notes)."""
        os.makedirs(out_dir, exist_ok=True)
        wanted = []
        if self.write_json:
            wanted.append(("json", f"{base}.plan.json"))
        if self.write_gcode and "gcode" in plan.written:
            wanted.append(("gcode", f"{base}.gcode"))
        if self.write_3mf and "3mf" in plan.written:
            wanted.append(("3mf", f"{base}.3mf"))
        notes, written = [], []
        for key, name in wanted:
            src_path = plan.written[key]
            if not os.path.isfile(src_path):
                notes.append(f"wireplan did not write the {key} output")
                continue
            dest = os.path.join(out_dir, name)
            shutil.copyfile(src_path, dest)
            written.append(dest)
        return written, notes


classes = (OBJECT_OT_plan_wireframe_print,)
