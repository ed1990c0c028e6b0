"""Planning in the background (operators.PlanRun over cli.CliJob), driven as the modal
watcher drives it in Blender's UI, here without a UI: start, poll, cancel, finish."""

import os
import sys
import tempfile
import time

import bpy
import numpy as np
import pytest

import wpmesh
from conftest import MODULE, datablocks, reports


def mod(name):
    return sys.modules[f"{MODULE}.{name}"]


def big_sphere(name="ball"):
    """A UV sphere of 4,032 edges resting on z = 0: tens of seconds of planning on this
    machine, the size that froze Blender for 37 s before planning ran in the background."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0, location=(0.0, 0.0, 1.0))
    obj = bpy.context.active_object
    obj.name = name
    return obj


def process_gone(proc):
    if proc.poll() is None:
        return False
    try:
        os.kill(proc.pid, 0)
    except ProcessLookupError:
        return True
    return False  # a zombie or a new process under the same id: not reaped by us


def start(**options):
    ops = mod("operators")
    run = ops.PlanRun(ops.plan_options(**options))
    assert run.start(bpy.context), run.reports
    return run


def poll_until(run, condition, limit_s=600):
    """Polls `run` every 10 ms until `condition()`; returns the time each poll took."""
    times, t0 = [], time.monotonic()
    while not condition():
        a = time.monotonic()
        run.poll()
        times.append(time.monotonic() - a)
        assert time.monotonic() - t0 < limit_s, "the planning neither progressed nor ended"
        time.sleep(0.01)
    return times


def test_cancel_mid_way_kills_the_cli_and_leaves_nothing(scene, monkeypatch, tmp_path):
    temp_root = tmp_path / "temp"
    temp_root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp_root))
    big_sphere()
    before = datablocks()
    run = start(height=60.0, write_json=True, output_dir=str(tmp_path / "out"))
    proc = run.job.proc
    assert os.path.isdir(run.temp_dir) and os.path.dirname(run.temp_dir) == str(temp_root)
    # Mid-way: the collision graph has begun, and the CLI still runs.
    poll_until(run, lambda: run.job.progress is not None)
    assert 0 < run.job.progress["done"] < run.job.progress["total"], run.job.progress
    assert not run.poll() and proc.poll() is None, "the plan ended before it could be cancelled"
    text, fraction = run.progress()
    assert text.startswith("collision graph ") and 0 < fraction < 1, (text, fraction)

    run.cancel()
    assert process_gone(proc), "the CLI still runs"
    assert run.state == "cancelled" and run.poll()
    assert not os.path.exists(run.temp_dir) and list(temp_root.iterdir()) == [], "the temporary files are removed"
    assert datablocks() == before, "no result object, mesh or material"
    assert "ball.wireplan" not in bpy.data.objects
    assert not (tmp_path / "out").exists(), "no output written"
    assert bpy.context.view_layer.objects.active.name == "ball"
    with pytest.raises(RuntimeError, match="cancelled"):
        run.finish(bpy.context)


def test_planning_again_cancels_the_running_plan(scene):
    big_sphere()
    ops = mod("operators")
    bg = ops.Background()
    first = ops.PlanRun(ops.plan_options(height=60.0))
    assert bg.begin(first, bpy.context)
    proc = first.job.proc
    second = ops.PlanRun(ops.plan_options(height=50.0))
    assert bg.begin(second, bpy.context)
    try:
        assert bg.run is second and first.state == "cancelled"
        assert process_gone(proc) and not os.path.exists(first.temp_dir)
        assert second.job.proc.poll() is None
        assert ("INFO", "Planning cancelled: planning again with the new options") in second.reports
    finally:
        bg.cancel()
    assert second.state == "cancelled" and process_gone(second.job.proc) and not os.path.exists(second.temp_dir)
    assert "ball.wireplan" not in bpy.data.objects


def result_figures(obj):
    me = obj.data
    order = [0] * len(me.edges)
    me.attributes["print_order"].data.foreach_get("value", order)
    return {
        "vertices": np.round([tuple(obj.matrix_world @ v.co) for v in me.vertices], 6).tolist(),
        "edges": [tuple(e.vertices) for e in me.edges],
        "print_order": order,
        "props": {k: obj[k] for k in obj.keys() if k.startswith("wireplan_") and isinstance(obj[k], (int, float, str))},
        "modifiers": [m.name for m in obj.modifiers],
        "materials": [m.name for m in me.materials],
    }


def test_polled_to_the_end_builds_what_the_operator_builds(scene):
    src = wpmesh.cube("cube", cuts=2)
    assert bpy.ops.object.plan_wireframe_print(height=40.0, tubes=False) == {"FINISHED"}
    sync_reports = reports()
    sync = result_figures(bpy.data.objects["cube.wireplan"])
    # Back to the scene before it: the result, its mesh and its material removed.
    res = bpy.data.objects["cube.wireplan"]
    mesh, mats = res.data, list(res.data.materials)
    bpy.data.objects.remove(res)
    bpy.data.meshes.remove(mesh)
    for m in mats:
        bpy.data.materials.remove(m)
    bpy.context.view_layer.objects.active = src
    mod("operators").LAST_REPORTS.clear()

    run = start(height=40.0, tubes=False)
    temp = run.temp_dir
    poll_until(run, lambda: run.state == "done")
    assert "cube.wireplan" not in bpy.data.objects, "nothing is built before finish"
    assert run.finish(bpy.context) and run.state == "finished"
    res = bpy.data.objects["cube.wireplan"]
    assert result_figures(res) == sync
    assert run.reports == sync_reports and sync_reports[0][1].startswith("wireplan: complete: 108/108")
    assert bpy.context.view_layer.objects.active == res
    assert not os.path.exists(temp)
    assert process_gone(run.job.proc)


def test_polling_does_not_wait_and_progress_grows(scene):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0, location=(0.0, 0.0, 1.0))
    bpy.context.active_object.name = "ball"
    run = start(height=60.0, tubes=False)
    t0 = time.monotonic()
    seen = []

    def finished():
        if run.job.progress is not None:
            seen.append(run.job.progress["done"])
        return run.state == "done"

    poll_times = poll_until(run, finished)
    total = time.monotonic() - t0
    assert run.finish(bpy.context), run.reports
    assert len(poll_times) >= 5, f"only {len(poll_times)} polls in {total:.2f} s"
    # Each poll reads what the CLI wrote and returns: a small part of the planning's time.
    assert max(poll_times) < total / 10, (max(poll_times), total)
    assert sum(poll_times) < total / 2, (sum(poll_times), total)
    # Progress as the CLI reported it, and as the polls saw it: growing to the whole graph.
    updates = run.job.updates
    assert len(updates) >= 10 and {u[0] for u in updates} == {"collision graph"}
    assert all(b[1] > a[1] for a, b in zip(updates, updates[1:]) if a[2] == b[2]), updates
    assert updates[-1][1] == updates[-1][2] == len(bpy.data.objects["ball.wireplan"].data.edges)
    assert seen == sorted(seen) and len(set(seen)) >= 2, seen
    assert "stage" not in run.job.stderr, "progress lines are not in the CLI's messages"


def test_a_cli_without_progress_still_plans_in_the_background(scene, tmp_path, prefs, wireplan):
    stub = tmp_path / "wireplan-old"
    # An older CLI: its help has no --progress (the add-on then passes none).
    stub.write_text(
        f"#!{sys.executable}\n"
        "import os, subprocess, sys\n"
        f"REAL = {wireplan!r}\n"
        "if sys.argv[1:3] == ['plan', '--help']:\n"
        "    text = subprocess.run([REAL, 'plan', '--help'], capture_output=True, text=True).stdout\n"
        "    print('\\n'.join(l for l in text.splitlines() if 'progress' not in l and 'json' not in l))\n"
        "    sys.exit(0)\n"
        "assert '--progress' not in sys.argv, sys.argv\n"
        "os.execv(REAL, [REAL] + sys.argv[1:])\n"
    )
    stub.chmod(0o755)
    prefs.executable = str(stub)
    wpmesh.cube("cube")
    run = start(height=40.0, tubes=False)
    assert not run.caps.progress
    poll_until(run, lambda: run.state == "done")
    assert run.job.updates == [] and run.progress()[1] is None
    assert run.finish(bpy.context), run.reports
    assert reports()[0][1].startswith("wireplan: complete: 48/48")


class UiContext:
    """bpy.context with the parts a window has and background mode lacks (the window
    manager's timers, the workspace's status bar), recorded."""

    def __init__(self):
        self.status = []
        self.timers_removed = 0
        ctx = self
        self.window_manager = type("WM", (), {"event_timer_remove": lambda _self, t: ctx._removed()})()
        self.workspace = type("WS", (), {"status_text_set": lambda _self, text: ctx.status.append(text)})()
        self.screen = None

    def _removed(self):
        self.timers_removed += 1

    def __getattr__(self, name):
        return getattr(bpy.context, name)


class Event:
    def __init__(self, type, value="NOTHING"):
        self.type, self.value = type, value


def watcher():
    """The modal watcher's methods on a plain object (an operator cannot be made outside
    Blender's event loop), its reports recorded."""
    ops = mod("operators")
    cls = ops.OBJECT_OT_wireplan_progress
    w = type("Watcher", (), {k: cls.__dict__[k] for k in ("modal", "show", "end", "cancel")})()
    w._timer = object()
    w.reported = []
    w.report = lambda kinds, message: w.reported.append((next(iter(kinds)), message))
    ops.BACKGROUND.watching = True
    return w


def test_the_watcher_shows_progress_finishes_and_cancels(scene):
    ops = mod("operators")
    bg = ops.BACKGROUND
    wpmesh.cube("cube", cuts=2)
    ctx, w = UiContext(), watcher()
    run = ops.PlanRun(ops.plan_options(height=40.0, tubes=False))
    assert bg.begin(run, bpy.context)
    try:
        result = {"PASS_THROUGH"}
        for _ in range(60000):
            assert w.modal(ctx, Event("MOUSEMOVE")) == {"PASS_THROUGH"}, "other events reach the UI"
            result = w.modal(ctx, Event("TIMER"))
            if result != {"PASS_THROUGH"}:
                break
            time.sleep(0.01)
    finally:
        bg.cancel()
    assert result == {"FINISHED"}, w.reported
    assert bg.run is None and not bg.watching and ctx.timers_removed == 1
    assert all(t.startswith("wireplan: planning cube: ") and t.endswith("(Esc or right-click cancels)") for t in ctx.status[:-1]), ctx.status
    assert ctx.status[-1] is None, "the status bar is given back"
    assert "cube.wireplan" in bpy.data.objects
    assert w.reported[0] == ("INFO", reports()[0][1]) and reports()[0][1].startswith("wireplan: complete: 108/108")

    # Esc mid-way: the CLI killed, nothing built, "Planning cancelled".
    big_sphere()
    before = datablocks()
    ctx, w = UiContext(), watcher()
    run = ops.PlanRun(ops.plan_options(height=60.0))
    assert bg.begin(run, bpy.context)
    try:
        poll_until(run, lambda: run.job.progress is not None)
        assert w.modal(ctx, Event("TIMER")) == {"PASS_THROUGH"}
        assert "collision graph" in ctx.status[-1], ctx.status
        assert w.modal(ctx, Event("ESC", "PRESS")) == {"CANCELLED"}
    finally:
        bg.cancel()
    assert w.reported == [("INFO", "Planning cancelled")]
    assert bg.run is None and not bg.watching and ctx.status[-1] is None
    assert run.state == "cancelled" and process_gone(run.job.proc) and not os.path.exists(run.temp_dir)
    assert datablocks() == before
