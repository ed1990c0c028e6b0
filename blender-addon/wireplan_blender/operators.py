"""The operator Object ▸ Plan wireframe print: exports the active object, runs the
wireplan CLI on it and builds the result object. With a window (Blender's event loop) the
CLI runs in the background, watched by a modal operator (progress in the status bar, Esc
or right-click cancels); without one (`blender -b`, bpy as a module) it runs to the end
in the operator. Both are a `PlanRun`. Plans nothing itself; its layout is drawn by
panel.py.
"""

import io
import os
import re
import shutil
import sys
import tempfile
import time
import traceback
import types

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


#: Most disk the kept collision graphs may take, MiB (`plan --graph-cache-mb`).
GRAPH_CACHE_MB = 1024


def graph_cache_dir(context):
    """Where `plan --graph-cache` keeps collision graphs, or None when the preferences turn
    it off: the preferences' folder, else the extension's user folder (kept across
    sessions and updates), else a folder in the system's temporary directory."""
    prefs = addon_preferences(context)
    if prefs is not None and not prefs.keep_graphs:
        return None
    folder = prefs.graph_folder.strip() if prefs is not None else ""
    if folder:
        return os.path.abspath(bpy.path.abspath(folder))
    try:
        return bpy.utils.extension_path_user(__package__, path="graphs", create=True)
    except (ValueError, AttributeError, OSError):
        # Enabled as a legacy add-on (no extension folder), or Blender before 4.2.
        return os.path.join(tempfile.gettempdir(), "wireplan-graphs")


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
        self._from_ui = True  # besides options.is_invoke: the dialog's OK runs execute
        return context.window_manager.invoke_props_dialog(self, width=420)

    def draw(self, context):
        from . import panel

        panel.draw_plan_options(self.layout, self)

    def execute(self, context):
        LAST_REPORTS.clear()
        opts = plan_options(**{name: getattr(self, name) for name in OPTION_NAMES})

        def report(kind, message):
            self.report({kind}, message)

        def to_the_end(run):
            run.wait()
            return {"FINISHED"} if run.finish(context) else {"CANCELLED"}

        run = PlanRun(opts, report)
        from_ui = self.options.is_invoke or self.options.is_repeat or getattr(self, "_from_ui", False)
        if not (interactive(context) and from_ui):
            # No event loop (`blender -b`, bpy as a module), or a script's call (which
            # reads the result next): plan to the end here.
            return to_the_end(run) if run.start(context) else {"CANCELLED"}
        if not BACKGROUND.begin(run, context):
            return {"CANCELLED"}
        if not BACKGROUND.watching:
            try:
                bpy.ops.object.wireplan_progress("INVOKE_DEFAULT")
            except RuntimeError:  # no watcher in this context: plan to the end here
                BACKGROUND.run = None
                return to_the_end(run)
        self.report({"INFO"}, f"Planning {run.object_name} in the background (Esc or right-click cancels)")
        # FINISHED: the options stay in Adjust Last Operation, and changing one plans
        # again (in the background too, replacing this run).
        return {"FINISHED"}


#: The options of Object ▸ Plan wireframe print that PlanRun reads.
OPTION_NAMES = (
    "printer", "height", "up_axis", "auto_orient", "cut_base", "flatten_base", "field", "strips", "remesh", "remesh_faces",
    "write_gcode", "write_3mf", "write_json", "output_dir", "tubes", "hide_source", "compare_wireprint",
)


def plan_options(**given):
    """The operator's options as a plain object: each the operator's default unless given."""
    unknown = sorted(set(given) - set(OPTION_NAMES))
    if unknown:
        raise TypeError(f"unknown plan options: {', '.join(unknown)}")
    props = bpy.ops.object.plan_wireframe_print.get_rna_type().properties
    opts = {name: props[name].default for name in OPTION_NAMES}
    opts.update(given)
    return types.SimpleNamespace(**opts)


def interactive(context):
    """Whether Blender runs its event loop here (a window to draw in), so that planning can
    run in the background; not in `blender -b` nor with bpy as a module. The operator plans
    in the background only when, besides, the user started it (the menu, the sidebar, the
    dialog, Adjust Last Operation), not when a script called it."""
    return not bpy.app.background and getattr(context, "window", None) is not None


class Background:
    """The one planning that runs in the background, and whether its watcher runs."""

    def __init__(self):
        self.run = None
        self.watching = False

    def begin(self, run, context):
        """Starts `run` as the background planning, cancelling the one that was running
        (planning again replaces it); False when `run` did not start (it reported why)."""
        replaced = self.run is not None
        self.cancel()
        if not run.start(context):
            return False
        if replaced:
            run.tell("INFO", "Planning cancelled: planning again with the new options")
        self.run = run
        return True

    def cancel(self):
        if self.run is not None:
            self.run.cancel()
            self.run = None


BACKGROUND = Background()


class PlanRun:
    """One planning of an object, from its export to its result object, in steps that each
    return at once: `start` (checks, export, the CLI started), `poll` (True once the CLI
    is done; never waits), then `finish` (the result built, the reports made) or `cancel`
    (the CLI killed, nothing built). `wait` blocks until the CLI is done (background mode).

    Between steps it holds Blender data by name only (an undo in between invalidates
    Python's references). Nothing is added to the scene before `finish`, and the temporary
    folder is gone after `finish` and `cancel`. Reports go to LAST_REPORTS, `reports` and
    the `report(kind, message)` given (an operator's report).
    """

    def __init__(self, options, report=None):
        self.opts = options
        self.report = report
        self.reports = []
        self.temp_dir = self.object_name = self.mesh_name = self.graph_cache = None
        self.job = self.compare_job = None
        self.compare_error = None
        self.caps = None
        self.want_compare = False
        self.state = "new"  # new, running, done, finished, failed, cancelled
        self.started = None

    # -- reports ---------------------------------------------------------------------

    def tell(self, kind, message):
        message = user_words(message, self.temp_dir, self.object_name, self.mesh_name)
        LAST_REPORTS.append((kind, message))
        self.reports.append((kind, message))
        if self.report is not None:
            self.report(kind, message)

    def _guarded(self, step, *args):
        """Runs a step; a failure is reported (in Blender's terms), everything the run made
        is removed, and False returned."""
        try:
            step(*args)
            return True
        except (AddonError, cli.CliError) as e:
            self.tell("ERROR", str(e))
        except Exception as e:  # noqa: BLE001 - every failure reaches the user
            traceback.print_exc()
            self.tell("ERROR", f"wireplan add-on failed: {type(e).__name__}: {e}")
        self._stop()
        self.state = "failed"
        return False

    # -- the steps -------------------------------------------------------------------

    def start(self, context):
        """Checks the object and the options, exports it and starts `wireplan plan`."""
        self.started = time.monotonic()
        return self._guarded(self._start, context)

    def poll(self):
        """True once the CLI (and the comparison, when asked for) has ended. Never waits."""
        if self.state != "running":
            return True
        if not self.job.poll():
            return False
        if self.want_compare and self.compare_job is None and self.compare_error is None and self.job.returncode in (cli.EXIT_COMPLETE, cli.EXIT_INCOMPLETE):
            try:
                cache = self.graph_cache if self.caps.compare_graph_cache else None
                args = cli.compare_args(self.exe, self.mesh_name, self.height, self.opts.up_axis, self.printer, self.opts.cut_base or None, self.opts.flatten_base or None,
                                        graph_cache=cache, graph_cache_mb=GRAPH_CACHE_MB)
                self.compare_job = cli.CliJob(args, cwd=self.temp_dir, log_dir=self.temp_dir).start()
            except cli.CliError as e:
                self.compare_error = e
            return False
        if self.compare_job is not None and not self.compare_job.poll():
            return False
        self.state = "done"
        return True

    def wait(self):
        while not self.poll():
            (self.compare_job or self.job).wait()

    def finish(self, context):
        """Builds the result object from the finished plan and makes the reports."""
        if self.state != "done":
            raise RuntimeError(f"the planning is {self.state}, not done")
        ok = self._guarded(self._finish, context)
        if ok:
            self._stop()
            self.state = "finished"
        return ok

    def cancel(self):
        """Kills the CLI, removes the temporary folder; nothing was built."""
        if self.state in ("finished", "failed", "cancelled"):
            return
        self._stop()
        self.state = "cancelled"

    def _stop(self):
        for job in (self.job, self.compare_job):
            if job is not None:
                job.cancel() if job.running else job.close()
        if self.temp_dir is not None:
            shutil.rmtree(self.temp_dir, ignore_errors=True)

    @property
    def elapsed(self):
        return time.monotonic() - self.started if self.started is not None else 0.0

    def progress(self):
        """What the run is doing: (text, fraction done or None when unknown)."""
        if self.compare_job is not None and self.compare_job.running:
            return "comparing with the WirePrint-style slicing", None
        p = self.job.progress if self.job is not None else None
        if p is None:
            return ("reading the mesh" if self.caps is not None and self.caps.progress else "planning"), None
        if p["done"] < p["total"]:
            return f"{p['stage']} {p['done']}/{p['total']}", p["done"] / p["total"]
        return "ordering the print", None

    # -- the work --------------------------------------------------------------------

    def output_folder(self):
        o = self.opts
        if not (o.write_gcode or o.write_3mf or o.write_json):
            return None
        raw = o.output_dir.strip() or "//"
        if raw.startswith("//") and not bpy.data.filepath:
            raise AddonError("choose an output folder, or save the .blend file first ('//' is its folder)")
        return os.path.abspath(bpy.path.abspath(raw))

    def _start(self, context):
        o = self.opts
        src = source_object(context.active_object)
        if src is None or src.type != "MESH":
            raise AddonError("select a mesh object to plan")
        if not src.visible_get() and not src.hide_get():
            raise AddonError(f"{src.name} is hidden; make it visible to plan it")
        self.exe = exe = cli.find_executable(configured_executable(context))
        self.out_dir = self.output_folder()
        # Absolute: the CLI runs in the temporary folder.
        self.printer = os.path.abspath(bpy.path.abspath(o.printer.strip())) if o.printer.strip() else None
        height = o.height if o.height > 0 else None
        self.caps = caps = cli.capabilities(exe)
        self.notes = notes = []
        if o.write_gcode and not caps.gcode:
            notes.append("G-code not written: this wireplan has no --gcode (update the CLI)")
        if o.write_3mf and not caps.threemf:
            notes.append("annotated 3MF not written: this wireplan has no --3mf (update the CLI)")
        if o.compare_wireprint and not caps.compare:
            notes.append("WirePrint comparison unavailable: this wireplan has no `compare` command")
        self.want_compare = o.compare_wireprint and caps.compare

        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        self.base = base = safe_name(src.name)
        self.height = self.preflight(context, src, height)
        self.temp_dir = tmp = tempfile.mkdtemp(prefix="wireplan-")
        self.graph_cache = graph_cache_dir(context)
        self.object_name = src.name
        # Named after the object: the CLI names its input file in the outputs (the
        # G-code's `; source:` line, the schedule's `source`).
        self.mesh_name = f"{file_name(src.name)}.obj"
        mesh_path = os.path.join(tmp, self.mesh_name)
        if o.remesh:
            remeshed = remeshed_copy(context, src, o.remesh_faces)
            try:
                export_obj(context, remeshed, mesh_path)
            finally:
                remove_object(remeshed)
        else:
            export_obj(context, src, mesh_path)
        args, self.written = cli.plan_args(
            exe,
            self.mesh_name,
            os.path.join(tmp, f"{base}.plan.json"),
            height_mm=self.height,
            up=o.up_axis,
            printer=self.printer,
            gcode=os.path.join(tmp, f"{base}.gcode") if o.write_gcode and caps.gcode else None,
            threemf=os.path.join(tmp, f"{base}.3mf") if o.write_3mf and caps.threemf else None,
            orient="auto" if o.auto_orient else "keep",
            field=o.field,
            strips=o.strips,
            cut_base_mm=o.cut_base or None,
            flatten_base_mm=o.flatten_base or None,
            progress=caps.progress,
            graph_cache=self.graph_cache if caps.graph_cache else None,
            graph_cache_mb=GRAPH_CACHE_MB,
        )
        self.job = cli.CliJob(args, cwd=tmp, log_dir=tmp).start()
        self.state = "running"

    def _finish(self, context):
        o = self.opts
        job = self.job
        plan = cli.plan_result(job.args, job.returncode, job.stderr, self.written, job.stdout)
        schedule = plan.schedule
        src = bpy.data.objects.get(self.object_name)
        if src is None or src.type != "MESH":
            raise AddonError(f"{self.object_name} was removed or renamed while it was planned; plan it again")
        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        notes = list(self.notes)
        created = build.Created()
        try:
            collection = src.users_collection[0] if src.users_collection else context.scene.collection
            name = f"{src.name}.wireplan"
            previous = build.previous_result(name, "plan")
            if previous is not None and previous.users_collection:
                collection = previous.users_collection[0]
            result, build_notes = build.build_result(
                context, name, schedule, src, collection, created, tubes=o.tubes, material=reused_material(previous)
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
            self._comparison = []
            wireprint_previous = build.previous_result(f"{src.name}.wireprint", "wireprint")
            if self.want_compare:
                wireprint, more = self.import_wireprint(context, src, collection, schedule, created, wireprint_previous)
                notes += more

            written = []
            if self.out_dir is not None:
                written, more = self.copy_outputs(plan, self.out_dir, self.base)
                notes += more
        except Exception:
            created.discard()
            raise

        build.replace_previous(previous, result, name)
        if wireprint is not None:
            build.replace_previous(wireprint_previous, wireprint, f"{src.name}.wireprint")
        if o.hide_source:
            src.hide_set(True)
        for obj in context.selected_objects:
            obj.select_set(False)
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
            self.tell("WARNING", loose_parts_message(loose, o.auto_orient))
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

    def preflight(self, context, src, height):
        """What can be said about `src` in Blender's terms before the CLI runs: a flat mesh
        asked to be scaled to a height is refused with the fix; non-manifold edges are a
        warning (kept in `preflight_notes`). Returns the height to pass."""
        up_axis = self.opts.up_axis
        self.preflight_notes = []
        depsgraph = context.evaluated_depsgraph_get()
        ev = src.evaluated_get(depsgraph)
        me = ev.to_mesh()
        try:
            axis = "xyz".index(up_axis[1])
            coords = [(src.matrix_world @ v.co)[axis] for v in me.vertices]
            if not coords or not me.edges:
                raise AddonError(f"{src.name} has no edges to print")
            extent = max(coords) - min(coords)
            size = max(src.dimensions) if max(src.dimensions) > 0 else 1.0
            if height is not None and extent <= 1e-9 * size:
                raise AddonError(
                    f"{src.name} is flat along {up_axis.upper()}: it has no height to scale to "
                    f"{self.opts.height:g} mm; set Target height to 0 to keep its size, or choose another Up axis"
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

    def import_wireprint(self, context, src, collection, schedule, created, previous=None):
        """The WirePrint-style wireframe from the finished `wireplan compare`, beside `src`;
        failures here are notes, and whatever this step made is removed again."""
        own = build.Created()
        try:
            if self.compare_error is not None:
                raise self.compare_error
            job = self.compare_job
            if job is None:  # the plan itself failed: never reached here
                raise cli.CliError("wireplan compare did not run")
            comparison = cli.compare_result(job.args, job.returncode, job.stdout, job.stderr)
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
                context, f"{src.name}.wireprint", wf, src, collection, own, world_offset=offset, tubes=self.opts.tubes, material=reused_material(previous)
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
        if self.opts.write_json:
            wanted.append(("json", f"{base}.plan.json"))
        if self.opts.write_gcode and "gcode" in plan.written:
            wanted.append(("gcode", f"{base}.gcode"))
        if self.opts.write_3mf and "3mf" in plan.written:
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


class OBJECT_OT_wireplan_progress(bpy.types.Operator):
    """The planning running in the background: its progress in the status bar; Esc or right-click cancels it"""

    bl_idname = "object.wireplan_progress"
    bl_label = "wireplan planning"
    bl_options = {"INTERNAL"}

    #: Seconds between polls of the CLI.
    INTERVAL = 0.1

    def invoke(self, context, event):
        wm = context.window_manager
        self._timer = wm.event_timer_add(self.INTERVAL, window=context.window)
        wm.modal_handler_add(self)
        BACKGROUND.watching = True
        self.show(context)
        return {"RUNNING_MODAL"}

    def show(self, context, clear=False):
        """The progress in the status bar (cleared with `clear`), the sidebar redrawn."""
        run, text = BACKGROUND.run, None
        if not clear and run is not None:
            what, fraction = run.progress()
            pct = f" ({fraction:.0%})" if fraction is not None else ""
            text = f"wireplan: planning {run.object_name}: {what}{pct}, {run.elapsed:.0f} s (Esc or right-click cancels)"
        if context.workspace is not None:
            context.workspace.status_text_set(text)
        for area in context.screen.areas if context.screen is not None else ():
            if area.type == "VIEW_3D":  # the sidebar shows the progress too
                area.tag_redraw()

    def end(self, context):
        context.window_manager.event_timer_remove(self._timer)
        BACKGROUND.watching = False
        self.show(context, clear=True)

    def cancel(self, context):
        """Blender ends the watcher itself (a file loaded, the window closed): the planning
        ends with it."""
        BACKGROUND.cancel()
        self.end(context)

    def modal(self, context, event):
        run = BACKGROUND.run
        if run is None:  # cancelled elsewhere (a file loaded, the add-on disabled)
            self.end(context)
            return {"CANCELLED"}
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            BACKGROUND.cancel()
            self.end(context)
            self.report({"INFO"}, "Planning cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            done = run.poll()
        except Exception:  # noqa: BLE001 - a failing poll must not leave the CLI running
            BACKGROUND.cancel()
            self.end(context)
            raise
        if not done:
            self.show(context)
            return {"PASS_THROUGH"}
        BACKGROUND.run = None
        self.end(context)
        LAST_REPORTS.clear()
        run.report = lambda kind, message: self.report({kind}, message)
        if not run.finish(context):
            return {"CANCELLED"}
        # The result as an undo step of its own: Ctrl Z removes it, Ctrl Shift Z brings it
        # back (named apart from the operator, so Adjust Last Operation undoes both).
        try:
            bpy.ops.ed.undo_push(message="wireplan result")
        except RuntimeError:
            pass
        return {"FINISHED"}


class OBJECT_OT_wireplan_cancel(bpy.types.Operator):
    """Cancel the planning running in the background (as Esc does)"""

    bl_idname = "object.wireplan_cancel"
    bl_label = "Cancel planning"
    bl_options = {"INTERNAL"}

    @classmethod
    def poll(cls, context):
        return BACKGROUND.run is not None

    def execute(self, context):
        BACKGROUND.cancel()
        self.report({"INFO"}, "Planning cancelled")
        return {"FINISHED"}


@bpy.app.handlers.persistent
def cancel_on_load(*_args):
    """A file being loaded ends the planning of the old one (and its watcher)."""
    BACKGROUND.cancel()
    BACKGROUND.watching = False


classes = (OBJECT_OT_plan_wireframe_print, OBJECT_OT_wireplan_progress, OBJECT_OT_wireplan_cancel)
