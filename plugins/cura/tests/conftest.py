"""Fixtures for the Cura script's tests: a real, headless Cura 4.13 (Debian's `cura`
package) with its own PostProcessingPlugin, the wireplan CLI, and CuraEngine G-code.

Run with Debian's Python (the one Cura's packages are built for):
    QT_QPA_PLATFORM=offscreen WIREPLAN_BIN=$PWD/target/release/wireplan \
        /usr/bin/python3 -m pytest plugins/cura/tests -q

Nothing of Cura is mocked. Two things are set up the way a user's machine would have
them: a private HOME (so the tests neither read nor write the user's Cura configuration)
and, in it, a Cura preferences file with `opengl_version_detect = force_modern`, Cura's
own switch that skips probing OpenGL at start-up (there is no display to probe here; with
the probe, Cura's `initialize()` exits). Of `CuraApplication.run()` (main window, event
loop) only its `setActiveBuildPlate(0)` step is done.
"""

import os
import shutil
import subprocess
import sys
import tempfile

import pytest

CURA_PLUGINS = "/usr/lib/cura/plugins"
PLUGIN_DIR = os.path.join(CURA_PLUGINS, "PostProcessingPlugin")
HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(os.path.dirname(HERE), "WireplanPostProcess.py")
REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))

_HOME = tempfile.mkdtemp(prefix="wireplan-cura-home-")
os.environ["HOME"] = _HOME
for _var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
    os.environ.pop(_var, None)
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("XDG_RUNTIME_DIR", _HOME)
if not os.path.isdir(PLUGIN_DIR):
    raise RuntimeError("Cura's PostProcessingPlugin is missing ({}): apt-get install cura".format(PLUGIN_DIR))
if CURA_PLUGINS not in sys.path:
    sys.path.insert(0, CURA_PLUGINS)


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_HOME, ignore_errors=True)


def wireplan_bin() -> str:
    path = os.environ.get("WIREPLAN_BIN") or os.path.join(REPO, "target", "release", "wireplan")
    if not os.access(path, os.X_OK):
        raise RuntimeError("wireplan CLI not found at {} (cargo build --release, or set WIREPLAN_BIN)".format(path))
    return path


def fdmprinter() -> str:
    for path in ("/usr/share/cura/resources/definitions/fdmprinter.def.json",
                 os.environ.get("WIREPLAN_CURA_DEFINITIONS", "")):
        if path and os.path.isfile(path):
            return path
    raise RuntimeError("fdmprinter.def.json not found (it ships in Debian's cura package)")


@pytest.fixture(scope="session")
def cura_app():
    """A real CuraApplication, initialised (container registry, scene, output devices,
    plugin registry), without its main window or event loop."""
    from cura import ApplicationMetadata
    version = ".".join(ApplicationMetadata.CuraVersion.split(".")[:2])
    config = os.path.join(_HOME, ".config", "cura", version)
    os.makedirs(config, exist_ok=True)
    with open(os.path.join(config, "cura.cfg"), "w") as f:
        f.write("[general]\nversion = 7\n\n[view]\nopengl_version_detect = force_modern\n")

    from cura.CuraApplication import CuraApplication
    argv = sys.argv
    sys.argv = ["cura", "--headless"]
    try:
        app = CuraApplication()
        app.addCommandLineOptions()
        app.parseCliOptions()
        app.initialize()
    finally:
        sys.argv = argv
    # The one step of CuraApplication.run() the plugin and scene nodes depend on.
    app.getCuraSceneController().setActiveBuildPlate(0)
    yield app


@pytest.fixture(scope="session")
def post_processing(cura_app, tmp_path_factory):
    """Cura's own PostProcessingPlugin, with its scripts loaded by its own loadScripts()
    from a user scripts folder holding only WireplanPostProcess.py."""
    from PostProcessingPlugin.PostProcessingPlugin import PostProcessingPlugin
    scripts = tmp_path_factory.mktemp("scripts")
    shutil.copy(SCRIPT, str(scripts / "WireplanPostProcess.py"))
    plugin = PostProcessingPlugin()
    plugin.loadScripts(str(scripts))
    return plugin


@pytest.fixture(scope="session")
def wireplan():
    return wireplan_bin()


def run(args, **kwargs):
    return subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, check=False, **kwargs)
