"""The add-on installs both ways: as a Blender 4.2+ extension (manifest validated and the
zip built by Blender's own blender_ext.py, then installed from the file) and as a legacy
add-on (bl_info, plain register()). Each install runs in a fresh Blender process with
its own user folder."""

import json
import subprocess
import sys
import zipfile

from conftest import ADDON_ROOT, PACKAGE_DIR, blender_ext, run_bpy


def test_manifest_validates_with_blender_ext():
    proc = subprocess.run([sys.executable, blender_ext(), "validate", str(PACKAGE_DIR)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout


def build_zip(tmp_path):
    out = tmp_path / "dist"
    out.mkdir()
    proc = subprocess.run(
        [sys.executable, blender_ext(), "build", "--source-dir", str(PACKAGE_DIR), "--output-dir", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = out.glob("wireplan-*.zip")
    return zip_path


def test_extension_zip_holds_only_the_addon(tmp_path):
    names = set(zipfile.ZipFile(build_zip(tmp_path)).namelist())
    assert names == {"blender_manifest.toml", "__init__.py", "cli.py", "build.py", "operators.py", "panel.py"}


CUBE = """
import bmesh
bm = bmesh.new()
bmesh.ops.create_cube(bm, size=2.0)
bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=1, use_grid_fill=True)
me = bpy.data.meshes.new("cube"); bm.to_mesh(me); bm.free()
ob = bpy.data.objects.new("cube", me); bpy.context.scene.collection.objects.link(ob)
bpy.context.view_layer.objects.active = ob
"""


def test_installs_as_an_extension_and_runs(tmp_path, wireplan):
    zip_path = build_zip(tmp_path)
    script = f"""
import json, bpy
r = bpy.ops.extensions.package_install_files(filepath={str(zip_path)!r}, repo="user_default", enable_on_install=True)
name = "bl_ext.user_default.wireplan"
enabled = name in bpy.context.preferences.addons
import sys
mod = sys.modules[name]
bpy.context.preferences.addons[name].preferences.executable = {wireplan!r}
menu = mod.panel.menu_func in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
{CUBE}
ran = bpy.ops.object.plan_wireframe_print(height=40.0)
res = bpy.data.objects["cube.wireplan"]
order = [0] * len(res.data.edges)
res.data.attributes["print_order"].data.foreach_get("value", order)
installed = bpy.utils.user_resource("EXTENSIONS", path="user_default/wireplan")
import os
print("RESULT:" + json.dumps({{"install": sorted(r), "enabled": enabled, "menu": menu, "ran": sorted(ran),
    "edges": len(res.data.edges), "order": sorted(order), "files": sorted(os.listdir(installed))}}))
"""
    got = run_bpy(script, tmp_path)
    assert got["install"] == ["FINISHED"] and got["enabled"] and got["menu"]
    assert got["ran"] == ["FINISHED"]
    assert got["edges"] == 48 and got["order"] == list(range(48))
    assert {"blender_manifest.toml", "__init__.py", "operators.py"} <= set(got["files"])


def test_loads_as_a_legacy_addon_with_plain_register(tmp_path, wireplan):
    import os

    script = f"""
import json, sys, bpy
sys.path.insert(0, {str(ADDON_ROOT)!r})
import wireplan_blender as addon
info = addon.bl_info
addon.register()
registered = hasattr(bpy.types, "OBJECT_OT_plan_wireframe_print")
menu = addon.panel.menu_func in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
{CUBE}
# Not enabled through the preferences, so no preferences: wireplan is found on PATH.
ran = bpy.ops.object.plan_wireframe_print(height=40.0)
edges = len(bpy.data.objects["cube.wireplan"].data.edges)
addon.unregister()
gone = not hasattr(bpy.types, "OBJECT_OT_plan_wireframe_print")
menu_gone = addon.panel.menu_func not in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
print("RESULT:" + json.dumps({{"blender": list(info["blender"]), "category": info["category"], "registered": registered,
    "menu": menu, "ran": sorted(ran), "edges": edges, "gone": gone, "menu_gone": menu_gone}}))
"""
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "wireplan").symlink_to(wireplan)
    path = str(tmp_path / "bin") + os.pathsep + os.environ.get("PATH", "")
    got = run_bpy(script, tmp_path, env={"PATH": path})
    assert got["blender"] == [4, 2, 0] and got["category"] == "Object"
    assert got["registered"] and got["menu"] and got["ran"] == ["FINISHED"] and got["edges"] == 48
    assert got["gone"] and got["menu_gone"]


def test_installs_as_a_legacy_addon_zip(tmp_path, wireplan):
    """Install legacy Add-on…: a zip holding the wireplan_blender folder."""
    zip_path = tmp_path / "wireplan_blender.zip"
    with zipfile.ZipFile(zip_path, "w") as z:
        for p in sorted(PACKAGE_DIR.iterdir()):
            if p.is_file() and p.suffix in (".py", ".toml"):
                z.write(p, f"wireplan_blender/{p.name}")
    script = f"""
import json, bpy, addon_utils
r = bpy.ops.preferences.addon_install(filepath={str(zip_path)!r})
mod = addon_utils.enable("wireplan_blender", default_set=True)
bpy.context.preferences.addons["wireplan_blender"].preferences.executable = {wireplan!r}
{CUBE}
ran = bpy.ops.object.plan_wireframe_print(height=40.0)
print("RESULT:" + json.dumps({{"install": sorted(r), "file": mod.__file__, "scripts": bpy.utils.user_resource("SCRIPTS"),
    "ran": sorted(ran), "edges": len(bpy.data.objects["cube.wireplan"].data.edges)}}))
"""
    got = run_bpy(script, tmp_path)
    assert got["install"] == ["FINISHED"]
    assert got["file"].startswith(got["scripts"]) and got["file"].endswith("wireplan_blender/__init__.py")
    assert got["ran"] == ["FINISHED"] and got["edges"] == 48


def test_addon_is_thin():
    """No planning in Python: the add-on never imports numpy or reads mesh geometry to
    order edges, and UI classes live in panel.py only."""
    sources = {p.name: p.read_text() for p in PACKAGE_DIR.glob("*.py")}
    for name, text in sources.items():
        if name != "panel.py":
            for ui in ("bpy.types.Panel", "bpy.types.Menu", "AddonPreferences", ".label(", ".prop(", "VIEW3D_MT_object"):
                assert ui not in text, f"{name} has UI code ({ui}); it belongs in panel.py"
        assert "import numpy" not in text, name
    assert json.dumps(sorted(sources)) == json.dumps(["__init__.py", "build.py", "cli.py", "operators.py", "panel.py"])


def readme_build_command():
    """The README's extension build command for the PyPI bpy module."""
    text = (ADDON_ROOT.parent / "README.md").read_text(encoding="utf-8")
    (line,) = [l.strip() for l in text.splitlines() if "blender_ext.py" in l and "build" in l and not l.strip().startswith("#")]
    return line


def test_readme_build_command_works_in_a_fresh_folder(tmp_path):
    import os
    import shutil

    line = readme_build_command()
    assert line.startswith("mkdir -p dist && ")
    shutil.copytree(PACKAGE_DIR, tmp_path / "blender-addon" / "wireplan_blender")
    # `python` is the one with bpy (this venv's).
    bindir = os.path.dirname(sys.executable)
    assert os.path.isfile(os.path.join(bindir, "python"))
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""))
    proc = subprocess.run(["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert [p.name for p in (tmp_path / "dist").iterdir()] == ["wireplan-0.1.0.zip"]


def test_an_installed_extension_is_enabled_again_in_a_new_session(tmp_path, wireplan):
    """What the README says: with the bpy module the install lasts, the enabling does not."""
    zip_path = build_zip(tmp_path)
    name = "bl_ext.user_default.wireplan"
    first = run_bpy(f"""
import json, bpy
r = bpy.ops.extensions.package_install_files(filepath={str(zip_path)!r}, repo="user_default", enable_on_install=True)
print("RESULT:" + json.dumps({{"install": sorted(r), "enabled": {name!r} in bpy.context.preferences.addons}}))
""", tmp_path)
    assert first == {"install": ["FINISHED"], "enabled": True}
    second = run_bpy(f"""
import json, os, bpy, addon_utils
installed = os.path.isfile(os.path.join(bpy.utils.user_resource("EXTENSIONS", path="user_default/wireplan"), "__init__.py"))
before = {name!r} in bpy.context.preferences.addons or hasattr(bpy.types, "OBJECT_OT_plan_wireframe_print")
addon_utils.enable({name!r}, default_set=True)
after = {name!r} in bpy.context.preferences.addons and hasattr(bpy.types, "OBJECT_OT_plan_wireframe_print")
print("RESULT:" + json.dumps({{"installed": installed, "before": before, "after": after}}))
""", tmp_path)
    assert second == {"installed": True, "before": False, "after": True}
