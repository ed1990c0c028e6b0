"""Object ▸ Plan wireframe print, run headless on generated quad meshes with the real
wireplan CLI (and, where the installed CLI lacks a feature, a stub that wraps it)."""

import json
import math
import os
import stat
import subprocess
import sys
import tempfile

import bpy
import numpy as np
import pytest

import wpmesh
from conftest import MODULE, datablocks, reports


def plan(**kw):
    return bpy.ops.object.plan_wireframe_print(**kw)


def mod(name):
    return sys.modules[f"{MODULE}.{name}"]


def edge_attr(mesh, name):
    attr = mesh.attributes[name]
    assert attr.domain == "EDGE", name
    if attr.data_type == "FLOAT_COLOR":
        out = np.zeros(len(mesh.edges) * 4, dtype=np.float32)
        attr.data.foreach_get("color", out)
        return out.reshape(-1, 4)
    out = np.zeros(len(mesh.edges), dtype=bool if attr.data_type == "BOOLEAN" else np.int64)
    if attr.data_type == "BOOLEAN":
        attr.data.foreach_get("value", out)
    else:
        tmp = [0] * len(mesh.edges)
        attr.data.foreach_get("value", tmp)
        out = np.array(tmp)
    return out


def world_points(obj, evaluated=False):
    if evaluated:
        dg = bpy.context.evaluated_depsgraph_get()
        ev = obj.evaluated_get(dg)
        me = ev.to_mesh()
        pts = np.array([tuple(obj.matrix_world @ v.co) for v in me.vertices])
        ev.to_mesh_clear()
        return pts
    return np.array([tuple(obj.matrix_world @ v.co) for v in obj.data.vertices])


def same_point_sets(a, b, tol):
    """Every point of a has one of b within tol, and the other way round."""
    assert len(a) == len(b)
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return bool((d.min(axis=1) < tol).all() and (d.min(axis=0) < tol).all())


def visible_edges(obj, frame):
    sc = bpy.context.scene
    sc.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    n_edges, n_faces = len(me.edges), len(me.polygons)
    ev.to_mesh_clear()
    return n_edges, n_faces


def read_plan(out_dir, name):
    with open(os.path.join(out_dir, f"{name}.plan.json"), encoding="utf-8") as f:
        return json.load(f)


def selected_edges(obj):
    return sorted(e.index for e in obj.data.edges if e.select)


@pytest.fixture
def transformed_cube(scene):
    """A cut cube moved, turned about Z and stretched, with a Simple subdivision modifier
    (so the exported mesh has 4x the quads of the object's own mesh)."""
    obj = wpmesh.cube("cube", cuts=1)
    obj.location = (3.0, -1.0, 2.0)
    obj.rotation_euler = (0.0, 0.0, 0.5)
    obj.scale = (1.5, 1.0, 1.0)
    sub = obj.modifiers.new("subdiv", "SUBSURF")
    sub.subdivision_type = "SIMPLE"
    sub.levels = 1
    return obj


def test_menu_entry_and_operator_registered(addon):
    draw_funcs = bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    assert mod("panel").menu_func in draw_funcs
    rna = bpy.ops.object.plan_wireframe_print.get_rna_type()
    assert rna.name == "Plan wireframe print"
    props = {p.identifier for p in rna.properties}
    assert {"printer", "height", "up_axis", "remesh", "remesh_faces", "write_gcode", "write_3mf", "write_json", "output_dir", "compare_wireprint"} <= props
    assert hasattr(bpy.types, "VIEW3D_PT_wireplan")


def test_complete_plan_builds_the_ordered_wireframe(transformed_cube, tmp_path):
    src = transformed_cube
    src_edges_before = len(src.data.edges)
    out = tmp_path / "out"
    assert plan(height=40.0, up_axis="+z", write_json=True, output_dir=str(out)) == {"FINISHED"}
    s = read_plan(out, "cube")
    assert s["status"] == "complete"

    res = bpy.data.objects["cube.wireplan"]
    me = res.data
    # The plan's edges, one mesh edge each, in the plan's edge order.
    assert len(me.edges) == len(s["edges"]) == 192  # 96 quads after the modifier, not triangulated
    assert len(me.vertices) == len(s["vertices"])
    assert [sorted(e.vertices) for e in me.edges] == [sorted(e) for e in s["edges"]]
    assert len(me.polygons) == 0

    order = edge_attr(me, "print_order")
    assert sorted(order.tolist()) == list(range(len(s["edges"])))  # a permutation of 0..n-1
    for k, step in enumerate(s["steps"]):
        assert order[step["edge"]] == k
    strip = edge_attr(me, "strip")
    assert all(strip[st["edge"]] == st["strip"] for st in s["steps"])
    assert not edge_attr(me, "unprinted").any()
    colours = edge_attr(me, "order_color")
    first, last = colours[s["steps"][0]["edge"]], colours[s["steps"][-1]["edge"]]
    assert np.abs(first - last).max() > 0.3, "the ramp runs from the first edge to the last"
    assert not (np.abs(colours - np.array(mod("build").UNPRINTED_COLOUR)).max(axis=1) < 1e-6).any()
    assert selected_edges(res) == []

    # Back over the source: the wireframe's world points are the evaluated source's.
    size = max(src.dimensions)
    assert same_point_sets(world_points(res), world_points(src, evaluated=True), 1e-4 * size)
    assert len(src.data.edges) == src_edges_before, "the source is not changed"
    assert bpy.context.view_layer.objects.active == res and res.select_get() and not src.select_get()

    # A material coloured by the order and the reveal modifier.
    assert me.materials[0].node_tree.nodes.get("Attribute").attribute_name == "order_color"
    reveal = res.modifiers["wireplan reveal"]
    assert reveal.node_group.name == "wireplan reveal"
    inputs = {i.name: reveal[i.identifier] for i in reveal.node_group.interface.items_tree if getattr(i, "in_out", "") == "INPUT" and i.name != "Geometry"}
    assert inputs["Tubes"] is True or inputs["Tubes"] == 1  # the default: tubes as wide as the wire
    wire = s["printer"]["gcode"]["wire_diameter_mm"]
    assert math.isclose(inputs["Tube Radius"], wire / 2 / s["placement"]["scale"], rel_tol=1e-5)
    assert inputs["Material"] == me.materials[0]
    assert visible_edges(res, bpy.context.scene.frame_end)[1] > 0, "tubes have faces"

    # The report area: status and the figures from stats.
    st = s["stats"]
    kinds = [k for k, _ in reports()]
    text = reports()[0][1]
    assert kinds[0] == "INFO" and "ERROR" not in kinds
    assert f"complete: 192/192 edges printed in {st['strips']} strips" in text
    assert f"total rotation {st['total_rotation_deg']:.1f}" in text
    assert res["wireplan_status"] == "complete" and res["wireplan_strips"] == st["strips"]
    assert any(k == "INFO" and "cube.plan.json" in m for k, m in reports())


def expected_visible(order, frame, start, rate, show_unprinted=True):
    """What the reveal shows, computed as Geometry Nodes does (float32)."""
    limit = np.float32(np.float32(np.float32(frame) - np.float32(start)) + np.float32(1.0)) * np.float32(rate)
    printed = int(((order >= 0) & (order.astype(np.float32) < limit)).sum())
    return printed + (int((order < 0).sum()) if show_unprinted else 0)


def test_reveal_plays_the_print_with_the_timeline(transformed_cube):
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    res = bpy.data.objects["cube.wireplan"]
    order = edge_attr(res.data, "print_order")
    sc = bpy.context.scene
    rate = len(order) / (sc.frame_end - sc.frame_start + 1)
    counts = {}
    for frame in (1, 37, 100):
        counts[frame] = visible_edges(res, frame)[0]
        assert counts[frame] == expected_visible(order, frame, sc.frame_start, rate), frame
    assert counts[1] < counts[37] < counts[100] == len(order)

    # Tubes for rendering: faces appear, and still fewer early than late.
    m = res.modifiers["wireplan reveal"]
    mod("build").set_modifier_input(m, "Tubes", True)
    res.update_tag()
    early, late = visible_edges(res, 1)[1], visible_edges(res, 100)[1]
    assert 0 < early < late


def test_stuck_plan_selects_the_blocking_edges(scene, tmp_path):
    wpmesh.cube_with_blind_hole("hole")
    out = tmp_path / "out"
    assert plan(height=40.0, write_json=True, output_dir=str(out), tubes=False) == {"FINISHED"}
    s = read_plan(out, "hole")
    assert s["status"] == "stuck"
    cut = s["stats"]["blocking_cut"]
    assert cut, "a stuck plan names its blocking cut"

    res = bpy.data.objects["hole.wireplan"]
    me = res.data
    assert len(me.edges) == len(s["edges"])
    assert selected_edges(res) == sorted(set(cut) | set(s["stats"]["cyclic_core"]))
    unprinted = {u["edge"] for u in s["unprinted"]}
    flags = edge_attr(me, "unprinted")
    assert set(np.flatnonzero(flags).tolist()) == unprinted
    order = edge_attr(me, "print_order")
    assert all(order[e] == -1 for e in unprinted)
    assert sorted(o for o in order.tolist() if o >= 0) == list(range(len(s["steps"])))
    colours = edge_attr(me, "order_color")
    red = np.array(mod("build").UNPRINTED_COLOUR)
    assert all(np.allclose(colours[e], red) for e in unprinted)
    assert res["wireplan_blocking_edges"] == len(cut)

    kind, text = reports()[0]
    assert kind == "WARNING"
    assert f"stuck: {len(s['steps'])}/{len(s['edges'])} edges printed" in text
    assert f"{len(cut)} blocking edges selected in hole.wireplan" in text

    # Unprinted edges show from the first frame; hidden on request.
    sc = bpy.context.scene
    rate = len(s["steps"]) / (sc.frame_end - sc.frame_start + 1)
    assert visible_edges(res, 1)[0] == expected_visible(order, 1, 1, rate) > len(unprinted)
    mod("build").set_modifier_input(res.modifiers["wireplan reveal"], "Show Unprinted", False)
    res.update_tag()
    assert visible_edges(res, 1)[0] == expected_visible(order, 1, 1, rate, show_unprinted=False)


def test_printer_profile_is_passed_to_the_cli(scene, wireplan, tmp_path):
    import subprocess

    default = subprocess.run([wireplan, "printer", "--default"], capture_output=True, text=True, check=True).stdout
    profile = tmp_path / "vertical.toml"
    profile.write_text(default.replace("max_tilt_deg = 90.0", "max_tilt_deg = 0.0").replace("orientation_count = 305", "orientation_count = 1"))
    wpmesh.cube_with_blind_hole("hole")
    out = tmp_path / "out"
    assert plan(height=40.0, printer=str(profile), write_json=True, output_dir=str(out)) == {"FINISHED"}
    s = read_plan(out, "hole")
    assert s["printer"]["max_tilt_deg"] == 0.0 and s["printer"]["orientation_count"] == 1
    assert all(st["orientation"] == [0.0, 0.0, 1.0] for st in s["steps"])
    assert s["status"] != "complete"
    assert selected_edges(bpy.data.objects["hole.wireplan"]) == sorted(set(s["stats"]["blocking_cut"]) | set(s["stats"]["cyclic_core"]))


def test_up_axis_and_placement_are_inverted(scene, tmp_path):
    obj = wpmesh.dome("dome", n=4)
    obj.location = (-2.0, 5.0, 1.0)
    obj.rotation_euler = (0.2, -0.4, 1.0)
    out = tmp_path / "out"
    assert plan(height=25.0, up_axis="+y", write_json=True, output_dir=str(out)) == {"FINISHED"}
    s = read_plan(out, "dome")
    assert s["placement"]["up"] == "+y" and abs(s["placement"]["size_mm"][2] - 25.0) < 1e-6
    res = bpy.data.objects["dome.wireplan"]
    assert same_point_sets(world_points(res), world_points(obj), 1e-5)


def test_bad_executable_reports_and_builds_nothing(scene, prefs, tmp_path, monkeypatch):
    wpmesh.cube("cube")
    before = datablocks()
    prefs.executable = str(tmp_path / "no" / "wireplan")
    with pytest.raises(RuntimeError, match="wireplan executable not found"):
        plan(height=40.0)
    assert datablocks() == before
    assert reports()[-1][0] == "ERROR"

    not_runnable = tmp_path / "wireplan"
    not_runnable.write_text("not a program")
    not_runnable.chmod(0o644)
    prefs.executable = str(not_runnable)
    with pytest.raises(RuntimeError, match="wireplan executable"):
        plan(height=40.0)
    assert datablocks() == before

    prefs.executable = ""
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(RuntimeError, match="not found on PATH"):
        plan(height=40.0)
    assert datablocks() == before


def test_executable_found_on_path_when_preference_is_empty(scene, prefs, wireplan, monkeypatch, tmp_path):
    wpmesh.cube("cube", cuts=0)
    prefs.executable = ""
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "wireplan").symlink_to(wireplan)
    monkeypatch.setenv("PATH", str(tmp_path / "bin") + os.pathsep + os.environ.get("PATH", ""))
    assert plan(height=40.0) == {"FINISHED"}
    assert len(bpy.data.objects["cube.wireplan"].data.edges) == 12


def test_cli_failure_shows_its_stderr(scene, tmp_path):
    wpmesh.cube("cube")
    before = datablocks()
    with pytest.raises(RuntimeError, match=r"plan failed \(exit 2\): wireplan: error: cannot read printer profile"):
        plan(height=40.0, printer=str(tmp_path / "missing.toml"))
    assert datablocks() == before

    bad = tmp_path / "bad.toml"
    bad.write_text("max_tilt_deg = 'steep'\n")
    with pytest.raises(RuntimeError, match=r"exit 2.*printer profile"):
        plan(height=40.0, printer=str(bad))
    assert datablocks() == before


def test_failure_midway_removes_everything_made(scene, monkeypatch, tmp_path):
    wpmesh.cube("cube")
    before = datablocks()
    temp_root = tmp_path / "temp"
    temp_root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp_root))

    def boom(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(mod("build"), "reveal_modifier", boom)
    with pytest.raises(RuntimeError, match="RuntimeError: boom"):
        plan(height=40.0)
    assert datablocks() == before, "the half-built mesh, object and material are removed"
    assert list(temp_root.iterdir()) == [], "the temporary folder is removed"
    assert bpy.context.view_layer.objects.active.name == "cube"


def test_outputs_need_a_folder_when_the_blend_is_unsaved(scene):
    wpmesh.cube("cube")
    before = datablocks()
    with pytest.raises(RuntimeError, match="save the .blend file"):
        plan(height=40.0, write_json=True, output_dir="//")
    assert datablocks() == before


def test_gcode_and_3mf_with_the_installed_cli(scene, wireplan, tmp_path):
    """Passed through when `wireplan plan --help` lists the flags, else reported as missing;
    the plan is built either way."""
    caps = mod("cli").capabilities(wireplan)
    wpmesh.cube("cube")
    out = tmp_path / "out"
    assert plan(height=40.0, write_gcode=True, write_3mf=True, write_json=True, output_dir=str(out)) == {"FINISHED"}
    assert "cube.wireplan" in bpy.data.objects
    notes = [m for k, m in reports() if k == "WARNING"]
    gcode, threemf = out / "cube.gcode", out / "cube.3mf"
    if caps.gcode:
        assert gcode.stat().st_size > 0 and "G1" in gcode.read_text()
        # What the machine would run, replayed independently: no move may collide.
        sim = subprocess.run([wireplan, "simulate", str(gcode), "--plan", str(out / "cube.plan.json")], capture_output=True, text=True)
        assert sim.returncode == 0 and "No move collides" in sim.stdout, sim.stdout + sim.stderr
    else:
        assert not gcode.exists()
        assert any("G-code not written: this wireplan has no --gcode" in n for n in notes)
    if caps.threemf:
        assert threemf.read_bytes()[:2] == b"PK"
    else:
        assert not threemf.exists()
        assert any("annotated 3MF not written: this wireplan has no --3mf" in n for n in notes)


TEE = r'''#!{python}
"""The installed wireplan, unchanged, with what `compare` prints kept in a file."""
import os, subprocess, sys
REAL, KEEP = {real!r}, {keep!r}
args = sys.argv[1:]
if args[:1] == ["compare"] and "--help" not in args:
    proc = subprocess.run([REAL] + args, capture_output=True)
    with open(KEEP, "wb") as f:
        f.write(proc.stdout)
    sys.stdout.buffer.write(proc.stdout)
    sys.stderr.buffer.write(proc.stderr)
    sys.exit(proc.returncode)
os.execv(REAL, [REAL] + args)
'''


def test_wireprint_comparison_with_the_installed_cli(scene, prefs, wireplan, tmp_path):
    """The CLI built here has `compare --json`: the add-on builds `cube.wireprint` from its
    `wireprint_wireframe`, edge for edge, beside the cube (offset 1.2 × its width along X),
    with the print order the CLI gave."""
    assert mod("cli").capabilities(wireplan).compare, "the wireplan built here has `compare --json`"
    keep = tmp_path / "compare.json"
    tee = tmp_path / "wireplan-tee"
    tee.write_text(TEE.format(python=sys.executable, real=wireplan, keep=str(keep)))
    tee.chmod(tee.stat().st_mode | stat.S_IXUSR)
    prefs.executable = str(tee)
    prefs.graph_folder = str(tmp_path / "graphs")
    wpmesh.cube("cube")
    assert plan(height=40.0, compare_wireprint=True) == {"FINISHED"}
    assert "cube.wireplan" in bpy.data.objects
    assert not [m for k, m in reports() if k == "WARNING"], reports()
    # The comparison read the plan's graph and kept the WirePrint-style wireframe's.
    assert mod("cli").capabilities(wireplan).compare_graph_cache
    assert len(list((tmp_path / "graphs").glob("*.wpgraph"))) == 2
    assert "cube.wireprint" in bpy.data.objects, reports()
    wp = bpy.data.objects["cube.wireprint"]
    assert wp["wireplan_role"] == "wireprint" and "wireplan reveal" in wp.modifiers

    wf = json.loads(keep.read_text())["wireprint_wireframe"]
    assert len(wf["edges"]) > 0
    assert len(wp.data.edges) == len(wf["edges"]) and len(wp.data.vertices) == len(wf["vertices"])
    assert [tuple(e.vertices) for e in wp.data.edges] == [tuple(e) for e in wf["edges"]]
    order = np.full(len(wf["edges"]), -1)
    for k, st in enumerate(wf["steps"]):
        order[st["edge"]] = k
    assert (edge_attr(wp.data, "print_order") == order).all()
    assert wp["wireplan_printed"] == len(wf["steps"]) and wp["wireplan_edges"] == len(wf["edges"])
    # The comparison's figures, for both, in the report and on both objects (the sidebar).
    cmp = json.loads(keep.read_text())
    for method, label in (("wireplan", "wireplan"), ("wireprint-style", "WirePrint-style")):
        row = next(r for r in cmp["rows"] if r["method"] == method)
        line = (f"WirePrint comparison: {label}: {row['printed']}/{row['edges']} edges printed ({row['edges'] - row['printed']} unprinted), "
                f"{row['strips']} strips, wire {row['depiction']['wire_length_mm']:.0f} mm, {row['time_s'] / 60:.1f} min")
        assert ("INFO", line) in reports(), reports()
        for obj in (bpy.data.objects["cube.wireplan"], wp):
            f = obj["wireplan_comparison"][method]
            assert f["printed"] == row["printed"] and f["strips"] == row["strips"] and math.isclose(f["time_s"], row["time_s"])
    rows = mod("panel").comparison_rows(wp["wireplan_comparison"])
    wpr = next(r for r in cmp["rows"] if r["method"] == "wireprint-style")
    assert ("WirePrint-style", True) in rows
    assert (f"Printed: {wpr['printed']} / {wpr['edges']} edges ({wpr['edges'] - wpr['printed']} unprinted)", False) in rows
    assert (f"Time: {wpr['time_s'] / 60:.1f} min", False) in rows

    # Slice points and zigzags lie on the surface of the cube (side 2 at the origin), which
    # the wireframe stands beside.
    pts = world_points(wp) - np.array([2.0 * 1.2, 0.0, 0.0])
    assert np.allclose(np.abs(pts).max(axis=1), 1.0, atol=1e-4), np.abs(pts).max(axis=1)


STUB = r'''#!{python}
"""A wireplan that advertises --gcode, --3mf and compare, planning with the real CLI."""
import json, os, subprocess, sys
REAL, LOG = {real!r}, {log!r}
args = sys.argv[1:]
with open(LOG, "a") as f:
    f.write(json.dumps(args) + "\n")
if args[:2] == ["plan", "--help"]:
    help = subprocess.run([REAL, "plan", "--help"], capture_output=True, text=True).stdout
    print(help + "      --gcode <FILE>\n          Also write the G-code here\n      --3mf <FILE>\n          Write the annotated 3MF here")
    sys.exit(0)
if args[:2] == ["compare", "--help"]:
    print("Usage: wireplan compare [OPTIONS] [FILE]\n      --json  Print JSON instead of a table")
    sys.exit(0)
if args and args[0] == "plan":
    rest, extra, i = [], {{}}, 0
    while i < len(args):
        if args[i] in ("--gcode", "--3mf"):
            extra[args[i]] = args[i + 1]
            i += 2
        else:
            rest.append(args[i])
            i += 1
    rc = subprocess.run([REAL] + rest).returncode
    for flag, path in extra.items():
        with open(path, "w") as f:
            f.write("stub " + flag + "\n")
    sys.exit(rc)
if args and args[0] == "compare":
    mode = os.environ.get("WIREPLAN_STUB_COMPARE", "schedule")
    if mode == "fail":
        print("wireplan: error: compare exploded", file=sys.stderr)
        sys.exit(2)
    if mode == "none":
        print(json.dumps({{"rows": [{{"method": "wireplan"}}, {{"method": "wireprint-style"}}]}}))
        sys.exit(0)
    # Stands in for a WirePrint-style wireframe: the plan of the same file.
    rest = [a for a in args[1:] if a != "--json"]
    tmp = LOG + ".compare.json"
    subprocess.run([REAL, "plan", *rest, "-o", tmp, "-q"])
    with open(tmp) as f:
        s = json.load(f)
    if mode == "bad":
        s["edges"].append([0, 10 ** 6])
    print(json.dumps({{"rows": [{{"method": "wireplan"}}, {{"method": "wireprint-style", "schedule": s}}]}}))
    sys.exit(0)
os.execv(REAL, [REAL] + args)
'''


@pytest.fixture
def stub(prefs, wireplan, tmp_path):
    log = tmp_path / "stub.log"
    path = tmp_path / "wireplan-stub"
    path.write_text(STUB.format(python=sys.executable, real=wireplan, log=str(log)))
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    prefs.executable = str(path)
    return log


def calls(log, sub):
    return [json.loads(l) for l in log.read_text().splitlines() if json.loads(l)[:1] == [sub] and "--help" not in json.loads(l)]


def test_outputs_and_comparison_are_passed_through(scene, stub, tmp_path):
    obj = wpmesh.cube("cube")
    obj.location = (1.0, 2.0, 0.5)
    out = tmp_path / "out"
    assert plan(height=40.0, write_gcode=True, write_3mf=True, write_json=True, output_dir=str(out), compare_wireprint=True) == {"FINISHED"}
    (args,) = calls(stub, "plan")
    assert args[args.index("--up") + 1] == "+z" and float(args[args.index("--height") + 1]) == 40.0
    assert args[args.index("--gcode") + 1].endswith("cube.gcode") and args[args.index("--3mf") + 1].endswith("cube.3mf")
    assert (out / "cube.gcode").read_text() == "stub --gcode\n"
    assert (out / "cube.3mf").read_text() == "stub --3mf\n"
    assert read_plan(out, "cube")["status"] == "complete"
    (cmp_args,) = calls(stub, "compare")
    assert "--json" in cmp_args and cmp_args[1].endswith("cube.obj")
    # This stub's `compare --help` names no --graph-cache: none is passed to it.
    assert "--graph-cache" in args and "--graph-cache" not in cmp_args
    assert not [m for k, m in reports() if k == "WARNING"], reports()

    res, wp = bpy.data.objects["cube.wireplan"], bpy.data.objects["cube.wireprint"]
    assert wp["wireplan_role"] == "wireprint" and len(wp.data.edges) == len(res.data.edges)
    width = 2.0
    shifted = world_points(res) + np.array([width * 1.2, 0.0, 0.0])
    assert same_point_sets(world_points(wp), shifted, 1e-5)
    assert "wireplan reveal" in wp.modifiers


@pytest.mark.parametrize("mode, note", [
    ("none", "carries no WirePrint-style wireframe"),
    ("fail", "WirePrint comparison failed: wireplan-stub compare failed (exit 2): wireplan: error: compare exploded"),
    ("bad", "WirePrint comparison failed: the WirePrint-style wireframe has an edge with a bad vertex index"),
])
def test_comparison_problems_are_reported_and_the_plan_stands(scene, stub, monkeypatch, mode, note):
    monkeypatch.setenv("WIREPLAN_STUB_COMPARE", mode)
    wpmesh.cube("cube")
    assert plan(height=40.0, compare_wireprint=True) == {"FINISHED"}
    assert "cube.wireplan" in bpy.data.objects and "cube.wireprint" not in bpy.data.objects
    assert not [m for m in bpy.data.meshes if m.name.startswith("cube.wireprint")]
    assert any(k == "WARNING" and note in m for k, m in reports()), reports()


def test_remesh_to_quads_first(scene, tmp_path):
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=12, v_segments=8, radius=1.0)
    src = wpmesh.link("ball", bm)
    verts_before = len(src.data.vertices)
    out = tmp_path / "out"
    assert plan(height=30.0, remesh=True, remesh_faces=80, write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    s = read_plan(out, "ball")
    assert s["faces"] and all(len(f) == 4 for f in s["faces"]), "QuadriFlow gave quads"
    assert len(s["faces"]) != len(src.data.polygons)
    res = bpy.data.objects["ball.wireplan"]
    assert len(res.data.edges) == len(s["edges"])
    assert len(src.data.vertices) == verts_before, "the source is not remeshed"
    assert not [o for o in bpy.data.objects if "remesh" in o.name]
    assert sorted(m.name for m in bpy.data.meshes) == ["ball", "ball.wireplan"]
    # Back over the source: every wireframe point lies on the unit sphere around it.
    r = np.linalg.norm(world_points(res) - np.array(src.location), axis=1)
    assert np.allclose(r, 1.0, atol=0.1)


def test_planning_again_replaces_the_result_and_keeps_its_material(scene):
    src = wpmesh.cube("cube", cuts=0)
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    first = bpy.data.objects["cube.wireplan"]
    mat = first.data.materials[0]
    mat_name = mat.name
    assert first.modifiers["wireplan reveal"]

    # Again from the result itself (the active object after a run), with the source hidden.
    assert bpy.context.view_layer.objects.active.name == "cube.wireplan"
    assert plan(height=30.0, tubes=False, hide_source=True) == {"FINISHED"}, reports()
    results = [o for o in bpy.data.objects if o.name.startswith("cube.wireplan")]
    assert [o.name for o in results] == ["cube.wireplan"], [o.name for o in bpy.data.objects]
    res = results[0]
    assert sorted(m.name for m in bpy.data.meshes) == ["cube", "cube.wireplan"]
    assert [m.name for m in bpy.data.materials if "wireplan_band" not in m] == [mat_name]
    assert res.data.materials[0] == bpy.data.materials[mat_name]
    reveal = res.modifiers["wireplan reveal"]
    assert reveal[[i.identifier for i in reveal.node_group.interface.items_tree if getattr(i, "name", "") == "Material"][0]] == res.data.materials[0]
    # The new plan, not the old one: 30 mm tall now, over the same source.
    assert res["wireplan_source"] == "cube" and len(res.data.edges) == 12
    assert src.hide_get() and not src.visible_get()
    assert bpy.context.view_layer.objects.active == res

    # A third time from the hidden source's result: still one result, the source still hidden.
    assert plan(height=40.0, tubes=False, hide_source=True) == {"FINISHED"}, reports()
    assert [o.name for o in bpy.data.objects if o.name.startswith("cube.wireplan")] == ["cube.wireplan"]
    assert [m.name for m in bpy.data.materials if "wireplan_band" not in m] == [mat_name]
    assert len(bpy.data.materials) == 1 + mod("build").BANDS, "the bands are shared, made once"


def test_an_unrelated_object_of_the_result_name_is_kept(scene):
    wpmesh.cube("cube", cuts=0)
    other = wpmesh.cube("cube.wireplan", cuts=0)  # the user's own object, not a result
    bpy.context.view_layer.objects.active = bpy.data.objects["cube"]
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    assert bpy.data.objects["cube.wireplan"] == other and "wireplan_status" not in other
    assert "wireplan_status" in bpy.data.objects["cube.wireplan.001"]


def test_order_colour_is_the_active_colour_attribute(transformed_cube):
    assert plan(height=40.0) == {"FINISHED"}
    res = bpy.data.objects["cube.wireplan"]
    me = res.data
    ca = me.color_attributes
    name = mod("build").VERTEX_COLOUR
    assert ca.active_color_name == name
    assert ca[ca.render_color_index].name == name
    attr = ca[name]
    assert attr.domain == "POINT" and attr.data_type == "FLOAT_COLOR"
    colours = np.zeros(len(me.vertices) * 4, dtype=np.float32)
    attr.data.foreach_get("color", colours)
    colours = colours.reshape(-1, 4)
    # Each vertex has the colour of the first printed edge at it.
    order = edge_attr(me, "print_order")
    edge_colours = edge_attr(me, "order_color")
    for v in range(len(me.vertices)):
        at = [e.index for e in me.edges if v in e.vertices]
        first = min(at, key=lambda i: order[i])
        assert np.allclose(colours[v], edge_colours[first], atol=1e-6), v
    assert np.abs(colours.max(axis=0) - colours.min(axis=0))[:3].max() > 0.3, "a ramp, not one colour"


def test_solid_view_colours_the_tubes_by_band(transformed_cube):
    """Solid view colours faces by their material's display colour: the tubes of the
    first printed edges get the first band's material, the last ones the last band's."""
    b = mod("build")
    assert plan(height=40.0, tubes=True) == {"FINISHED"}
    res = bpy.data.objects["cube.wireplan"]
    bpy.context.scene.frame_set(bpy.context.scene.frame_end)
    ev = res.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = ev.data
    idx = [0] * len(me.polygons)
    me.polygons.foreach_get("material_index", idx)
    used = [me.materials[i] for i in sorted(set(idx))]
    bands = sorted(m["wireplan_band"] for m in used if m is not None and "wireplan_band" in m)
    assert len(bands) >= b.BANDS - 2 and bands[0] <= 1 and bands[-1] == b.BANDS - 1, bands
    for m in used:
        if "wireplan_band" in m:
            k = m["wireplan_band"]
            assert np.allclose(m.diffuse_color, b.ramp_colour((k + 0.5) / b.BANDS), atol=1e-6)
            assert b.is_order_material(m), "renders still take the smooth ramp"
    first = b.ramp_colour(0.5 / b.BANDS)
    last = b.ramp_colour(1 - 0.5 / b.BANDS)
    assert np.abs(np.array(first) - np.array(last)).max() > 0.3
    # Band of each edge, from the plan's order.
    order = edge_attr(res.data, "print_order")
    band = edge_attr(res.data, "order_band")
    n = int((order >= 0).sum())
    assert all(band[e] == min(b.BANDS - 1, order[e] * b.BANDS // n) for e in range(len(order)))


def test_orientation_base_and_field_reach_the_cli(scene, stub, tmp_path):
    wpmesh.cube("cube")
    out = tmp_path / "out"
    assert plan(height=40.0, auto_orient=True, cut_base=2.0, flatten_base=0.5, field="geodesic", write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    (args,) = calls(stub, "plan")
    assert args[args.index("--orient") + 1] == "auto"
    assert args[args.index("--field") + 1] == "geodesic"
    assert float(args[args.index("--cut-base") + 1]) == 2.0
    assert float(args[args.index("--flatten-base") + 1]) == 0.5
    # The real CLI ran with them: its plan records the base preparation.
    s = read_plan(out, "cube")
    prep = json.dumps(s.get("prep"))
    assert "cut" in prep and "flatten" in prep, s.get("prep")

    # The defaults pass none of them (the CLI's own defaults hold).
    stub.write_text("")
    assert plan(height=40.0) == {"FINISHED"}
    (args,) = calls(stub, "plan")
    assert not {"--orient", "--field", "--cut-base", "--flatten-base"} & set(args)


def test_strips_rule_reaches_the_cli(scene, stub, tmp_path):
    wpmesh.cube("cube")
    out = tmp_path / "out"
    assert plan(height=40.0, strips="paper", write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    (args,) = calls(stub, "plan")
    assert args[args.index("--strips") + 1] == "paper"
    # The real CLI planned with the paper's strips: its plan names no other rule.
    assert "strip_rule" not in read_plan(out, "cube")["stats"]

    # The default (long strips) passes nothing, and the CLI records its rule.
    stub.write_text("")
    assert plan(height=40.0, write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    (args,) = calls(stub, "plan")
    assert "--strips" not in args
    assert read_plan(out, "cube")["stats"]["strip_rule"].startswith(("long", "paper (")), read_plan(out, "cube")["stats"]


def test_poll_message_for_objects_that_are_not_meshes(scene):
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.view_layer.objects.active = cam
    assert not bpy.ops.object.plan_wireframe_print.poll()
    with pytest.raises(RuntimeError, match=r"Camera is a camera object; wireplan plans mesh objects \(Object ▸ Convert ▸ Mesh first\)"):
        plan(height=40.0)


def test_loose_parts_off_the_platform_are_explained(scene, tmp_path):
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=2.0)
    top = bmesh.ops.create_cube(bm, size=0.5)  # a loose part floating above the cube
    bmesh.ops.translate(bm, verts=top["verts"], vec=(0.0, 0.0, 2.0))
    wpmesh.link("two", bm)
    out = tmp_path / "out"
    assert plan(height=40.0, tubes=False, write_json=True, output_dir=str(out)) == {"FINISHED"}
    s = read_plan(out, "two")
    off = [u for u in s["unprinted"] if u["reason"] == mod("cli").OFF_PLATFORM]
    assert len(off) == 12, s["unprinted"]
    assert mod("cli").off_platform_parts(s) == 1
    msgs = [m for k, m in reports() if k == "WARNING"]
    assert "1 loose part does not touch the platform and cannot be printed: Mesh ▸ Separate ▸ By Loose Parts to plan it on its own, or enable Automatic orientation" in msgs
    assert not any(mod("cli").OFF_PLATFORM in m for m in msgs), "said once, in Blender terms"


def test_a_flat_mesh_is_told_to_keep_its_size(scene):
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=3, y_segments=3, size=1.0)
    wpmesh.link("grid", bm)
    before = datablocks()
    with pytest.raises(RuntimeError, match=r"grid is flat along \+Z: .*set Target height to 0 to keep its size"):
        plan(height=40.0)
    assert datablocks() == before
    assert plan(height=0.0, tubes=False) == {"FINISHED"}, reports()
    assert "grid.wireplan" in bpy.data.objects


def flipped_face_cube(name):
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=2.0)
    bm.faces.ensure_lookup_table()
    bm.faces[0].normal_flip()
    return wpmesh.link(name, bm)


def test_non_manifold_input_is_a_warning(scene):
    flipped_face_cube("flip")
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    msgs = [m for k, m in reports() if k == "WARNING"]
    assert any("flip has 4 non-manifold edges" in m and "Select ▸ Select All by Trait ▸ Non Manifold" in m for m in msgs), reports()

    wpmesh.cube("cube")
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    assert not any("non-manifold" in m for _, m in reports())


def test_quadriflow_gives_its_own_reason(scene):
    flipped_face_cube("flip")
    before = datablocks()
    with pytest.raises(RuntimeError, match=r"QuadriFlow remesh failed: The mesh needs to be manifold and have face normals that point in a consistent direction"):
        plan(height=40.0, remesh=True, remesh_faces=50)
    assert datablocks() == before


FAILING = r'''#!{python}
"""A wireplan whose plan fails naming its input file and an edge index."""
import os, sys
REAL = {real!r}
args = sys.argv[1:]
if args[:1] == ["plan"] and "--help" not in args:
    print(f"wireplan: error: {{args[1]}}: edge 12 (vertices 3, 4) is degenerate", file=sys.stderr)
    sys.exit(2)
os.execv(REAL, [REAL] + args)
'''


def test_messages_name_the_object_not_temp_files_or_indices(scene, prefs, wireplan, tmp_path):
    failing = tmp_path / "wireplan-failing"
    failing.write_text(FAILING.format(python=sys.executable, real=wireplan))
    failing.chmod(failing.stat().st_mode | stat.S_IXUSR)
    prefs.executable = str(failing)
    wpmesh.cube("My cube")
    with pytest.raises(RuntimeError) as e:
        plan(height=40.0)
    (kind, text), = reports()
    assert kind == "ERROR"
    assert text == "wireplan-failing plan failed (exit 2): wireplan: error: My cube: an edge (vertices) is degenerate", text
    assert tempfile.gettempdir() not in str(e.value)


def test_gcode_header_names_the_object(scene, wireplan, tmp_path):
    if not mod("cli").capabilities(wireplan).gcode:
        pytest.skip("this wireplan writes no G-code")
    wpmesh.cube("My cube")
    out = tmp_path / "out"
    assert plan(height=40.0, tubes=False, write_gcode=True, write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    head = (out / "My_cube.gcode").read_text().splitlines()[:5]
    assert "; source: My cube.obj" in head, head  # the exported file, named after the object
    assert read_plan(out, "My_cube")["source"] == "My cube.obj"
    assert not any(tempfile.gettempdir() in m for _, m in reports() if "wrote" not in m)


def test_incomplete_plan_gives_reasons_without_indices(scene):
    wpmesh.cube_with_blind_hole("hole")
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    kind, text = next((k, m) for k, m in reports() if "stuck" in m)
    assert kind == "WARNING" and "Tab into Edit Mode" in text
    assert "edges: " in text or "edge: " in text, text
    import re

    assert not re.search(r"\b(edges?|vertex|vertices) \d", text), text


def test_suzanne_remeshed_has_two_eyes_off_the_platform(scene):
    """The issue's story: after QuadriFlow, Suzanne's eyes are loose parts inside the head
    that touch no platform; the report counts them and says what to do in Blender."""
    bpy.ops.mesh.primitive_monkey_add()
    assert plan(height=40.0, remesh=True, remesh_faces=300, tubes=False) == {"FINISHED"}, reports()
    res = bpy.data.objects["Suzanne.wireplan"]
    assert any(m.startswith("2 loose parts do not touch the platform") and "Mesh ▸ Separate ▸ By Loose Parts" in m for _, m in reports()), reports()
    flags = edge_attr(res.data, "unprinted")
    assert flags.any()


def test_a_result_whose_source_is_gone(scene):
    wpmesh.cube("cube", cuts=0)
    assert plan(height=40.0, tubes=False) == {"FINISHED"}
    bpy.data.objects.remove(bpy.data.objects["cube"])
    bpy.context.view_layer.objects.active = bpy.data.objects["cube.wireplan"]
    with pytest.raises(RuntimeError, match="cube.wireplan is a wireplan result and its source cube is gone"):
        plan(height=40.0)
    assert [o.name for o in bpy.data.objects] == ["cube.wireplan"]


def test_the_clis_input_warnings_are_reported_without_indices(scene, tmp_path):
    import bmesh
    import re

    bm = bmesh.new()  # two quads side by side, their shared edge doubled (not merged)
    for x0 in (0.0, 1.0):
        vs = [bm.verts.new((x0 + dx, 0.0, z)) for dx, z in ((0, 0), (1, 0), (1, 1), (0, 1))]
        bm.faces.new(vs)
    wpmesh.link("pair", bm)
    out = tmp_path / "out"
    assert plan(height=0.0, up_axis="+z", tubes=False, write_json=True, output_dir=str(out)) == {"FINISHED"}, reports()
    s = read_plan(out, "pair")
    welded = [w for w in s["warnings"] if w["kind"] == "welded-vertices"]
    assert welded, s["warnings"]
    msgs = [m for k, m in reports() if k == "WARNING" and m.startswith("wireplan: ") and "edges printed" not in m]
    assert len(msgs) == len([w for w in s["warnings"] if not w["kind"].startswith("prep-")])
    assert any(re.sub(r"\b(vertex|vertices|edges?) \d+", "", welded[0]["message"])[:20] in m for m in msgs), (msgs, welded)
    assert not any(re.search(r"\b(edges?|vertex|vertices) \d", m) for m in msgs), msgs
    assert "wireplan: 2 duplicate vertices welded by position (in Edit Mode, Mesh ▸ Clean Up ▸ Merge by Distance merges them in the object)" in msgs, msgs


def test_planning_again_reads_the_kept_collision_graph(scene, prefs, stub, tmp_path):
    """Issue 17: a re-plan with another strip rule reads the graph the first plan kept
    (the CLI touches the file it reads and writes no other), and the preference turns
    the cache off."""
    wpmesh.cube("cube", cuts=1)
    folder = tmp_path / "graphs"
    prefs.graph_folder = str(folder)
    try:
        assert plan(height=40.0) == {"FINISHED"}, reports()
        (args,) = calls(stub, "plan")
        assert args[args.index("--graph-cache") + 1] == str(folder)
        (kept,) = list(folder.glob("*.wpgraph"))
        before = kept.read_bytes()
        past = kept.stat().st_mtime_ns - 10**9
        os.utime(kept, ns=(past, past))
        stub.write_text("")
        assert plan(height=40.0, strips="paper") == {"FINISHED"}, reports()
        assert list(folder.glob("*.wpgraph")) == [kept]
        assert kept.stat().st_mtime_ns > past, "the second plan did not read the kept graph"
        assert kept.read_bytes() == before
        # Another height is another graph.
        assert plan(height=30.0) == {"FINISHED"}, reports()
        assert len(list(folder.glob("*.wpgraph"))) == 2

        prefs.keep_graphs = False
        stub.write_text("")
        assert plan(height=40.0) == {"FINISHED"}, reports()
        (args,) = calls(stub, "plan")
        assert "--graph-cache" not in args
    finally:
        prefs.keep_graphs = True


def test_graphs_are_kept_in_a_folder_of_the_users_own_by_default(scene, prefs, tmp_path):
    prefs.graph_folder = ""
    folder = mod("operators").graph_cache_dir(bpy.context)
    # Enabled as a legacy add-on here: the system's temporary folder; as an extension,
    # the extension's user folder.
    assert folder in (os.path.join(tempfile.gettempdir(), "wireplan-graphs"),) or "extensions" in folder, folder
    prefs.graph_folder = str(tmp_path / "mine")
    assert mod("operators").graph_cache_dir(bpy.context) == str(tmp_path / "mine")
    prefs.keep_graphs = False
    assert mod("operators").graph_cache_dir(bpy.context) is None
