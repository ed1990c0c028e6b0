"""Headless Blender (the PyPI `bpy` module) for the add-on's tests.

Blender's user folders go to a temporary folder (BLENDER_USER_RESOURCES, set before bpy
is imported), so no test reads or changes a real Blender configuration. The wireplan CLI
is the one cargo built: WIREPLAN_BIN, else target/release/wireplan.
"""

import atexit
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
ADDON_ROOT = HERE.parent
PACKAGE_DIR = ADDON_ROOT / "wireplan_blender"
REPO = ADDON_ROOT.parent

_USER = tempfile.mkdtemp(prefix="wireplan-blender-user-")
os.environ["BLENDER_USER_RESOURCES"] = _USER
atexit.register(shutil.rmtree, _USER, True)

import bpy  # noqa: E402  (after the environment above)
import addon_utils  # noqa: E402  (on sys.path once bpy is imported)
import pytest  # noqa: E402

MODULE = "wireplan_blender"


def wireplan_bin():
    path = os.environ.get("WIREPLAN_BIN") or str(REPO / "target" / "release" / "wireplan")
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        pytest.fail(f"no wireplan executable at {path}: run `cargo build --release` or set WIREPLAN_BIN")
    return path


@pytest.fixture(scope="session")
def wireplan():
    return wireplan_bin()


@pytest.fixture(scope="session")
def addon(wireplan):
    """The add-on enabled the legacy way (addon_utils, which imports it and calls
    register()), with its preference pointing at the cargo-built CLI."""
    if str(ADDON_ROOT) not in sys.path:
        sys.path.insert(0, str(ADDON_ROOT))
    mod = addon_utils.enable(MODULE, default_set=True, handle_error=lambda e: (_ for _ in ()).throw(e))
    assert mod is not None, "the add-on did not enable"
    yield mod
    addon_utils.disable(MODULE, default_set=True)


@pytest.fixture(scope="session")
def graph_folder(tmp_path_factory):
    """Where the tests' plans keep their collision graphs (not the user's folders)."""
    return str(tmp_path_factory.mktemp("graphs"))


@pytest.fixture
def prefs(addon, wireplan, graph_folder):
    p = bpy.context.preferences.addons[MODULE].preferences
    p.executable = wireplan
    p.graph_folder, p.keep_graphs = graph_folder, True
    yield p
    p.executable = wireplan
    p.graph_folder, p.keep_graphs = graph_folder, True


@pytest.fixture
def scene(addon, prefs):
    """An empty scene (frames 1..100) and an empty LAST_REPORTS."""
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.node_groups):
        for block in list(coll):
            coll.remove(block)
    sc = bpy.context.scene
    sc.frame_start, sc.frame_end = 1, 100
    sc.frame_set(1)
    sys.modules[MODULE + ".operators"].LAST_REPORTS.clear()
    return sc


def datablocks():
    """Names of every object, mesh, material and node group, to see what a run left."""
    return {k: sorted(b.name for b in getattr(bpy.data, k)) for k in ("objects", "meshes", "materials", "node_groups")}


def reports():
    return list(sys.modules[MODULE + ".operators"].LAST_REPORTS)


def blender_ext():
    """Blender's own extension tool, shipped inside the bpy wheel."""
    path = pathlib.Path(bpy.utils.system_resource("SCRIPTS")) / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    assert path.is_file(), f"blender_ext.py not found in the bpy package ({path})"
    return str(path)


def run_bpy(script, tmp_path, env=None):
    """Runs `script` in a fresh Python with bpy and its own Blender user folder; returns
    the JSON it prints after `RESULT:`."""
    user = tmp_path / "blender-user"
    user.mkdir(exist_ok=True)
    full_env = dict(os.environ, BLENDER_USER_RESOURCES=str(user), **(env or {}))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=full_env, cwd=tmp_path, timeout=600)
    lines = [l for l in proc.stdout.splitlines() if l.startswith("RESULT:")]
    assert proc.returncode == 0 and lines, f"exit {proc.returncode}\nstdout:\n{proc.stdout[-4000:]}\nstderr:\n{proc.stderr[-4000:]}"
    return json.loads(lines[-1][len("RESULT:"):])
