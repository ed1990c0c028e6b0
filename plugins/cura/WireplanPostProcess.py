# Wireplan post-processing script for Cura's PostProcessingPlugin.
# Part of wireplan (MIT OR Apache-2.0).
"""Runs the wireplan CLI on the model being sliced and puts its 5-axis wireframe G-code
into Cura's output (mode ``replace``), or appends wireplan's figures as comments beside
Cura's own G-code (mode ``append``).

Plans nothing itself: the model (Cura's scene mesh, written to a temporary STL, or the
file named in the settings) goes to ``wireplan plan`` / ``wireplan compare --json``, and
this script only rearranges the G-code text the CLI writes and the JSON it reports.
Anything that goes wrong comes back as a ``;WIREPLAN ERROR`` comment block in front of
Cura's unchanged G-code, plus a message in Cura's window.

Install: copy this file into Cura's ``scripts`` folder (see wireplan's README, section
"Cura post-processing script"), restart Cura, then Extensions > Post Processing >
Modify G-Code > Add a script > Wireplan.
"""

import json
import os
import re
import shutil
import struct
import subprocess
import tempfile
from typing import Any, Dict, List, Optional, Tuple

from ..Script import Script

#: Prefix of every comment line this script adds.
TAG = ";WIREPLAN"
#: First line of the block that reports a failure.
ERROR_TAG = ";WIREPLAN ERROR"

_SETTINGS = """{
    "name": "Wireplan (5-axis wireframe)",
    "key": "WireplanPostProcess",
    "metadata": {},
    "version": 2,
    "settings":
    {
        "wireplan_path":
        {
            "label": "wireplan executable",
            "description": "The wireplan command line program: a full path, or a name looked up on PATH.",
            "type": "str",
            "default_value": "wireplan"
        },
        "mode":
        {
            "label": "Mode",
            "description": "Replace: print wireplan's 5-axis wireframe instead of Cura's paths, keeping Cura's header comments and its start and end G-code. Append: keep Cura's G-code and append wireplan's figures (status, edges, strips, rotation, wire length, time) as comments, for a side-by-side with Cura's own Wire Printing.",
            "type": "enum",
            "options": {"replace": "Replace with wireplan G-code", "append": "Append wireplan figures"},
            "default_value": "replace"
        },
        "model_path":
        {
            "label": "Model file (optional)",
            "description": "Mesh to plan (.obj, .stl, .3mf, .gltf, .glb). Empty: the objects on Cura's build plate, as placed there.",
            "type": "str",
            "default_value": ""
        },
        "printer_profile":
        {
            "label": "Printer profile (optional)",
            "description": "wireplan printer profile (TOML, from 'wireplan printer --default'). Empty: wireplan's built-in profile. Its [gcode] start and end blocks are not used in replace mode: Cura's are.",
            "type": "str",
            "default_value": ""
        },
        "height_mm":
        {
            "label": "Model height",
            "description": "Scale the model to this height. 0 keeps its size (the scene's millimetres, or the file's units).",
            "unit": "mm",
            "type": "float",
            "default_value": 0,
            "minimum_value": "0"
        },
        "up_axis":
        {
            "label": "Up axis",
            "description": "Which axis of the model points up. Auto: +z for Cura's scene (written in the build plate's frame) and for STL and 3MF files, +y for OBJ and glTF files.",
            "type": "enum",
            "options": {"auto": "Auto", "+x": "+X", "-x": "-X", "+y": "+Y", "-y": "-Y", "+z": "+Z", "-z": "-Z"},
            "default_value": "auto"
        },
        "allow_incomplete":
        {
            "label": "Allow an incomplete plan",
            "description": "In replace mode, write the G-code of a plan that is infeasible or stuck (it leaves edges unprinted). Off: such a plan is reported as an error and Cura's G-code is kept.",
            "type": "bool",
            "default_value": false
        },
        "timeout_s":
        {
            "label": "Time limit",
            "description": "Stop wireplan after this long.",
            "unit": "s",
            "type": "int",
            "default_value": 600,
            "minimum_value": "1"
        },
        "keep_graphs":
        {
            "label": "Keep collision graphs",
            "description": "Keep each model's collision graph, so that slicing the same model again reads it instead of building it (wireplan's slowest stage). Needs a wireplan with --graph-cache; up to 1 GiB.",
            "type": "bool",
            "default_value": true
        },
        "graph_folder":
        {
            "label": "Graph folder (optional)",
            "description": "Where the collision graphs are kept. Empty: wireplan-graphs in Cura's data folder.",
            "type": "str",
            "default_value": "",
            "enabled": "keep_graphs"
        }
    }
}"""

#: Most disk the kept collision graphs may take, MiB (`--graph-cache-mb`).
GRAPH_CACHE_MB = 1024


class WireplanError(Exception):
    """A failure to report in the G-code and in Cura's window."""


class WireplanPostProcess(Script):
    """Cura post-processing script that hands the model to the wireplan CLI."""

    def getSettingDataString(self) -> str:
        return _SETTINGS

    def execute(self, data: List[str]) -> List[str]:
        try:
            settings = self._settings()
            _exe(settings)  # The most basic failure first.
            with tempfile.TemporaryDirectory(prefix="wireplan-cura-") as tmp:
                model, described = _model(settings, tmp)
                if settings["mode"] == "append":
                    return _append(data, settings, model, described, tmp)
                return _replace(data, settings, model, described, tmp)
        except WireplanError as e:
            return _with_error(data, str(e))
        except Exception as e:  # A bug here must not lose the user's G-code.
            return _with_error(data, "unexpected {}: {}".format(type(e).__name__, e))

    def _settings(self) -> Dict[str, Any]:
        """The settings, typed (values restored from Cura's stored script list may be
        strings)."""
        out = {}
        for key, definition in json.loads(_SETTINGS)["settings"].items():
            value = self.getSettingValueByKey(key)
            if value is None:
                value = definition["default_value"]
            kind = definition["type"]
            if kind == "bool":
                if isinstance(value, str):
                    value = value.strip().lower() in ("true", "1", "yes", "on")
                else:
                    value = bool(value)
            elif kind == "float":
                value = float(value or 0)
            elif kind == "int":
                value = int(float(value or 0))
            else:
                value = "" if value is None else str(value)
            out[key] = value
        return out


# The CLI.

def _exe(settings: Dict[str, Any]) -> str:
    name = os.path.expanduser(str(settings["wireplan_path"]).strip() or "wireplan")
    found = shutil.which(name)
    if found is None:
        raise WireplanError(
            "wireplan executable not found: {!r} (set the script's 'wireplan executable' "
            "setting to its full path, or put it on PATH)".format(name))
    return found


def _run(settings: Dict[str, Any], args: List[str]) -> subprocess.CompletedProcess:
    """Runs `wireplan ARGS`; raises WireplanError when it cannot run or times out."""
    exe = _exe(settings)
    timeout = max(1, int(settings["timeout_s"]))
    kwargs = {}
    if os.name == "nt":  # No console window popping up over Cura.
        kwargs["creationflags"] = getattr(subprocess, "CREATE_NO_WINDOW", 0)
    try:
        return subprocess.run([exe] + args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, timeout=timeout, check=False, **kwargs)
    except subprocess.TimeoutExpired:
        raise WireplanError("wireplan {} did not finish within {} s (raise the script's "
                            "'Time limit')".format(args[0], timeout))
    except OSError as e:
        raise WireplanError("cannot run {}: {}".format(exe, e))


def _stderr(proc: subprocess.CompletedProcess) -> str:
    return proc.stderr.decode("utf-8", "replace").strip()


def _cli_failed(what: str, proc: subprocess.CompletedProcess) -> WireplanError:
    return WireplanError("wireplan {} failed (exit {}):\n{}".format(
        what, proc.returncode, _stderr(proc) or "(no message)"))


def _input_args(settings: Dict[str, Any], model: str) -> List[str]:
    args = [model, "--quiet"]
    height = float(settings["height_mm"] or 0)
    if height > 0:
        args += ["--height", repr(height)]
    up = str(settings["up_axis"])
    if up and up != "auto":
        args += ["--up", up]
    profile = str(settings["printer_profile"]).strip()
    if profile:
        args += ["--printer", os.path.expanduser(profile)]
    return args


def _run_keeping_graphs(settings: Dict[str, Any], args: List[str]) -> subprocess.CompletedProcess:
    """Runs `wireplan ARGS` with `--graph-cache` when the setting is on; a wireplan too old
    to know the flag refuses it at once (exit 2, naming it), and runs again without."""
    if not settings["keep_graphs"]:
        return _run(settings, args)
    proc = _run(settings, args + ["--graph-cache", _graph_folder(settings), "--graph-cache-mb", str(GRAPH_CACHE_MB)])
    if proc.returncode == 2 and b"--graph-cache" in (proc.stderr or b""):
        return _run(settings, args)
    return proc


def _graph_folder(settings: Dict[str, Any]) -> str:
    """The setting's folder, else wireplan-graphs in Cura's data folder (in the system's
    temporary folder when Cura's is not known)."""
    folder = str(settings["graph_folder"]).strip()
    if folder:
        return os.path.abspath(os.path.expanduser(folder))
    try:
        from UM.Resources import Resources
        return os.path.join(Resources.getDataStoragePath(), "wireplan-graphs")
    except Exception:  # Cura's data folder unknown: still a folder that outlives the run.
        return os.path.join(tempfile.gettempdir(), "wireplan-graphs")


def _plan(settings: Dict[str, Any], model: str, tmp: str) -> Tuple[dict, str, int]:
    """Runs `wireplan plan`; returns the schedule JSON, the G-code path and the exit code
    (0 complete, 3 infeasible or stuck)."""
    plan_path = os.path.join(tmp, "plan.json")
    gcode_path = os.path.join(tmp, "plan.gcode")
    proc = _run_keeping_graphs(settings, ["plan"] + _input_args(settings, model) + ["-o", plan_path, "--gcode", gcode_path])
    code = proc.returncode
    if code not in (0, 3) or not os.path.isfile(plan_path):
        raise _cli_failed("plan", proc)
    with open(plan_path, encoding="utf-8") as f:
        plan = json.load(f)
    if not os.path.isfile(gcode_path):
        proc = _run(settings, ["gcode", plan_path, "-o", gcode_path, "--quiet"])
        if proc.returncode != 0:
            raise _cli_failed("gcode", proc)
    return plan, gcode_path, code


# The model.

def _model(settings: Dict[str, Any], tmp: str) -> Tuple[str, str]:
    """The mesh file to plan and how to describe it."""
    path = str(settings["model_path"]).strip()
    if path:
        path = os.path.expanduser(path)
        if not os.path.isfile(path):
            raise WireplanError("model file not found: {}".format(path))
        return path, path
    stl = os.path.join(tmp, "cura-scene.stl")
    objects, triangles = _write_scene_stl(stl)
    return stl, "Cura's build plate ({} object{}, {} triangles)".format(
        objects, "" if objects == 1 else "s", triangles)


def _printable(node: Any, plate: Optional[int]) -> bool:
    """Whether Cura would slice this scene node (as its StartSliceJob picks them)."""
    def ask(query, default):
        try:
            return query()
        except Exception:  # A node without the decorators Cura gives its own nodes.
            return default
    if not ask(lambda: node.callDecoration("isSliceable"), False):
        return False
    if ask(lambda: node.callDecoration("isNonPrintingMesh"), False):
        return False
    if not ask(node.isVisible, True) or ask(node.isOutsideBuildArea, False):
        return False
    on = ask(lambda: node.callDecoration("getBuildPlateNumber"), None)
    if plate is not None and on is not None and on != plate:
        return False
    mesh = node.getMeshData()
    return mesh is not None and mesh.getVertexCount() > 0


def _write_scene_stl(path: str) -> Tuple[int, int]:
    """Writes the printable objects of Cura's scene as one binary STL in the build plate's
    frame (Cura's scene is Y-up; like CuraEngine's input this file is Z-up, mm)."""
    try:
        import numpy
        from cura.CuraApplication import CuraApplication
        from cura.Scene.CuraSceneNode import CuraSceneNode
        from UM.Scene.Iterator.DepthFirstIterator import DepthFirstIterator
    except ImportError as e:
        raise WireplanError("no model: the 'Model file' setting is empty and Cura's scene "
                            "is not available ({})".format(e))
    app = CuraApplication.getInstance()
    if app is None:
        raise WireplanError("no model: the 'Model file' setting is empty and Cura is not running")
    try:
        plate = app.getMultiBuildPlateModel().activeBuildPlate
    except Exception:
        plate = None
    chunks = []
    objects = 0
    for node in DepthFirstIterator(app.getController().getScene().getRoot()):
        if not isinstance(node, CuraSceneNode) or not _printable(node, plate):
            continue
        mesh = node.getMeshData()
        world = mesh.getTransformed(node.getWorldTransformation())
        vertices = numpy.asarray(world.getVertices(), dtype=numpy.float64)
        indices = world.getIndices()
        if indices is None:
            tris = vertices[: len(vertices) // 3 * 3].reshape(-1, 3, 3)
        else:
            tris = vertices[numpy.asarray(indices, dtype=numpy.int64).reshape(-1, 3)]
        chunks.append(tris)
        objects += 1
    if not chunks:
        raise WireplanError("no model: Cura's build plate has no printable object")
    tris = numpy.concatenate(chunks)
    # Scene (x, y up, z toward the front) to build plate (x, -z, y), as Cura's
    # StartSliceJob hands meshes to CuraEngine.
    tris = tris[:, :, [0, 2, 1]]
    tris[:, :, 1] *= -1.0
    record = numpy.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
    out = numpy.zeros(len(tris), dtype=record)
    normals = numpy.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    lengths = numpy.linalg.norm(normals, axis=1, keepdims=True)
    out["normal"] = numpy.divide(normals, lengths, out=numpy.zeros_like(normals), where=lengths > 0)
    out["vertices"] = tris
    with open(path, "wb") as f:
        f.write(b"wireplan: Cura scene, build plate frame, Z up, mm".ljust(80, b" "))
        f.write(struct.pack("<I", len(out)))
        f.write(out.tobytes())
    return objects, len(tris)


# Replace mode.

def _replace(data: List[str], settings: Dict[str, Any], model: str, described: str, tmp: str) -> List[str]:
    cura = _split_cura(data)
    plan, gcode_path, code = _plan(settings, model, tmp)
    stats = plan.get("stats", {})
    printed, edges = stats.get("printed", len(plan["steps"])), stats.get("edges", len(plan["edges"]))
    if code == 3 and not settings["allow_incomplete"]:
        raise WireplanError(_incomplete(plan))
    with open(gcode_path, encoding="utf-8") as f:
        header, strips = _split_wireplan(f.read(), plan)
    if not strips:
        raise WireplanError("the plan has no step to print ({}: {} of {} edges)".format(
            plan.get("status"), printed, edges))

    start = re.sub(r"(?m)^;LAYER_COUNT:\d+", ";LAYER_COUNT:{}".format(len(strips)), cura["start"])
    if not start.endswith("\n"):
        start += "\n"
    lead = [TAG + ": replace mode: Cura's paths replaced by wireplan's 5-axis wireframe",
            TAG + ": model: {}, planned at {}".format(described, _size(plan)),
            TAG + ": plan: {}, {} of {} edges, {} strips (one ;LAYER: each), total rotation {:.3f} deg".format(
                plan.get("status"), printed, edges, stats.get("strips", len(strips)),
                float(stats.get("total_rotation_deg", 0.0)))]
    if code == 3:
        lead.append(TAG + ": WARNING: incomplete plan, unprinted edges: {}".format(len(plan.get("unprinted", []))))
    lead += header
    mode, e = cura["state_before_layers"]
    if mode == "absolute" and e is not None and e < 0:
        lead.append("G1 E0 ; undo the retraction at the end of Cura's start G-code")
    lead += ["G92 E0", "G90 ; absolute positions (wireplan)", "M83 ; relative extrusion (wireplan)"]
    start += "\n".join(lead) + "\n"

    layers = [";LAYER:{}\n".format(i) + "\n".join(lines) + "\n" for i, lines in enumerate(strips)]

    mode, e = cura["state_before_end"]
    tail = [TAG + ": end of wireplan's paths; Cura's end G-code follows"]
    if mode == "absolute":
        tail += ["M82 ; absolute extrusion, as Cura's end G-code expects",
                 "G92 E{} ; Cura's extruder position before its end G-code".format(_num(e or 0.0))]
    end = "\n".join(tail) + "\n" + cura["end"]
    return [cura["header"], start] + layers + [end]


def _incomplete(plan: dict) -> str:
    stats = plan.get("stats", {})
    lines = ["the plan is {}: {} of {} edges can be printed, so Cura's G-code is kept".format(
        plan.get("status"), stats.get("printed", len(plan.get("steps", []))),
        stats.get("edges", len(plan.get("edges", []))))]
    for u in plan.get("unprinted", [])[:5]:
        lines.append("edge {}: {}".format(u.get("edge"), u.get("reason")))
    more = len(plan.get("unprinted", [])) - 5
    if more > 0:
        lines.append("... and {} more unprinted edges".format(more))
    lines.append("(switch on 'Allow an incomplete plan' to print it anyway, or try another "
                 "up axis; 'wireplan plan MODEL --html plan.html' shows the unprinted edges)")
    return "\n".join(lines)


def _split_wireplan(text: str, plan: dict) -> Tuple[List[str], List[List[str]]]:
    """Wireplan's G-code as (its header comments, the lines of each strip), without the
    profile's start and end blocks, which Cura's replace."""
    lines = text.splitlines()
    header = []
    for line in lines:
        if not line.startswith(";"):
            break
        header.append(line)
    first = next((i for i, l in enumerate(lines) if l.startswith("; step ")), None)
    if first is None:
        return header, []
    end_block = plan.get("printer", {}).get("gcode", {}).get("end", "").splitlines()
    stop = len(lines)
    if stop and lines[-1].startswith("; end of wireplan G-code"):
        stop -= 1
    if end_block:
        if lines[stop - len(end_block):stop] != end_block:
            raise WireplanError("wireplan's G-code does not end with the profile's end block")
        stop -= len(end_block)
    strips, current, strip = [], None, None
    for line in lines[first:stop]:
        m = re.match(r"; step \d+: .*\bstrip (\d+)", line)
        if m and m.group(1) != strip:
            strip = m.group(1)
            current = []
            strips.append(current)
        current.append(line)
    return header, strips


_LAYER = re.compile(r"^;LAYER:-?\d+", re.M)


def _split_cura(data: List[str]) -> Dict[str, Any]:
    """Cura's G-code as its header comments, its start G-code (everything before the first
    ;LAYER:), its end G-code (after the last layer's ;TIME_ELAPSED:, or the chunks after the
    last layer) and the extrusion state before the layers and before the end."""
    if not data:
        raise WireplanError("Cura handed over no G-code")
    text = "".join(data)
    first_layer = _LAYER.search(text)
    if first_layer is None:
        raise WireplanError("Cura's G-code has no ;LAYER: comment, so its start and end "
                            "G-code cannot be told from its paths")
    before = text[:first_layer.start()]
    if _LAYER.search(data[0]) is None and all(
            not l.strip() or l.lstrip().startswith(";") for l in data[0].splitlines()):
        header = data[0]
    else:
        header = re.match(r"(?:[ \t]*(?:;[^\n]*)?\n)*", before).group(0)
    start = before[len(header):]

    last_layer = list(_LAYER.finditer(text))[-1]
    elapsed = list(re.finditer(r"^;TIME_ELAPSED:[^\n]*\n?", text[last_layer.start():], re.M))
    if elapsed:
        end_at = last_layer.start() + elapsed[-1].end()
    else:
        end_at, offset = len(text), 0
        for chunk in data:
            offset += len(chunk)
            if offset > last_layer.start():
                end_at = offset
                break
    return {
        "header": header,
        "start": start,
        "end": text[end_at:],
        "state_before_layers": _extrusion_state(before),
        "state_before_end": _extrusion_state(text[:end_at]),
    }


def _extrusion_state(text: str) -> Tuple[str, Optional[float]]:
    """The extrusion mode ('absolute' or 'relative') and the absolute E position at the
    end of `text` (None when unknown)."""
    mode, e = "absolute", None
    for raw in text.splitlines():
        words = raw.split(";", 1)[0].split()
        if not words:
            continue
        code = words[0].upper()
        if code == "M82":
            mode = "absolute"
        elif code == "M83":
            mode = "relative"
        elif code in ("G0", "G1", "G00", "G01", "G92"):
            for w in words[1:]:
                if w[:1].upper() == "E":
                    try:
                        value = float(w[1:])
                    except ValueError:
                        continue
                    if code == "G92" or mode == "absolute":
                        e = value
                    elif e is not None:
                        e += value
    return mode, e


def _num(x: float) -> str:
    s = "{:.5f}".format(x).rstrip("0").rstrip(".")
    return "0" if s in ("", "-0") else s


# Append mode.

def _append(data: List[str], settings: Dict[str, Any], model: str, described: str, tmp: str) -> List[str]:
    plan, _, _ = _plan(settings, model, tmp)
    cura_gcode = os.path.join(tmp, "cura.gcode")
    with open(cura_gcode, "w", encoding="utf-8") as f:
        f.write("".join(data))
    args = ["compare"] + _input_args(settings, model) + ["--json"]
    proc = _run_keeping_graphs(settings, args + ["--wireprint-gcode", cura_gcode])
    note = None
    if proc.returncode != 0:
        note = "Cura's G-code not measured: " + (_stderr(proc).splitlines() or ["(no message)"])[-1]
        proc = _run_keeping_graphs(settings, args)
        if proc.returncode != 0:
            raise _cli_failed("compare", proc)
    try:
        comparison = json.loads(proc.stdout.decode("utf-8"))
    except ValueError as e:
        raise WireplanError("wireplan compare printed no JSON: {}".format(e))

    stats = plan.get("stats", {})
    rows = {r.get("method"): r for r in comparison.get("rows", [])}
    ours = rows.get("wireplan", {})
    out = [TAG + " BEGIN figures (append mode: the G-code above is Cura's own, unchanged)",
           TAG + ": model: {}, planned at {}".format(described, _size(plan)),
           TAG + ": profile: {}".format(plan.get("printer", {}).get("name", "?")),
           TAG + ": plan (wireplan plan): status {}, printed {}/{} edges, {} strips, total rotation {} deg".format(
               plan.get("status"), stats.get("printed"), stats.get("edges"), stats.get("strips"),
               _fixed(stats.get("total_rotation_deg"), 3)),
           TAG + ": wireplan compare row: wire {} mm, time {} min".format(
               _fixed(ours.get("depiction", {}).get("wire_length_mm"), 1), _fixed(_minutes(ours.get("time_s")), 2)),
           TAG + ": compare (wireplan compare --json; its wireplan row is the paper's method without recovery):",
           TAG + ":   method | edges | printed | unprinted | strips | rotation deg | wire mm | time min"]
    for r in comparison.get("rows", []):
        name = r.get("method", "?")
        if name == "cura-wireprint":
            name = "cura (this G-code)"
        out.append(TAG + ":   {} | {} | {} | {} | {} | {} | {} | {}".format(
            name, _fixed(r.get("edges"), 0), _fixed(r.get("printed"), 0), _fixed(r.get("unprinted"), 0),
            _fixed(r.get("strips"), 0), _fixed(r.get("total_rotation_deg"), 1),
            _fixed(r.get("depiction", {}).get("wire_length_mm"), 1), _fixed(_minutes(r.get("time_s")), 2)))
    if note:
        out.append(TAG + ": " + note)
    out.append(TAG + " END")
    result = list(data)
    last = result[-1] if result else ""
    if last and not last.endswith("\n"):
        last += "\n"
    if result:
        result[-1] = last + "\n".join(out) + "\n"
    else:
        result = ["\n".join(out) + "\n"]
    return result


def _size(plan: dict) -> str:
    size = plan.get("placement", {}).get("size_mm")
    if not size or len(size) != 3:
        return "an unknown size"
    return "{} x {} x {} mm".format(*(_fixed(v, 3) for v in size))


def _minutes(seconds: Optional[float]) -> Optional[float]:
    return None if seconds is None else float(seconds) / 60.0


def _fixed(x: Any, digits: int) -> str:
    if x is None:
        return "-"
    try:
        return "{:.{}f}".format(float(x), digits)
    except (TypeError, ValueError):
        return str(x)


# Failures.

def _with_error(data: List[str], message: str) -> List[str]:
    """Cura's G-code unchanged, with a ;WIREPLAN ERROR block in front of it."""
    lines = [ERROR_TAG]
    lines += [ERROR_TAG + ": " + l.rstrip() for l in message.splitlines() if l.strip()]
    lines.append(ERROR_TAG + ": the G-code below is Cura's own, unchanged")
    block = "\n".join(lines) + "\n"
    result = list(data)
    if not result:
        result = [block]
    elif result[0].startswith(";START_OF_HEADER") and ";END_OF_HEADER\n" in result[0]:
        # Griffin (Ultimaker) headers must stay on the first lines.
        at = result[0].index(";END_OF_HEADER\n") + len(";END_OF_HEADER\n")
        result[0] = result[0][:at] + block + result[0][at:]
    else:
        result[0] = block + result[0]
    _tell_user(message)
    return result


def _tell_user(message: str) -> None:
    """A message in Cura's window and its log; nothing when Cura is not running."""
    try:
        from UM.Application import Application
        if Application.getInstance() is None:
            return
        from UM.Logger import Logger
        from UM.Message import Message
        Logger.log("e", "Wireplan post-processing: %s", message)
        kwargs = {"title": "Wireplan"}
        message_type = getattr(Message, "MessageType", None)
        if message_type is not None:
            kwargs["message_type"] = message_type.ERROR
        Message(message + "\nCura's G-code was kept unchanged.", **kwargs).show()
    except Exception:
        pass
