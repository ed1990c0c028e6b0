"""cli.py on its own: what it reads from the CLI's help and JSON (no Blender objects)."""

import copy
import json
import stat
import sys
import time

import pytest

from conftest import MODULE


@pytest.fixture
def cli(addon):
    return sys.modules[f"{MODULE}.cli"]


SCHEDULE = {
    "format": "wireplan-schedule",
    "version": 1,
    "units": "mm",
    "status": "infeasible",
    "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1]],
    "edges": [[0, 1], [1, 2], [2, 3], [3, 0]],
    "steps": [{"edge": 0, "from": 0, "to": 1, "strip": 0}, {"edge": 1, "from": 1, "to": 2, "strip": 0}],
    "unprinted": [{"edge": 2, "reason": "in R"}, {"edge": 3, "reason": "in R"}],
    "stats": {"strips": 1, "total_rotation_deg": 12.345, "blocking_cut": [], "cyclic_core": [3]},
}


def test_blocking_edges_prefer_the_planners_account(cli):
    s = copy.deepcopy(SCHEDULE)
    assert cli.blocking_edges(s) == [3]  # the cyclic core, not every unprinted edge
    s["stats"]["cyclic_core"] = []
    s["stats"]["blocking_cut"] = [2]
    assert cli.blocking_edges(s) == [2]
    s["stats"]["blocking_cut"] = []
    assert cli.blocking_edges(s) == [2, 3]  # nothing named: every unprinted edge


def test_summary_figures(cli):
    f = cli.summary(SCHEDULE)
    assert f == {"status": "infeasible", "printed": 2, "edges": 4, "unprinted": 2, "strips": 1, "total_rotation_deg": 12.345}
    assert cli.summary_text(SCHEDULE) == "wireplan: infeasible: 2/4 edges printed in 1 strips, total rotation 12.3\u00b0"


@pytest.mark.parametrize("change, message", [
    (lambda s: s.update(format="other"), "not a wireplan-schedule"),
    (lambda s: s.update(version=2), "version 2"),
    (lambda s: s.update(status="done"), "unknown status"),
    (lambda s: s["edges"].append([0, 9]), "bad vertex index"),
    (lambda s: s["vertices"].append([0, 0]), "not three numbers"),
    (lambda s: s["steps"].append({"edge": 0}), "bad or repeated edge"),
    (lambda s: s["unprinted"].append({"edge": 7}), "bad edge"),
])
def test_check_schedule_rejects_what_is_not_the_contract(cli, change, message):
    cli.check_schedule(copy.deepcopy(SCHEDULE))
    s = copy.deepcopy(SCHEDULE)
    change(s)
    with pytest.raises(cli.CliError, match=message):
        cli.check_schedule(s)


def test_wireprint_wireframe_shapes(cli):
    wf = {"vertices": [[0, 0, 0], [0, 0, 1]], "edges": [[0, 1]]}
    assert cli.wireprint_wireframe({"rows": [{"method": "wireprint-style", "printed": 3}]}) is None
    assert cli.wireprint_wireframe({"wireprint_wireframe": wf})["edges"] == [[0, 1]]
    got = cli.wireprint_wireframe({"rows": [{"method": "wireplan", "schedule": SCHEDULE}, {"method": "wireprint-style", "wireframe": wf}]})
    assert got["vertices"] == wf["vertices"] and got["steps"] == []
    assert cli.wireprint_wireframe({"rows": [{"method": "wireprint-style", "schedule": SCHEDULE}]})["steps"] == SCHEDULE["steps"]


def fake_cli(tmp_path, plan_help, compare_ok):
    path = tmp_path / "wireplan"
    path.write_text(
        "#!/bin/sh\n"
        f'if [ "$1" = plan ]; then printf %s {json.dumps(plan_help)}; exit 0; fi\n'
        f'if [ "$1" = compare ]; then {"echo --json; exit 0" if compare_ok else "echo unrecognized subcommand >&2; exit 2"}; fi\n'
        "exit 2\n"
    )
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def test_capabilities_read_from_the_help(cli, tmp_path):
    caps = cli.capabilities(fake_cli(tmp_path, "  -o, --output <FILE>\n      --3mf-core <FILE>\n", compare_ok=False))
    assert (caps.gcode, caps.threemf, caps.compare) == (False, False, False)  # --3mf-core is not --3mf
    caps = cli.capabilities(fake_cli(tmp_path, "      --gcode <FILE>\n      --3mf <FILE>\n", compare_ok=True))
    assert (caps.gcode, caps.threemf, caps.compare) == (True, True, True)
    assert not caps.progress
    caps = cli.capabilities(fake_cli(tmp_path, "      --progress-bar\n", compare_ok=True))
    assert not caps.progress
    caps = cli.capabilities(fake_cli(tmp_path, "      --progress <MODE>\n          `bar` or `json`\n", compare_ok=True))
    assert caps.progress
    assert not caps.graph_cache
    # Only the folder flag counts, not its size limit alone.
    assert not cli.capabilities(fake_cli(tmp_path, "      --graph-cache-mb <MIB>\n", compare_ok=True)).graph_cache
    assert cli.capabilities(fake_cli(tmp_path, "      --graph-cache <DIR>\n      --graph-cache-mb <MIB>\n", compare_ok=True)).graph_cache


def test_plan_args_pass_the_graph_cache_only_when_given(cli):
    args, _ = cli.plan_args("wp", "m.obj", "p.json")
    assert not any(a.startswith("--graph-cache") for a in args)
    args, _ = cli.plan_args("wp", "m.obj", "p.json", graph_cache="/c/graphs", graph_cache_mb=512)
    assert args[args.index("--graph-cache") + 1] == "/c/graphs"
    assert args[args.index("--graph-cache-mb") + 1] == "512"
    assert "--graph-cache" not in cli.compare_args("wp", "m.obj")
    args = cli.compare_args("wp", "m.obj", graph_cache="/c/graphs")
    assert args[args.index("--graph-cache") + 1] == "/c/graphs" and "--graph-cache-mb" not in args


def test_find_executable(cli, tmp_path, wireplan, monkeypatch):
    assert cli.find_executable(wireplan) == wireplan
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "wireplan").symlink_to(wireplan)
    assert cli.find_executable(str(tmp_path / "bin")) == str(tmp_path / "bin" / "wireplan")
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    assert cli.find_executable("") == str(tmp_path / "bin" / "wireplan")
    with pytest.raises(cli.CliError, match="not found"):
        cli.find_executable(str(tmp_path / "nothing"))


def script_cli(tmp_path, body):
    """A Python script standing in for the CLI."""
    path = tmp_path / "fake-wireplan"
    path.write_text(f"#!{sys.executable}\nimport sys, time\n{body}\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def test_cli_job_reads_progress_lines_apart_from_the_messages(cli, tmp_path):
    exe = script_cli(tmp_path, (
        "sys.stderr.write('wireplan: note: read 3 faces\\n'); sys.stderr.flush()\n"
        "for d in (1, 2, 3):\n"
        "    sys.stderr.write('{\"done\":%d,\"stage\":\"collision graph\",\"total\":3}\\n' % d); sys.stderr.flush()\n"
        "    time.sleep(0.05)\n"
        "sys.stderr.write('wireplan: error: half a li'); sys.stderr.flush(); time.sleep(0.05)\n"
        "sys.stderr.write('ne\\n'); print('{\"rows\": []}')\n"
        "sys.exit(2)"
    ))
    job = cli.CliJob([exe, "plan", "x.obj"], log_dir=str(tmp_path)).start()
    seen = []
    while not job.poll():
        seen.append(job.progress)
        time.sleep(0.005)
    assert job.returncode == 2 and not job.running
    assert job.updates == [("collision graph", 1, 3), ("collision graph", 2, 3), ("collision graph", 3, 3)]
    assert job.progress == {"stage": "collision graph", "done": 3, "total": 3}
    assert job.stderr == "wireplan: note: read 3 faces\nwireplan: error: half a line"
    assert json.loads(job.stdout) == {"rows": []}
    with pytest.raises(cli.CliError, match=r"fake-wireplan plan failed \(exit 2\): wireplan: note: read 3 faces\nwireplan: error: half a line"):
        cli.plan_result(job.args, job.returncode, job.stderr, {"json": str(tmp_path / "none.json")})
    job.close()


def test_a_line_written_while_a_poll_reads_is_kept_whole(cli, tmp_path):
    """The CLI writes a line between a poll's seek and its read (forced here: the read
    asks for the next line and waits until it is written). Reading must not move where
    the CLI writes: every line arrives, in order."""
    import os
    exe = script_cli(tmp_path, (
        "import os\n"
        "for i in range(4):\n"
        "    while not os.path.exists('go%d' % i): time.sleep(0.005)\n"
        "    sys.stderr.write('wireplan: note: line %d\\n' % i); sys.stderr.flush()\n"
        "    open('done%d' % i, 'w').close()\n"
    ))

    class WritesWhileReading:
        """The job's stderr reader, with the CLI's next line written inside each read."""
        def __init__(self, f):
            self.f, self.k = f, 1

        def seek(self, n):
            return self.f.seek(n)

        def read(self):
            if self.k < 4:
                (tmp_path / f"go{self.k}").touch()
                while not (tmp_path / f"done{self.k}").exists():
                    time.sleep(0.005)
                self.k += 1
            return self.f.read()

        def close(self):
            self.f.close()

    job = cli.CliJob([exe, "plan"], cwd=str(tmp_path), log_dir=str(tmp_path)).start()
    job._err = WritesWhileReading(job._err)
    (tmp_path / "go0").touch()
    while not (tmp_path / "done0").exists():
        time.sleep(0.005)
    while not job.poll():
        time.sleep(0.005)
    assert job.returncode == 0, job.stderr
    assert job.stderr == "\n".join(f"wireplan: note: line {i}" for i in range(4))
    job.close()
    assert not [n for n in os.listdir(tmp_path) if n.startswith("wireplan-plan-")], "the job's files are left behind"


def test_cli_job_cancel_kills_the_process(cli, tmp_path):
    exe = script_cli(tmp_path, "time.sleep(60)")
    job = cli.CliJob([exe, "plan"], log_dir=str(tmp_path)).start()
    t = time.monotonic()
    assert not job.poll() and job.running
    job.cancel()
    assert job.proc.poll() is not None and job.poll() and job.cancelled
    assert time.monotonic() - t < 30, "cancel waited for the process instead of killing it"
    with pytest.raises(cli.CliError, match="not found"):
        cli.CliJob([str(tmp_path / "missing"), "plan"]).start()
