"""Runs the wireplan CLI and reads its JSON. Knows no Blender types and plans nothing.

Everything the add-on learns about a print comes from `wireplan plan` (the schedule
JSON, format `wireplan-schedule` version 1) or `wireplan compare --json`; this module
only finds the executable, asks it what it supports, runs it and checks that what came
back has the shape of the contract.
"""

import json
import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field

#: Exit codes of `wireplan plan`.
EXIT_COMPLETE = 0
EXIT_ERROR = 2
EXIT_INCOMPLETE = 3

UP_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


class CliError(Exception):
    """The CLI could not be run, failed, or gave back something that is not a plan."""


@dataclass
class Capabilities:
    """What the installed CLI can do, read from its own help text."""

    gcode: bool = False
    threemf: bool = False
    compare: bool = False


@dataclass
class PlanResult:
    """A schedule as the CLI wrote it, with how the run ended."""

    schedule: dict
    returncode: int
    stderr: str = ""
    written: dict = field(default_factory=dict)

    @property
    def complete(self):
        return self.schedule.get("status") == "complete"


def find_executable(configured=""):
    """The wireplan executable: `configured` when given, else `wireplan` on PATH.

    Raises CliError when neither is a runnable file.
    """
    configured = (configured or "").strip()
    if configured:
        path = os.path.expanduser(configured)
        if os.path.isdir(path):
            path = os.path.join(path, "wireplan.exe" if os.name == "nt" else "wireplan")
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
        found = shutil.which(configured)
        if found:
            return found
        raise CliError(f"wireplan executable not found: {configured} (set it in the add-on preferences)")
    found = shutil.which("wireplan")
    if not found:
        raise CliError("wireplan executable not found on PATH (install it or set its path in the add-on preferences)")
    return found


def _run(args, timeout=None):
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except FileNotFoundError as e:
        raise CliError(f"wireplan executable not found: {args[0]}") from e
    except PermissionError as e:
        raise CliError(f"wireplan executable is not runnable: {args[0]} ({e.strerror})") from e
    except OSError as e:
        raise CliError(f"cannot run {args[0]}: {e}") from e
    except subprocess.TimeoutExpired as e:
        raise CliError(f"{' '.join(args[:2])} took longer than {timeout} s") from e


def capabilities(exe):
    """Reads `wireplan plan --help` and `wireplan compare --help` for optional features."""
    caps = Capabilities()
    plan_help = _run([exe, "plan", "--help"], timeout=60)
    if plan_help.returncode != 0:
        raise CliError(_failure_message([exe, "plan", "--help"], plan_help))
    text = plan_help.stdout + plan_help.stderr
    caps.gcode = re.search(r"--gcode(?![\w-])", text) is not None
    caps.threemf = re.search(r"--3mf(?![\w-])", text) is not None
    cmp_help = _run([exe, "compare", "--help"], timeout=60)
    caps.compare = cmp_help.returncode == 0 and "--json" in cmp_help.stdout
    return caps


def input_args(mesh_path, height_mm=None, up="+z", printer=None):
    """The input flags shared by `plan` and `compare`."""
    if up not in UP_AXES:
        raise CliError(f"unknown up axis {up!r}")
    args = [mesh_path, "--up", up]
    if height_mm:
        args += ["--height", repr(float(height_mm))]
    if printer:
        args += ["--printer", printer]
    return args


def run_plan(exe, mesh_path, out_json, height_mm=None, up="+z", printer=None, gcode=None, threemf=None, timeout=None):
    """Runs `wireplan plan` and reads the schedule it wrote.

    `gcode` and `threemf` are output paths passed as `--gcode` / `--3mf`; the caller
    checks `capabilities` first. Exit 0 (complete) and 3 (infeasible or stuck, the plan
    still written) give a PlanResult; anything else raises CliError with the CLI's stderr.
    """
    args = [exe, "plan", *input_args(mesh_path, height_mm, up, printer), "-o", out_json]
    written = {"json": out_json}
    if gcode:
        args += ["--gcode", gcode]
        written["gcode"] = gcode
    if threemf:
        args += ["--3mf", threemf]
        written["3mf"] = threemf
    proc = _run(args, timeout=timeout)
    if proc.returncode not in (EXIT_COMPLETE, EXIT_INCOMPLETE):
        raise CliError(_failure_message(args, proc))
    try:
        with open(out_json, encoding="utf-8") as f:
            schedule = json.load(f)
    except (OSError, ValueError) as e:
        raise CliError(f"wireplan plan exited {proc.returncode} but its plan {out_json} is unreadable: {e}") from e
    check_schedule(schedule)
    return PlanResult(schedule=schedule, returncode=proc.returncode, stderr=proc.stderr, written=written)


def run_compare(exe, mesh_path, height_mm=None, up="+z", printer=None, timeout=None):
    """Runs `wireplan compare FILE --json` and returns its JSON."""
    args = [exe, "compare", *input_args(mesh_path, height_mm, up, printer), "--json"]
    proc = _run(args, timeout=timeout)
    if proc.returncode != 0:
        raise CliError(_failure_message(args, proc))
    try:
        return json.loads(proc.stdout)
    except ValueError as e:
        raise CliError(f"wireplan compare --json printed no JSON: {e}") from e


def _failure_message(args, proc):
    err = (proc.stderr or "").strip() or (proc.stdout or "").strip() or "(no output)"
    name = os.path.basename(args[0])
    sub = args[1] if len(args) > 1 else ""
    if proc.returncode < 0:
        how = f"was killed by signal {-proc.returncode}"
    else:
        how = f"failed (exit {proc.returncode})"
    return f"{name} {sub} {how}: {err}"


def check_schedule(s):
    """Raises CliError unless `s` has the shape of a wireplan-schedule version 1."""
    if not isinstance(s, dict) or s.get("format") != "wireplan-schedule":
        raise CliError("the plan is not a wireplan-schedule")
    if s.get("version") != 1:
        raise CliError(f"the plan is wireplan-schedule version {s.get('version')}, this add-on reads version 1")
    if s.get("status") not in ("complete", "infeasible", "stuck"):
        raise CliError(f"the plan has an unknown status {s.get('status')!r}")
    check_wireframe(s, "the plan")


def check_wireframe(s, what):
    """Raises CliError unless `s` has vertices, edges and (optional) steps that fit them."""
    verts, edges = s.get("vertices"), s.get("edges")
    if not isinstance(verts, list) or not isinstance(edges, list):
        raise CliError(f"{what} has no vertices or edges")
    nv, ne = len(verts), len(edges)
    for v in verts:
        if not (isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v)):
            raise CliError(f"{what} has a vertex that is not three numbers: {v!r}")
    for e in edges:
        if not (isinstance(e, list) and len(e) == 2 and all(isinstance(i, int) and 0 <= i < nv for i in e)):
            raise CliError(f"{what} has an edge with a bad vertex index: {e!r}")
    seen = set()
    for k, st in enumerate(s.get("steps") or []):
        e = st.get("edge") if isinstance(st, dict) else None
        if not (isinstance(e, int) and 0 <= e < ne) or e in seen:
            raise CliError(f"{what}: step {k} names a bad or repeated edge {e!r}")
        seen.add(e)
    for u in s.get("unprinted") or []:
        e = u.get("edge") if isinstance(u, dict) else None
        if not (isinstance(e, int) and 0 <= e < ne):
            raise CliError(f"{what}: an unprinted entry names a bad edge {e!r}")


def blocking_edges(s):
    """The edges that explain an incomplete plan.

    The planner's own account when it gives one (`stats.blocking_cut` for a stuck plan,
    `stats.cyclic_core` for an infeasible one), else every unprinted edge.
    """
    stats = s.get("stats") or {}
    ne = len(s.get("edges") or [])
    named = set()
    for key in ("blocking_cut", "cyclic_core"):
        for e in stats.get(key) or []:
            if isinstance(e, int) and 0 <= e < ne:
                named.add(e)
    if named:
        return sorted(named)
    return sorted({u["edge"] for u in s.get("unprinted") or []})


def summary(s):
    """The figures shown to the user: status, printed/total, strips, total rotation."""
    stats = s.get("stats") or {}
    edges = len(s.get("edges") or [])
    printed = len(s.get("steps") or [])
    strips = stats.get("strips")
    if strips is None:
        strips = len({st.get("strip") for st in s.get("steps") or []})
    return {
        "status": s.get("status"),
        "printed": printed,
        "edges": edges,
        "unprinted": len(s.get("unprinted") or []),
        "strips": int(strips),
        "total_rotation_deg": float(stats.get("total_rotation_deg") or 0.0),
    }


def summary_text(s):
    f = summary(s)
    return (
        f"wireplan: {f['status']}: {f['printed']}/{f['edges']} edges printed in {f['strips']} strips, "
        f"total rotation {f['total_rotation_deg']:.1f}\u00b0"
    )


def wireprint_wireframe(comparison):
    """The WirePrint-style wireframe in `wireplan compare --json` output, or None.

    Looks, in order, for a top-level `wireprint_wireframe` object, then for the row whose
    `method` is `wireprint-style` carrying a `schedule` or a `wireframe`. Each is an object
    with `vertices` ([x, y, z], printing frame, mm) and `edges` ([a, b]), and optionally
    `steps` (its print order, as in a schedule). Returns a dict with those keys.
    """
    if not isinstance(comparison, dict):
        return None
    candidates = [comparison.get("wireprint_wireframe")]
    for row in comparison.get("rows") or []:
        if isinstance(row, dict) and row.get("method") == "wireprint-style":
            candidates += [row.get("schedule"), row.get("wireframe")]
    for c in candidates:
        if isinstance(c, dict) and isinstance(c.get("vertices"), list) and isinstance(c.get("edges"), list):
            check_wireframe(c, "the WirePrint-style wireframe")
            return {
                "vertices": c["vertices"],
                "edges": c["edges"],
                "steps": c.get("steps") or [],
                "unprinted": c.get("unprinted") or [],
                "placement": c.get("placement"),
            }
    return None
