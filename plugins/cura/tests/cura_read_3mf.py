"""Reads 3MF files with Cura 4.13's own 3MF reader and prints what it got, one JSON line
per file: `python3 cura_read_3mf.py FILE...` (with QT_QPA_PLATFORM=offscreen; Cura's
configuration goes to a private HOME of its own, removed at the end).

Run in a process of its own by test_threemf_reader.py: the reader builds CuraSceneNodes,
which need a machine (global and extruder stacks), so this starts Cura further than
conftest's `cura_app` does: its plugins and container definitions loaded (the splash
phase of CuraApplication.run(), with Debian's resource and plugin folders), and a
"Custom FFF printer" added, as the first-run wizard would. The Cura script's tests keep
their Cura without a machine."""

import json
import os
import shutil
import sys
import tempfile

CURA_PLUGINS = "/usr/lib/cura/plugins"
if CURA_PLUGINS not in sys.path:
    sys.path.insert(0, CURA_PLUGINS)


def start_cura():
    from cura import ApplicationMetadata
    version = ".".join(ApplicationMetadata.CuraVersion.split(".")[:2])
    config = os.path.join(os.environ["HOME"], ".config", "cura", version)
    os.makedirs(config, exist_ok=True)
    with open(os.path.join(config, "cura.cfg"), "w") as f:
        f.write("[general]\nversion = 7\n\n[view]\nopengl_version_detect = force_modern\n")
    from cura.CuraApplication import CuraApplication
    from UM.Resources import Resources
    sys.argv = ["cura", "--headless"]
    app = CuraApplication()
    app.addCommandLineOptions()
    app.parseCliOptions()
    app.initialize()
    app.getCuraSceneController().setActiveBuildPlate(0)
    for d in ("/usr/share/cura/resources", "/usr/share/uranium/resources"):
        Resources.addSearchPath(d)
    for d in ("/usr/lib/uranium", "/usr/lib/cura"):
        app.getPluginRegistry().addPluginLocation(d)
    app.startSplashWindowPhase()
    from cura.Settings.CuraContainerRegistry import CuraContainerRegistry
    CuraContainerRegistry.getInstance().loadAllMetadata()
    app.getExtruderManager()
    if not app.getMachineManager().addMachine("custom"):
        raise RuntimeError("Cura could not add its Custom FFF printer")
    return app


def main(paths):
    app = start_cura()
    for path in paths:
        reader = app.getMeshFileHandler().getReaderForFile(path)
        result = {"file": path, "reader": type(reader).__name__ if reader else None, "meshes": []}
        if reader is not None:
            nodes = reader.read(path)
            if not isinstance(nodes, list):
                nodes = [nodes] if nodes is not None else []
            result["nodes"] = len(nodes)
            for n in nodes:
                mesh = n.getMeshData()
                if mesh is None:
                    continue
                v = mesh.getVertices()
                result["meshes"].append({
                    "name": n.getName(),
                    "vertices": int(mesh.getVertexCount()),
                    "indexed": mesh.hasIndices(),
                    "faces": int(mesh.getFaceCount()) if mesh.hasIndices() else int(mesh.getVertexCount()) // 3,
                    "extent": [float(v[:, i].max() - v[:, i].min()) for i in range(3)],
                    "points": sorted({tuple(round(float(c), 3) for c in p) for p in v}),
                })
        print("WIREPLAN-3MF " + json.dumps(result), flush=True)


if __name__ == "__main__":
    home = tempfile.mkdtemp(prefix="wireplan-cura-3mf-home-")
    os.environ["HOME"] = home
    os.environ["XDG_RUNTIME_DIR"] = home
    for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
        os.environ.pop(var, None)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    try:
        main(sys.argv[1:])
    finally:
        shutil.rmtree(home, ignore_errors=True)
