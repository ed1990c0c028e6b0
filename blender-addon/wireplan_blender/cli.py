"""Runs the wireplan CLI and reads its JSON. Knows no Blender types and plans nothing.

Everything the add-on learns about a print comes from `wireplan plan` (the schedule
JSON, format `wireplan-schedule` version 1) or `wireplan compare --json`; this module
only finds the executable, asks it what it supports, runs it (at once, or in the
background as a `CliJob` that is polled and can be cancelled) and checks that what came
back has the shape of the contract.
"""

import json
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field

#: Exit codes of `wireplan plan`.
EXIT_COMPLETE = 0
EXIT_ERROR = 2
EXIT_INCOMPLETE = 3

UP_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")
#: `plan --orient` and `plan --field` values the add-on offers.
ORIENTS = ("keep", "auto")
FIELDS = ("height", "geodesic")
#: `plan --strips` values.
STRIPS = ("long", "paper")


class CliError(Exception):
    """The CLI could not be run, failed, or gave back something that is not a plan."""


@dataclass
class Capabilities:
    """What the installed CLI can do, read from its own help text."""

    gcode: bool = False
    threemf: bool = False
    compare: bool = False
    #: `--progress json`: the CLI reports its progress as JSON lines on stderr.
    progress: bool = False
    #: `plan --graph-cache DIR`: the CLI keeps collision graphs for later runs.
    graph_cache: bool = False
    #: `compare --graph-cache DIR`, likewise.
    compare_graph_cache: bool = False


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


def _run(args, timeout=None, cwd=None):
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=cwd)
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
        raise CliError(_failure_message([exe, "plan", "--help"], plan_help.returncode, plan_help.stderr, plan_help.stdout))
    text = plan_help.stdout + plan_help.stderr
    caps.gcode = re.search(r"--gcode(?![\w-])", text) is not None
    caps.threemf = re.search(r"--3mf(?![\w-])", text) is not None
    caps.progress = re.search(r"--progress(?![\w-])", text) is not None and "json" in text
    caps.graph_cache = re.search(r"--graph-cache(?![\w-])", text) is not None
    cmp_help = _run([exe, "compare", "--help"], timeout=60)
    caps.compare = cmp_help.returncode == 0 and "--json" in cmp_help.stdout
    caps.compare_graph_cache = caps.compare and re.search(r"--graph-cache(?![\w-])", cmp_help.stdout) is not None
    return caps


def input_args(mesh_path, height_mm=None, up="+z", printer=None, cut_base_mm=None, flatten_base_mm=None):
    """The input flags shared by `plan` and `compare` (`--cut-base` and `--flatten-base`
    when given and positive)."""
    if up not in UP_AXES:
        raise CliError(f"unknown up axis {up!r}")
    args = [mesh_path, "--up", up]
    if height_mm:
        args += ["--height", repr(float(height_mm))]
    if printer:
        args += ["--printer", printer]
    if cut_base_mm:
        args += ["--cut-base", repr(float(cut_base_mm))]
    if flatten_base_mm:
        args += ["--flatten-base", repr(float(flatten_base_mm))]
    return args


def plan_args(exe, mesh_path, out_json, height_mm=None, up="+z", printer=None, gcode=None, threemf=None,
              orient="keep", field="height", cut_base_mm=None, flatten_base_mm=None, progress=False, strips="long",
              graph_cache=None, graph_cache_mb=None):
    """The command line of `wireplan plan` and the outputs it will write: (args, written).

    `orient` is `--orient` (`auto`: try the stable resting orientations), `field` is
    `--field` (the field that guides the contours), `strips` is `--strips` (`long`, or
    `paper`: the paper's strips inside each edge set); each is passed only when not the
    CLI's default. `gcode` and `threemf` are output paths passed as `--gcode` / `--3mf`;
    the caller checks `capabilities` first, as for `progress` (`--progress json`) and
    `graph_cache` (`--graph-cache`: the folder where the CLI keeps collision graphs, so
    that planning the same mesh again with other strips, field or outputs skips the
    graph; `graph_cache_mb` its size limit).
    """
    if orient not in ORIENTS:
        raise CliError(f"unknown orientation mode {orient!r}")
    if field not in FIELDS:
        raise CliError(f"unknown guiding field {field!r}")
    if strips not in STRIPS:
        raise CliError(f"unknown strip rule {strips!r}")
    args = [exe, "plan", *input_args(mesh_path, height_mm, up, printer, cut_base_mm, flatten_base_mm), "-o", out_json]
    if orient != "keep":
        args += ["--orient", orient]
    if field != "height":
        args += ["--field", field]
    if strips != "long":
        args += ["--strips", strips]
    written = {"json": out_json}
    if gcode:
        args += ["--gcode", gcode]
        written["gcode"] = gcode
    if threemf:
        args += ["--3mf", threemf]
        written["3mf"] = threemf
    if progress:
        args += ["--progress", "json"]
    return args + graph_cache_args(graph_cache, graph_cache_mb), written


def graph_cache_args(graph_cache=None, graph_cache_mb=None):
    """`--graph-cache DIR` (and `--graph-cache-mb`) when a folder is given, else nothing."""
    if not graph_cache:
        return []
    return ["--graph-cache", graph_cache] + (["--graph-cache-mb", str(int(graph_cache_mb))] if graph_cache_mb else [])


def plan_result(args, returncode, stderr, written, stdout=""):
    """What a finished `wireplan plan` gave: exit 0 (complete) and 3 (infeasible or stuck,
    the plan still written) give a PlanResult; anything else raises CliError with the
    CLI's stderr."""
    if returncode not in (EXIT_COMPLETE, EXIT_INCOMPLETE):
        raise CliError(_failure_message(args, returncode, stderr, stdout))
    out_json = written["json"]
    try:
        with open(out_json, encoding="utf-8") as f:
            schedule = json.load(f)
    except (OSError, ValueError) as e:
        raise CliError(f"wireplan plan exited {returncode} but its plan {out_json} is unreadable: {e}") from e
    check_schedule(schedule)
    return PlanResult(schedule=schedule, returncode=returncode, stderr=stderr, written=written)


def run_plan(exe, mesh_path, out_json, height_mm=None, up="+z", printer=None, gcode=None, threemf=None, timeout=None,
             orient="keep", field="height", cut_base_mm=None, flatten_base_mm=None, cwd=None):
    """Runs `wireplan plan` to the end and reads the schedule it wrote (see `plan_args`
    for the options and `plan_result` for what comes back). `cwd` is the folder the CLI
    runs in (a relative `mesh_path` is read from there, and the outputs name the input by
    that relative name)."""
    args, written = plan_args(exe, mesh_path, out_json, height_mm, up, printer, gcode, threemf, orient, field, cut_base_mm, flatten_base_mm)
    proc = _run(args, timeout=timeout, cwd=cwd)
    return plan_result(args, proc.returncode, proc.stderr, written, proc.stdout)


#: A progress line of `--progress json` on stderr.
_PROGRESS_LINE = re.compile(r'^\{.*"stage"\s*:.*\}$')


class CliJob:
    """One run of the CLI in the background: `start` returns at once, `poll` never waits,
    `cancel` kills it. Its stdout and stderr go to files in `log_dir` (read a little on
    each poll: no pipe to fill up, no thread), and `--progress json` lines on stderr become
    `progress`. Knows nothing of what the command does; `wait` runs it to the end."""

    def __init__(self, args, cwd=None, log_dir=None):
        self.args = list(args)
        self.cwd = cwd
        self.log_dir = log_dir
        self.proc = None
        self.returncode = None
        #: The last progress line: {"stage": str, "done": int, "total": int}, or None.
        self.progress = None
        #: Every progress update, in order, as (stage, done, total).
        self.updates = []
        self.cancelled = False
        self._out = self._err = None
        self._read_at = 0
        self._paths = []
        self._pending = b""
        self._lines = []

    def start(self):
        name = os.path.basename(self.args[1]) if len(self.args) > 1 else "run"
        # The CLI writes through files of its own and the polls read through others: a
        # file object handed to the child shares its offset with it, so a poll's seek
        # would move where the CLI writes next and garble its lines.
        writers = []
        for what in ("out", "err"):
            fd, path = tempfile.mkstemp(prefix=f"wireplan-{name}-{what}-", dir=self.log_dir)
            writers.append(os.fdopen(fd, "wb"))
            self._paths.append(path)
        out_w, err_w = writers
        self._out, self._err = (open(p, "rb") for p in self._paths)
        try:
            self.proc = subprocess.Popen(self.args, stdin=subprocess.DEVNULL, stdout=out_w, stderr=err_w, cwd=self.cwd)
        except FileNotFoundError as e:
            self._close()
            raise CliError(f"wireplan executable not found: {self.args[0]}") from e
        except PermissionError as e:
            self._close()
            raise CliError(f"wireplan executable is not runnable: {self.args[0]} ({e.strerror})") from e
        except OSError as e:
            self._close()
            raise CliError(f"cannot run {self.args[0]}: {e}") from e
        finally:
            # The child holds its own copies.
            out_w.close()
            err_w.close()
        return self

    @property
    def running(self):
        return self.proc is not None and self.returncode is None

    def poll(self):
        """Reads what stderr gained since the last call; True once the process has ended
        (or was cancelled). Never waits for the process."""
        if self.proc is None:
            raise CliError("the wireplan job was not started")
        if self.returncode is None and not self.cancelled:
            rc = self.proc.poll()
            self._read_stderr()
            if rc is not None:
                self.returncode = rc
                self._read_stderr()
        return self.returncode is not None or self.cancelled

    def wait(self, timeout=None):
        """Runs the job to its end (blocking); raises CliError after `timeout` seconds."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired as e:
            self.cancel()
            raise CliError(f"{' '.join(self.args[:2])} took longer than {timeout} s") from e
        self.poll()
        return self

    def cancel(self):
        """Kills the process if it still runs and waits for it to be gone."""
        self.cancelled = True
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        if self.proc is not None and self.returncode is None:
            self.returncode = self.proc.poll()
        self._close()

    def _read_stderr(self):
        if self._err is None:
            return
        self._err.seek(self._read_at)
        data = self._err.read()
        self._read_at += len(data)
        data = self._pending + data
        *whole, self._pending = data.split(b"\n")
        for raw in whole:
            line = raw.decode("utf-8", "replace").rstrip("\r")
            if _PROGRESS_LINE.match(line):
                try:
                    p = json.loads(line)
                    update = (str(p["stage"]), int(p["done"]), int(p["total"]))
                except (ValueError, KeyError, TypeError):
                    self._lines.append(line)
                    continue
                self.progress = {"stage": update[0], "done": update[1], "total": update[2]}
                self.updates.append(update)
            else:
                self._lines.append(line)

    @property
    def stderr(self):
        """What the CLI wrote on stderr, without the progress lines."""
        tail = [self._pending.decode("utf-8", "replace")] if self._pending else []
        return "\n".join(self._lines + tail)

    @property
    def stdout(self):
        if self._out is None:
            return ""
        self._out.seek(0)
        return self._out.read().decode("utf-8", "replace")

    def _close(self):
        for f in (self._out, self._err):
            if f is not None:
                f.close()
        self._out = self._err = None
        for path in self._paths:
            try:
                os.remove(path)
            except OSError:
                pass
        self._paths = []

    def close(self):
        """Frees the files once the caller has read stdout and stderr."""
        self._close()


def run_compare(exe, mesh_path, height_mm=None, up="+z", printer=None, timeout=None, cut_base_mm=None, flatten_base_mm=None, cwd=None):
    """Runs `wireplan compare FILE --json` and returns its JSON."""
    args = compare_args(exe, mesh_path, height_mm, up, printer, cut_base_mm, flatten_base_mm)
    proc = _run(args, timeout=timeout, cwd=cwd)
    return compare_result(args, proc.returncode, proc.stdout, proc.stderr)


def compare_args(exe, mesh_path, height_mm=None, up="+z", printer=None, cut_base_mm=None, flatten_base_mm=None, graph_cache=None, graph_cache_mb=None):
    """The command line of `wireplan compare FILE --json` (with `--graph-cache` as in
    `plan_args`: the caller checks `capabilities().compare_graph_cache`)."""
    return [exe, "compare", *input_args(mesh_path, height_mm, up, printer, cut_base_mm, flatten_base_mm), "--json", *graph_cache_args(graph_cache, graph_cache_mb)]


def compare_result(args, returncode, stdout, stderr):
    """The JSON a finished `wireplan compare --json` printed; CliError when it failed."""
    if returncode != 0:
        raise CliError(_failure_message(args, returncode, stderr, stdout))
    try:
        return json.loads(stdout)
    except ValueError as e:
        raise CliError(f"wireplan compare --json printed no JSON: {e}") from e


def _failure_message(args, returncode, stderr, stdout=""):
    err = (stderr or "").strip() or (stdout or "").strip() or "(no output)"
    name = os.path.basename(args[0])
    sub = args[1] if len(args) > 1 else ""
    if returncode < 0:
        how = f"was killed by signal {-returncode}"
    else:
        how = f"failed (exit {returncode})"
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


#: The reason `wireplan plan` gives an edge whose connected component does not touch the
#: platform (schedule.rs, `Reason::OffPlatform`).
OFF_PLATFORM = "its component does not touch the platform"


def off_platform_parts(s):
    """How many connected parts of the plan's wireframe the CLI left unprinted because they
    do not touch the platform (edges with the off-platform reason, joined by vertices)."""
    edges = s.get("edges") or []
    off = [u["edge"] for u in s.get("unprinted") or [] if u.get("reason") == OFF_PLATFORM]
    parent = {}

    def find(v):
        while parent.setdefault(v, v) != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for e in off:
        a, b = edges[e]
        parent[find(a)] = find(b)
    return len({find(edges[e][0]) for e in off})


def unprinted_reasons_text(s, most=3):
    """The reasons edges are unprinted, the most frequent first, with their counts:
    "12 edges: in R: …; 3 edges: beyond the blocking cut …". Parts off the platform are
    left out (said on their own)."""
    counts = {}
    for u in s.get("unprinted") or []:
        r = str(u.get("reason") or "no reason given")
        # "needs edge 7 printed first": one reason whichever edge it waits for.
        r = re.sub(r"\bedge \d+", "another edge", r)
        if r != OFF_PLATFORM:
            counts[r] = counts.get(r, 0) + 1
    ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    parts = [f"{n} edge{'s' if n != 1 else ''}: {r}" for r, n in ranked[:most]]
    if len(ranked) > most:
        parts.append(f"{sum(n for _, n in ranked[most:])} more for other reasons")
    return "; ".join(parts)


#: The rows of `wireplan compare --json` the add-on shows, with their labels.
COMPARED = (("wireplan", "wireplan"), ("wireprint-style", "WirePrint-style"))


def comparison_figures(comparison):
    """The figures of `compare --json`'s rows for wireplan and the WirePrint-style slicing:
    a list of dicts (method, label, printed, edges, unprinted, strips, wire_mm, time_s),
    figures the row lacks left out. Empty when there are no such rows."""
    out = []
    rows = comparison.get("rows") if isinstance(comparison, dict) else None
    for method, label in COMPARED:
        row = next((r for r in rows or [] if isinstance(r, dict) and r.get("method") == method), None)
        if row is None:
            continue
        f = {"method": method, "label": label}
        for key in ("printed", "edges", "strips"):
            if isinstance(row.get(key), (int, float)):
                f[key] = int(row[key])
        if "printed" in f and "edges" in f:
            f["unprinted"] = f["edges"] - f["printed"]
        wire = (row.get("depiction") or {}).get("wire_length_mm")
        if isinstance(wire, (int, float)):
            f["wire_mm"] = float(wire)
        if isinstance(row.get("time_s"), (int, float)):
            f["time_s"] = float(row["time_s"])
        if len(f) > 2:
            out.append(f)
    return out


def figures_text(f):
    """One row of comparison figures as a phrase: "WirePrint-style: 323/350 edges printed
    (27 unprinted), 27 strips, wire 3393 mm, 14.2 min"."""
    parts = []
    if "printed" in f and "edges" in f:
        parts.append(f"{f['printed']}/{f['edges']} edges printed ({f['unprinted']} unprinted)")
    if "strips" in f:
        parts.append(f"{f['strips']} strips")
    if "wire_mm" in f:
        parts.append(f"wire {f['wire_mm']:.0f} mm")
    if "time_s" in f:
        parts.append(f"{f['time_s'] / 60:.1f} min")
    return f"{f['label']}: " + ", ".join(parts)


def input_warnings(s):
    """The CLI's warnings about its input (`warnings` in the schedule) as (report type,
    message, kind): problems are WARNING, the summaries of preparation steps asked for
    (`prep-*` kinds) INFO."""
    out = []
    for w in s.get("warnings") or []:
        if not isinstance(w, dict) or not w.get("message"):
            continue
        kind = str(w.get("kind") or "")
        out.append(("INFO" if kind.startswith("prep-") else "WARNING", str(w["message"]), kind))
    return out
