"""The wireplan post-processing script inside a real, headless Cura 4.13: loaded by Cura's
own PostProcessingPlugin, configured through its setting stack, run by the plugin's own
execute() on G-code that CuraEngine 4.13 slices here, and checked against what the
wireplan CLI writes for the same model."""

import json
import os
import re
import struct
import sys
import time

import pytest

from conftest import fdmprinter, run

SCRIPT_KEY = "WireplanPostProcess"


# Models, G-code and Cura's layer list.

def box_triangles(sx, sy, sz, rows):
    """A closed box on the plane z = 0 centred on the origin, Z up (the build plate's
    frame), its side walls cut into `rows` bands; triangles as 3 (x, y, z) tuples."""
    xs, ys = (-sx / 2, sx / 2), (-sy / 2, sy / 2)
    ring = [(xs[0], ys[0]), (xs[1], ys[0]), (xs[1], ys[1]), (xs[0], ys[1])]
    zs = [sz * i / rows for i in range(rows + 1)]
    tris = []
    for i in range(4):
        (x0, y0), (x1, y1) = ring[i], ring[(i + 1) % 4]
        for za, zb in zip(zs, zs[1:]):
            a, b, c, d = (x0, y0, za), (x1, y1, za), (x1, y1, zb), (x0, y0, zb)
            tris += [(a, b, c), (a, c, d)]
    bottom = [(x, y, 0.0) for x, y in ring]
    top = [(x, y, sz) for x, y in ring]
    tris += [(bottom[0], bottom[2], bottom[1]), (bottom[0], bottom[3], bottom[2])]
    tris += [(top[0], top[1], top[2]), (top[0], top[2], top[3])]
    return tris


def write_stl(path, tris):
    with open(path, "wb") as f:
        f.write(b"test box".ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<3f", 0, 0, 0))
            for p in t:
                f.write(struct.pack("<3f", *p))
            f.write(b"\0\0")


def cura_slice(stl, out, *settings):
    """CuraEngine 4.13 G-code for `stl` (settings before -l; its stderr is noise)."""
    args = ["CuraEngine", "slice", "-j", fdmprinter(),
            "-s", "machine_center_is_zero=true", "-s", "adhesion_type=none",
            "-s", "layer_height=0.5", "-s", "infill_sparse_density=0"]
    for s in settings:
        args += ["-s", s]
    proc = run(args + ["-l", str(stl), "-o", str(out)])
    assert proc.returncode == 0, "CuraEngine failed"
    with open(str(out)) as f:
        return f.read()


def cura_chunks(text):
    """The G-code as the list Cura's backend hands post-processing scripts: the header
    comments (;FLAVOR ... ;Generated with), the start G-code (up to ;LAYER:0), one chunk
    per ;LAYER:, and the end G-code (after the last layer's ;TIME_ELAPSED:)."""
    lines = text.splitlines(keepends=True)
    gen = next(i for i, l in enumerate(lines) if l.startswith(";Generated with"))
    header, rest = "".join(lines[:gen + 1]), "".join(lines[gen + 1:])
    parts = re.split(r"(?m)^(?=;LAYER:\d)", rest)
    start, layers = parts[0], parts[1:]
    last = layers[-1]
    cut = [m.end() for m in re.finditer(r"(?m)^;TIME_ELAPSED:.*\n", last)][-1]
    layers[-1], end = last[:cut], last[cut:]
    assert header.startswith(";FLAVOR:") and "M109" in start and layers[-1] and end
    return [header, start] + layers + [end]


def words(line):
    code = line.split(";", 1)[0].split()
    return {w[0].upper(): w[1:] for w in code}


def extruding_moves(text):
    """G1 moves that go somewhere while the extruder advances."""
    out = []
    for line in text.splitlines():
        w = words(line)
        if line.startswith("G1") and "E" in w and float(w["E"]) > 0 and any(k in w for k in "XYZ"):
            out.append(line)
    return out


def motion_lines(wireplan_gcode):
    """The G0/G1/G4 lines of the steps of a wireplan G-code file (start and end blocks off):
    from the first step to the last lift, and the turn back to level after it, if any."""
    lines = wireplan_gcode.splitlines()
    first = next(i for i, l in enumerate(lines) if l.startswith("; step "))
    body = lines[first:]
    body = body[:max(i for i, l in enumerate(body) if "; lift" in l or "; turn the platform" in l) + 1]
    return [l for l in body if l[:2] in ("G0", "G1", "G4")]


# Running the script the way Cura does.

def run_script(plugin, app, data, **settings):
    """Adds the script to the plugin's list (as the dialog's 'Add a script' does), sets its
    settings as text on its instance container (as the plugin restores a saved script list,
    `_restoreScriptInforFromMetadata`), then lets the plugin's execute() post-process
    `data` as the scene's G-code of build plate 0."""
    while plugin.scriptList:
        plugin.removeScriptByIndex(0)
    plugin.addScriptToList(SCRIPT_KEY)
    script = plugin._script_list[-1]
    for key, value in settings.items():
        script._instance.setProperty(key, "value", str(value))
    scene = app.getController().getScene()
    scene.gcode_dict = {0: list(data)}
    plugin.execute(None)
    return scene.gcode_dict[0]


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("work")


@pytest.fixture(scope="session")
def box(work):
    """A 20 x 20 x 30 mm box, walls in 3 bands, as STL, and CuraEngine's G-code for it."""
    stl = work / "box.stl"
    write_stl(str(stl), box_triangles(20.0, 20.0, 30.0, 3))
    return stl, cura_chunks(cura_slice(stl, work / "box.gcode"))


@pytest.fixture(scope="session")
def profile(work, wireplan):
    """wireplan's default profile with the rotary axes renamed A (tilt) and W (turn)."""
    text = run([wireplan, "printer", "--default"]).stdout.decode()
    text = text.replace('b_axis = "B"', 'b_axis = "A"').replace('c_axis = "C"', 'c_axis = "W"')
    assert 'b_axis = "A"' in text and 'c_axis = "W"' in text
    path = work / "renamed-axes.toml"
    path.write_text(text)
    return path


def cli_plan(wireplan, work, name, *args):
    """What the CLI itself plans and writes for these arguments: (schedule, G-code)."""
    plan, gcode = work / (name + ".plan.json"), work / (name + ".gcode")
    proc = run([wireplan, "plan"] + [str(a) for a in args] + ["--quiet", "-o", str(plan), "--gcode", str(gcode)])
    assert proc.returncode in (0, 3), proc.stderr.decode()
    return json.loads(plan.read_text()), gcode.read_text()


def assert_replays_cleanly(wireplan, work, name, text):
    """The wireplan section of the spliced G-code `text` (from the replace-mode header to
    the end marker), replayed by `wireplan simulate` against the plan `work/NAME.plan.json`
    that `cli_plan` wrote: no move may collide."""
    lines = text.splitlines()
    first = next(i for i, l in enumerate(lines) if l.startswith(";WIREPLAN: replace mode"))
    last = next(i for i, l in enumerate(lines) if l.startswith(";WIREPLAN: end of wireplan's paths"))
    section = work / (name + ".cura-section.gcode")
    section.write_text("\n".join(lines[first:last]) + "\n")
    sim = run([wireplan, "simulate", str(section), "--plan", str(work / (name + ".plan.json"))])
    assert sim.returncode == 0 and b"No move collides" in sim.stdout, (sim.stdout + sim.stderr).decode()


# Tests.

def test_cura_loads_the_script_and_its_settings(post_processing):
    import sys
    from PostProcessingPlugin.Script import Script
    assert SCRIPT_KEY in post_processing.loadedScriptList
    module = sys.modules[SCRIPT_KEY]  # where loadScripts() registers it
    assert module.__name__ == "PostProcessingPlugin.PostProcessingPlugin." + SCRIPT_KEY
    assert issubclass(getattr(module, SCRIPT_KEY), Script)
    assert post_processing.getScriptLabelByKey(SCRIPT_KEY) == "Wireplan (5-axis wireframe)"
    while post_processing.scriptList:
        post_processing.removeScriptByIndex(0)
    post_processing.addScriptToList(SCRIPT_KEY)
    assert post_processing.scriptList == [SCRIPT_KEY]
    from UM.Settings.ContainerRegistry import ContainerRegistry
    definition = ContainerRegistry.getInstance().findDefinitionContainers(id=SCRIPT_KEY)[0]
    keys = [d.key for d in definition.definitions]
    assert keys == ["wireplan_path", "mode", "model_path", "printer_profile", "height_mm",
                    "up_axis", "allow_incomplete", "timeout_s", "keep_graphs", "graph_folder"]
    stack = ContainerRegistry.getInstance().findContainerStacks(id=post_processing.selectedScriptStackId)[0]
    assert stack.getProperty("wireplan_path", "value") == "wireplan"
    assert stack.getProperty("mode", "value") == "replace"
    assert stack.getProperty("up_axis", "value") == "auto"
    assert set(stack.getProperty("up_axis", "options")) == {"auto", "+x", "-x", "+y", "-y", "+z", "-z"}
    assert set(stack.getProperty("mode", "options")) == {"replace", "append"}
    assert stack.getProperty("keep_graphs", "value") is True


def test_replace_mode_prints_the_plan_between_curas_start_and_end(post_processing, cura_app, box, profile, wireplan, work):
    stl, data = box
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl),
                     printer_profile=str(profile))
    text = "".join(out)
    assert ";WIREPLAN ERROR" not in text
    plan, reference = cli_plan(wireplan, work, "box", stl, "--printer", profile)
    assert plan["status"] == "complete"
    steps, strips = plan["steps"], sorted({s["strip"] for s in plan["steps"]})

    # Cura's header comments, unchanged (the plugin adds ;POSTPROCESSED), and its start block.
    assert out[0] == data[0] + ";POSTPROCESSED\n"
    assert out[0].startswith(";FLAVOR:Marlin\n") and ";Generated with Cura_SteamEngine 4.13" in out[0]
    cura_start = re.sub(r";LAYER_COUNT:\d+", ";LAYER_COUNT:{}".format(len(strips)), data[1])
    assert out[1].startswith(cura_start)
    # One ;LAYER: chunk per strip, then Cura's end block.
    layers = out[2:-1]
    assert len(layers) == len(strips) > 1
    assert [l.splitlines()[0] for l in layers] == [";LAYER:{}".format(i) for i in range(len(strips))]
    assert out[-1].endswith(data[-1]) and "M104 S0" in out[-1]
    # None of Cura's own paths are left.
    assert ";TYPE:" not in text and ";MESH:" not in text

    # The 5-axis moves of the plan: one extruding move per step, the platform turned with
    # the profile's axis letters, and the same moves the CLI writes for this model.
    body = "".join(layers)
    assert len(extruding_moves(body)) == len(steps) == len(plan["edges"])
    assert extruding_moves(text) == extruding_moves(body) + extruding_moves(data[1]) + extruding_moves(data[-1])
    turns = [l for l in body.splitlines() if l.startswith("G0 ") and "A" in words(l) and "W" in words(l)]
    assert turns and not any("B" in words(l) or "C" in words(l) for l in body.splitlines())
    assert [l for l in body.splitlines() if l[:2] in ("G0", "G1", "G4")] == motion_lines(reference)
    # What the printer runs between Cura's start and end blocks, replayed independently
    # against the plan: no move may collide.
    assert_replays_cleanly(wireplan, work, "box", text)
    for i, layer in enumerate(layers):
        assert {int(m) for m in re.findall(r"; step \d+: .*strip (\d+)", layer)} == {strips[i]}
    # Relative extrusion for the strands, absolute again for Cura's end block.
    assert "M83" in out[1].split(";LAYER_COUNT")[1] and out[-1].lstrip(";WIREPLAN").count("M82") >= 1
    assert ";WIREPLAN: plan: complete, {0} of {0} edges".format(len(steps)) in out[1]


def test_replace_mode_plans_the_mesh_of_curas_scene(post_processing, cura_app, wireplan, work, box):
    """With no model file, the script plans the scene's sliceable nodes, transformed and
    turned from Cura's Y-up scene into the build plate's Z-up frame."""
    import numpy
    from UM.Math.Vector import Vector
    from UM.Mesh.MeshBuilder import MeshBuilder
    from cura.Scene.BuildPlateDecorator import BuildPlateDecorator
    from cura.Scene.CuraSceneNode import CuraSceneNode
    from cura.Scene.SliceableObjectDecorator import SliceableObjectDecorator

    tris = box_triangles(20.0, 20.0, 30.0, 3)
    plate = numpy.array(tris, dtype=numpy.float32).reshape(-1, 3)
    scene_vertices = numpy.stack([plate[:, 0], plate[:, 2], -plate[:, 1]], axis=1)  # plate (x, y, z) -> scene (x, z, -y)
    builder = MeshBuilder()
    builder.setVertices(scene_vertices)
    builder.setIndices(numpy.arange(len(scene_vertices), dtype=numpy.int32).reshape(-1, 3))
    # Without per-object settings: those need a machine (global and extruder stacks), which
    # a headless Cura without its first-run setup has not got.
    node = CuraSceneNode(no_setting_override=True)
    node.setMeshData(builder.build())
    node.addDecorator(SliceableObjectDecorator())
    node.addDecorator(BuildPlateDecorator(0))
    node.setScale(Vector(1.0, 2.0, 1.0))  # scene Y is up: the box becomes 60 mm tall
    node.setPosition(Vector(15.0, 0.0, -5.0))
    ignored = CuraSceneNode(no_setting_override=True)  # not sliceable (like a support blocker's helper): left out
    ignored.setMeshData(builder.build())
    ignored.addDecorator(BuildPlateDecorator(0))
    root = cura_app.getController().getScene().getRoot()
    root.addChild(node)
    root.addChild(ignored)
    try:
        _, data = box
        out = run_script(post_processing, cura_app, data, wireplan_path=wireplan)
    finally:
        root.removeChild(node)
        root.removeChild(ignored)
    text = "".join(out)
    assert ";WIREPLAN ERROR" not in text
    assert ";WIREPLAN: model: Cura's build plate (1 object, {} triangles), planned at 20.000 x 20.000 x 60.000 mm".format(len(tris)) in text

    tall = work / "tall-box.stl"
    write_stl(str(tall), box_triangles(20.0, 20.0, 60.0, 3))
    plan, reference = cli_plan(wireplan, work, "tall-box", tall)
    body = "".join(out[2:-1])
    assert len(extruding_moves(body)) == len(plan["steps"])
    assert [l for l in body.splitlines() if l[:2] in ("G0", "G1", "G4")] == motion_lines(reference)
    assert_replays_cleanly(wireplan, work, "tall-box", text)
    assert any(l.startswith("G0 B") and " C" in l for l in body.splitlines())


@pytest.fixture(scope="session")
def wireprint(box, work):
    """CuraEngine's WirePrint G-code for the box (no ;LAYER_COUNT; one ;TIME_ELAPSED, at
    the end of the last layer)."""
    stl, _ = box
    return cura_chunks(cura_slice(stl, work / "box-wireprint.gcode", "wireframe_enabled=true", "wireframe_height=6"))


def test_replace_mode_on_curas_wireprint_gcode(post_processing, cura_app, box, wireprint, wireplan):
    stl, _ = box
    data = wireprint
    assert all(";LAYER_COUNT:" not in chunk for chunk in data)
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl))
    assert ";WIREPLAN ERROR" not in "".join(out)
    assert out[0] == data[0] + ";POSTPROCESSED\n"
    assert out[1].startswith(data[1]) and out[-1].endswith(data[-1])
    assert all(chunk.startswith(";LAYER:") for chunk in out[2:-1])
    body = "".join(out[2:-1])
    steps = int(re.search(r"; steps: (\d+)", out[1]).group(1))
    assert len(extruding_moves(body)) == steps > 0
    assert ";TYPE:" not in body


def test_without_time_elapsed_the_end_is_the_chunk_after_the_last_layer(post_processing, cura_app, box, wireplan):
    stl, data = box
    data = [re.sub(r"(?m)^;TIME_ELAPSED:.*\n", "", chunk) for chunk in data]
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl))
    assert ";WIREPLAN ERROR" not in "".join(out)
    assert out[-1].endswith("\n" + data[-1]) and ";TYPE:" not in "".join(out)


def test_append_mode_adds_wireplans_figures_beside_curas_wireprint(post_processing, cura_app, box, wireprint, wireplan, work):
    stl, _ = box
    data = wireprint
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl), mode="append")
    assert out[0] == data[0] + ";POSTPROCESSED\n"
    assert out[1:-1] == data[1:-1]
    assert out[-1].startswith(data[-1])
    block = out[-1][len(data[-1]):]
    lines = block.splitlines()
    assert lines[0].startswith(";WIREPLAN BEGIN") and lines[-1] == ";WIREPLAN END"
    assert all(l.startswith(";WIREPLAN") for l in lines)

    plan, _ = cli_plan(wireplan, work, "box-append", stl)
    stats = plan["stats"]
    assert ";WIREPLAN: plan (wireplan plan): status complete, printed {0}/{0} edges, {1} strips, total rotation {2:.3f} deg".format(
        stats["edges"], stats["strips"], stats["total_rotation_deg"]) in lines
    proc = run([wireplan, "compare", str(stl), "--quiet", "--json", "--wireprint-gcode", str(work / "box-wireprint.gcode")])
    assert proc.returncode == 0, proc.stderr.decode()
    rows = {r["method"]: r for r in json.loads(proc.stdout.decode())["rows"]}
    ours, cura = rows["wireplan"], rows["cura-wireprint"]
    assert ";WIREPLAN: wireplan compare row: wire {:.1f} mm, time {:.2f} min".format(
        ours["depiction"]["wire_length_mm"], ours["time_s"] / 60) in lines
    assert ";WIREPLAN:   cura (this G-code) | {0} | {0} | - | {1} | - | {2:.1f} | {3:.2f}".format(
        cura["edges"], cura["strips"], cura["depiction"]["wire_length_mm"], cura["time_s"] / 60) in lines
    assert cura["edges"] > 0 and any(l.startswith(";WIREPLAN:   bfs | ") for l in lines)


def test_a_missing_wireplan_keeps_curas_gcode_and_says_so(post_processing, cura_app, box, wireplan):
    stl, data = box
    messages = len(cura_app.getVisibleMessages())
    out = run_script(post_processing, cura_app, data, wireplan_path="/nonexistent/wireplan", model_path=str(stl))
    assert out[0].endswith(data[0] + ";POSTPROCESSED\n")
    block = out[0][:len(out[0]) - len(data[0] + ";POSTPROCESSED\n")]
    assert block == (";WIREPLAN ERROR\n"
                     ";WIREPLAN ERROR: wireplan executable not found: '/nonexistent/wireplan' (set the script's "
                     "'wireplan executable' setting to its full path, or put it on PATH)\n"
                     ";WIREPLAN ERROR: the G-code below is Cura's own, unchanged\n")
    assert out[1:] == data[1:]
    shown = cura_app.getVisibleMessages()[messages:]
    assert [m.getTitle() for m in shown] == ["Wireplan"]
    assert "wireplan executable not found" in shown[0].getText()
    assert "Cura's G-code was kept unchanged" in shown[0].getText()

    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path="/nonexistent/model.stl")
    assert out[0].startswith(";WIREPLAN ERROR\n;WIREPLAN ERROR: model file not found: /nonexistent/model.stl\n")
    assert out[0].endswith(data[0] + ";POSTPROCESSED\n") and out[1:] == data[1:]


def test_the_error_block_stays_below_a_griffin_header(post_processing, cura_app, box):
    """Ultimaker's Griffin flavour needs its header on the first lines."""
    _, data = box
    griffin = [";START_OF_HEADER\n;HEADER_VERSION:0.1\n;FLAVOR:Griffin\n;END_OF_HEADER\n;Generated with Cura_SteamEngine 4.13.0\n"] + data[1:]
    out = run_script(post_processing, cura_app, griffin, wireplan_path="/nonexistent/wireplan")
    head, rest = griffin[0].split(";Generated with", 1)
    assert out[0].startswith(head + ";WIREPLAN ERROR\n;WIREPLAN ERROR: wireplan executable not found")
    assert out[0].endswith(";Generated with" + rest + ";POSTPROCESSED\n") and out[1:] == data[1:]


def test_the_clis_error_message_is_reported(post_processing, cura_app, box, wireplan, work):
    _, data = box
    bad = work / "not-a-mesh.stl"
    bad.write_text("solid nothing\nthis is not an STL\n")
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(bad))
    proc = run([wireplan, "plan", str(bad), "--quiet", "-o", str(work / "x.json")])
    assert proc.returncode == 2
    message = proc.stderr.decode().strip().splitlines()[0]
    assert ";WIREPLAN ERROR: wireplan plan failed (exit 2):\n;WIREPLAN ERROR: " + message in out[0]
    assert out[0].endswith(data[0] + ";POSTPROCESSED\n") and out[1:] == data[1:]


SLOW_CLI = """#!/bin/sh
# Stands in for a wireplan CLI that is still planning: notes its arguments, then sleeps far
# past the time limit (exec, so that the script's kill stops the sleep itself).
printf '%s\\n' "$*" >> "{log}"
exec sleep {seconds}
"""


def test_a_time_out_is_reported(post_processing, cura_app, box, work):
    """The CLI is a stand-in that sleeps 60 s, so the 1 s limit is what ends the run however
    fast planning gets: the script stops it, reports the time-out and keeps Cura's G-code."""
    stl, data = box
    log = work / "slow-cli.log"
    slow = work / "slow-wireplan"
    slow.write_text(SLOW_CLI.format(log=log, seconds=60))
    slow.chmod(0o755)
    started = time.monotonic()
    out = run_script(post_processing, cura_app, data, wireplan_path=str(slow), model_path=str(stl), timeout_s=1)
    elapsed = time.monotonic() - started
    assert out[0].startswith(";WIREPLAN ERROR\n;WIREPLAN ERROR: wireplan plan did not finish within 1 s")
    assert out[0].endswith(data[0] + ";POSTPROCESSED\n") and out[1:] == data[1:]
    # The stand-in was asked to plan the model, once, and was stopped at the limit, not
    # waited for.
    (call,) = log.read_text().splitlines()
    assert call.startswith("plan {} --quiet".format(stl)), call
    assert 1.0 <= elapsed < 30.0, elapsed


def test_a_stuck_plan_is_an_error_unless_allowed(post_processing, cura_app, box, wireplan, work):
    """The cube with a blind hole, upright, stays stuck (README): replace mode keeps Cura's
    G-code unless 'allow_incomplete' is on."""
    hole = work / "cube-hole.obj"
    assert run([wireplan, "example", "cube-hole", "-o", str(hole)]).returncode == 0
    _, data = box
    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(hole), up_axis="+z")
    plan, _ = cli_plan(wireplan, work, "cube-hole", hole, "--up", "+z")
    assert plan["status"] == "stuck"
    assert ";WIREPLAN ERROR: the plan is stuck: {} of {} edges can be printed".format(
        plan["stats"]["printed"], plan["stats"]["edges"]) in out[0]
    assert out[1:] == data[1:]

    out = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(hole), up_axis="+z",
                     allow_incomplete=True)
    text = "".join(out)
    assert ";WIREPLAN ERROR" not in text and ";WIREPLAN: WARNING: incomplete plan" in text
    assert len(extruding_moves("".join(out[2:-1]))) == len(plan["steps"]) < len(plan["edges"])


def test_slicing_again_reads_the_kept_collision_graph(post_processing, cura_app, box, wireplan, work):
    """Issue 17: the second slice of the same model reads the graph the first kept (the CLI
    touches the file it reads and writes no other), and the G-code is the same; with the
    setting off, nothing is kept."""
    stl, data = box
    folder = work / "graphs-kept"
    first = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl), graph_folder=str(folder))
    assert ";WIREPLAN ERROR" not in "".join(first)
    (kept,) = list(folder.glob("*.wpgraph"))
    before = kept.read_bytes()
    past = kept.stat().st_mtime_ns - 10**9
    os.utime(kept, ns=(past, past))
    second = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl), graph_folder=str(folder))
    assert second == first
    assert list(folder.glob("*.wpgraph")) == [kept]
    assert kept.stat().st_mtime_ns > past, "the second slice did not read the kept graph"
    assert kept.read_bytes() == before
    off = work / "graphs-off"
    third = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl), graph_folder=str(off), keep_graphs=False)
    assert third == first and not off.exists()


def test_a_wireplan_without_the_graph_cache_plans_without_it(post_processing, cura_app, box, wireplan, work):
    """An older wireplan refuses --graph-cache (as clap does: exit 2, naming it): the script
    plans again without the flag, and the G-code is the same."""
    stl, data = box
    old = work / "old-wireplan"
    log = work / "old-wireplan.log"
    old.write_text(OLD_CLI.format(python=sys.executable, real=str(wireplan), log=str(log)))
    old.chmod(0o755)
    ours = run_script(post_processing, cura_app, data, wireplan_path=wireplan, model_path=str(stl), keep_graphs=False)
    out = run_script(post_processing, cura_app, data, wireplan_path=str(old), model_path=str(stl), graph_folder=str(work / "graphs-old"))
    assert ";WIREPLAN ERROR" not in "".join(out)
    assert out == ours
    calls = log.read_text().splitlines()
    assert len(calls) == 2 and "--graph-cache" in calls[0] and "--graph-cache" not in calls[1], calls


OLD_CLI = """#!{python}
import subprocess, sys
with open({log!r}, "a") as f:
    f.write(" ".join(sys.argv[1:]) + "\\n")
if "--graph-cache" in sys.argv:
    sys.stderr.write("error: unexpected argument '--graph-cache' found\\n")
    sys.exit(2)
sys.exit(subprocess.run([{real!r}] + sys.argv[1:]).returncode)
"""
