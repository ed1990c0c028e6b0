"""The 3MF files wireplan writes, opened by Cura 4.13's own 3MF reader (the
`3MFReader` plugin's `ThreeMFReader`, on libSavitar) inside the headless Cura of
conftest.py: the annotated 3MF (model, beam lattice, wireplan metadata) and the core 3MF
of `--3mf-core` both give one mesh with the plan's triangulated faces."""

import json
import os
import sys

import pytest

from conftest import REPO, run

HERE = os.path.dirname(os.path.abspath(__file__))

SPOT = os.path.join(REPO, "tests", "data", "meshes", "spot_control_mesh.obj")


@pytest.fixture(scope="session")
def spot_files(wireplan, tmp_path_factory):
    """spot planned at 80 mm: the plan JSON, the annotated and the core 3MF."""
    d = tmp_path_factory.mktemp("spot3mf")
    plan, ann, core = str(d / "spot.plan.json"), str(d / "spot.3mf"), str(d / "spot.core.3mf")
    proc = run([wireplan, "plan", SPOT, "--height", "80", "-q", "-o", plan, "--3mf", ann, "--3mf-core", core])
    assert proc.returncode == 0, proc.stderr.decode()
    with open(plan) as f:
        schedule = json.load(f)
    return schedule, ann, core


def triangles(schedule):
    return sum(len(f) - 2 for f in schedule["faces"])


def cura_read(paths):
    """What Cura's own reader got from each file (cura_read_3mf.py, in its own process)."""
    proc = run([sys.executable, os.path.join(HERE, "cura_read_3mf.py")] + list(paths), timeout=600)
    lines = [l for l in proc.stdout.decode().splitlines() if l.startswith("WIREPLAN-3MF ")]
    assert proc.returncode == 0 and len(lines) == len(paths), "Cura's reader run failed (exit {}):\n{}".format(
        proc.returncode, proc.stderr.decode()[-3000:])
    return [json.loads(l[len("WIREPLAN-3MF "):]) for l in lines]


def test_cura_threemf_reader_opens_both_files(spot_files):
    schedule, ann, core = spot_files
    tris = triangles(schedule)
    assert tris == 372, tris
    want = [max(v[i] for v in schedule["vertices"]) - min(v[i] for v in schedule["vertices"]) for i in range(3)]
    assert abs(want[2] - 80.0) < 1e-6
    # The mesh data is the file's, in the file's frame (Cura puts its y-up turn and the
    # centring in the node's transformation), so its extents are the placed model's.
    for which, got in zip(["annotated", "core"], cura_read([ann, core])):
        assert got["reader"] == "ThreeMFReader", got["reader"]
        assert len(got["meshes"]) == 1, "{}: {} meshes in {} nodes".format(which, len(got["meshes"]), got.get("nodes"))
        mesh = got["meshes"][0]
        assert mesh["faces"] == tris, (which, mesh["faces"])
        # ThreeMFReader builds an unindexed mesh: three vertices per face.
        assert not mesh["indexed"] and mesh["vertices"] == 3 * tris, (which, mesh["vertices"])
        for g, w in zip(mesh["extent"], want):
            assert abs(g - w) < 1e-3, (which, mesh["extent"], want)
        # The corners are the plan's vertices (float32): as many distinct ones as the
        # faces use, each within 1e-3 mm of one.
        used = sorted({i for f in schedule["faces"] for i in f})
        assert len(mesh["points"]) == len(used), (which, len(mesh["points"]), len(used))
        for p in mesh["points"]:
            d = min(max(abs(a - b) for a, b in zip(p, schedule["vertices"][i])) for i in used)
            assert d < 2e-3, (which, p, d)
