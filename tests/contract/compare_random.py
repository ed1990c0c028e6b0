#!/usr/bin/env python3
"""Compare `wireplan check` with check_plan.py on random small schedules, step by step.

A manual tool, not run by the test suite. Each plan has 8 random strands (1 to 12 mm, in a
20 mm box at one of three heights) printed in random directions with random orientations
(tilt up to 75 degrees); every vertex counts as supported (platform tolerance 1000 mm), so
only the collision verdicts differ. For each step it compares: collides with the platform,
with itself, and with how many earlier strands. Every disagreement is then measured by
dense sampling against the *unforgiven* nozzle: a signed depth in mm (positive inside the
nozzle beyond the tip clearance), so that one can see whether it is grazing contact or a
real error of one checker.

usage: compare_random.py WIREPLAN_BINARY [N_PLANS] [-- extra check_plan.py flags]
       e.g. compare_random.py target/debug/wireplan 800 -- --margin 0 --step 0.02
Needs numpy.
"""
import collections
import copy
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
CHECK_PLAN = os.path.join(HERE, "check_plan.py")


def rand_dir(rng, max_tilt):
    while True:
        v = np.array([rng.uniform(-1, 1) for _ in range(3)])
        n = np.linalg.norm(v)
        if 0.1 < n <= 1 and math.degrees(math.acos(max(-1.0, min(1.0, v[2] / n)))) <= max_tilt:
            return (v / n).tolist()


def random_plan(seed, printer):
    rng = random.Random(seed)
    z0 = [0.0, 3.0, 20.0][seed % 3]
    vertices, edges, steps = [], [], []
    for k in range(8):
        a = [rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(z0, z0 + 20)]
        d = rand_dir(rng, 180)
        length = rng.uniform(1, 12)
        b = [a[i] + length * d[i] for i in range(3)]
        b[2] = max(b[2], 0.0)
        vertices += [a, b]
        edges.append([2 * k, 2 * k + 1])
        fr, to = (2 * k, 2 * k + 1) if rng.random() < 0.5 else (2 * k + 1, 2 * k)
        steps.append({"edge": k, "from": fr, "to": to, "orientation": rand_dir(rng, 75), "strip": k,
                      "platform": {"b_deg": 0.0, "c_deg": 0.0}})
    return {"format": "wireplan-schedule", "version": 1, "units": "mm", "status": "complete",
            "printer": printer, "vertices": vertices, "edges": edges, "faces": [], "steps": steps,
            "unprinted": [], "stats": {}}


def blank():
    return collections.defaultdict(lambda: {"edge": 0, "self": False, "platform": False})


def run_ours(binary, path):
    report = json.loads(subprocess.run([binary, "check", "--json", path], capture_output=True, text=True).stdout)
    per = blank()
    for v in report["violations"]:
        kind = {"collision_edge": "edge", "collision_self": "self", "collision_platform": "platform"}.get(v["kind"])
        if kind == "edge":
            per[v["step"]]["edge"] += 1
        elif kind:
            per[v["step"]][kind] = True
    return per


def run_theirs(path, extra):
    out = subprocess.run([sys.executable, CHECK_PLAN, path, "--platform-tol", "1000"] + extra,
                         capture_output=True, text=True).stdout
    per = blank()
    for line in out.splitlines():
        if m := re.match(r"error: step (\d+): edge \d+ collides with (\d+) printed", line):
            per[int(m.group(1))]["edge"] = int(m.group(2))
        elif m := re.match(r"error: step (\d+): edge \d+ collides with itself", line):
            per[int(m.group(1))]["self"] = True
        elif m := re.match(r"error: step (\d+): edge \d+ nozzle goes below", line):
            per[int(m.group(1))]["platform"] = True
    return per


def depth(Y, w, n):
    """Signed depth (mm, 1-Lipschitz) of points Y in the unforgiven nozzle beyond the clearance."""
    al = math.radians(n["cone_half_angle_deg"])
    L, R, H, c = n["cone_length_mm"], n["head_radius_mm"], n["head_height_mm"], n["tip_clearance_mm"]
    a = Y @ w
    r = np.linalg.norm(Y - a[..., None] * w, axis=-1)
    cone = np.minimum(np.minimum(a, L - a), a * math.sin(al) - r * math.cos(al))
    head = np.minimum(np.minimum(a - L, L + H - a), R - r)
    return np.minimum(np.maximum(cone, head), np.linalg.norm(Y, axis=-1) - c)


def pair_depth(p, q, b0, b1, w, n, k=1200):
    u = np.linspace(0, 1, k)[:, None, None]
    s = np.linspace(0, 1, k)[None, :, None]
    return float(depth((b0 - p) + u * (b1 - b0) + s * (p - q), w, n).max())


def main():
    args = sys.argv[1:]
    extra = args[args.index("--") + 1:] if "--" in args else []
    args = args[:args.index("--")] if "--" in args else args
    binary, n_plans = args[0], int(args[1]) if len(args) > 1 else 200
    printer = tomllib.loads(subprocess.run([binary, "printer", "--default"], capture_output=True, text=True).stdout)
    printer["platform_tolerance_mm"] = 1000.0
    tmp = tempfile.mkdtemp(prefix="wireplan-compare-")
    totals, disagreements = collections.Counter(), []
    for seed in range(n_plans):
        plan = random_plan(seed, printer)
        path = os.path.join(tmp, f"plan{seed}.json")
        json.dump(plan, open(path, "w"))
        ours, theirs = run_ours(binary, path), run_theirs(path, extra)
        for i, st in enumerate(plan["steps"]):
            for kind in ("edge", "self", "platform"):
                totals[(kind, bool(ours[i][kind]))] += 1
                if ours[i][kind] != theirs[i][kind]:
                    disagreements.append((seed, i, kind, ours[i][kind], theirs[i][kind], plan))
    print("steps by kind and our verdict:", dict(totals))
    print(len(disagreements), "disagreements")
    for seed, i, kind, a, b, plan in disagreements:
        V, n, st = np.array(plan["vertices"]), plan["printer"]["nozzle"], plan["steps"][i]
        p, q, w = V[st["from"]], V[st["to"]], np.array(st["orientation"])
        if kind == "edge":
            # Find the earlier strand they disagree on: re-check each pair alone.
            for j in range(i):
                sub = copy.deepcopy(plan)
                sub["steps"] = [plan["steps"][j], st]
                path = os.path.join(tmp, "pair.json")
                json.dump(sub, open(path, "w"))
                mine, other = bool(run_ours(binary, path)[1]["edge"]), bool(run_theirs(path, extra)[1]["edge"])
                if mine != other:
                    sj = plan["steps"][j]
                    d = pair_depth(p, q, V[sj["from"]], V[sj["to"]], w, n)
                    print(f"plan {seed} step {i} vs step {j}: wireplan {mine}, check_plan.py {other}; "
                          f"sampled depth in the true nozzle {d:+.4f} mm")
        elif kind == "self":
            u = np.linspace(0, 1, 20000)[:, None]
            print(f"plan {seed} step {i} self: wireplan {a}, check_plan.py {b}; depth {float(depth(u * (p - q), w, n).max()):+.4f} mm")
        else:
            print(f"plan {seed} step {i} platform: wireplan {a}, check_plan.py {b} (tilt {math.degrees(math.acos(w[2])):.2f} deg)")


if __name__ == "__main__":
    main()
