"""cli.py on its own: what it reads from the CLI's help and JSON (no Blender objects)."""

import copy
import json
import stat
import sys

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


def test_find_executable(cli, tmp_path, wireplan, monkeypatch):
    assert cli.find_executable(wireplan) == wireplan
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "wireplan").symlink_to(wireplan)
    assert cli.find_executable(str(tmp_path / "bin")) == str(tmp_path / "bin" / "wireplan")
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    assert cli.find_executable("") == str(tmp_path / "bin" / "wireplan")
    with pytest.raises(cli.CliError, match="not found"):
        cli.find_executable(str(tmp_path / "nothing"))
