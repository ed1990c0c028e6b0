"""The oracle of wireplan's stiffness analysis: builds a linear 3D frame in OpenSeesPy and
prints its nodal translations under each load case.

Reads one JSON document on stdin:
  {"nodes": [[x, y, z], ...], "fixed": [bool, ...], "elements": [[i, j], ...],
   "E": MPa, "G": MPa, "A": mm^2, "Iy": mm^4, "Iz": mm^4, "J": mm^4,
   "cases": [[[node, fx, fy, fz], ...], ...]}
and prints {"translations": [[[ux, uy, uz] per node] per case]} on stdout.

Every element is an elasticBeamColumn with a Linear geometric transformation whose vecxz
is the global axis least aligned with the element; fixed nodes are clamped in six degrees
of freedom; loads are nodal forces. Nothing of wireplan is imported.
"""

import json
import sys

import openseespy.opensees as ops


def main():
    doc = json.load(sys.stdin)
    nodes = doc["nodes"]
    out = []
    for case in doc["cases"]:
        ops.wipe()
        ops.model("basic", "-ndm", 3, "-ndf", 6)
        used = set()
        for i, j in doc["elements"]:
            used.add(i)
            used.add(j)
        for n in sorted(used):
            x, y, z = nodes[n]
            ops.node(n + 1, float(x), float(y), float(z))
            if doc["fixed"][n]:
                ops.fix(n + 1, 1, 1, 1, 1, 1, 1)
        for t, (i, j) in enumerate(doc["elements"]):
            d = [nodes[j][k] - nodes[i][k] for k in range(3)]
            k = min(range(3), key=lambda c: abs(d[c]))
            vecxz = [0.0, 0.0, 0.0]
            vecxz[k] = 1.0
            ops.geomTransf("Linear", t + 1, *vecxz)
            ops.element("elasticBeamColumn", t + 1, i + 1, j + 1, doc["A"], doc["E"], doc["G"], doc["J"], doc["Iy"], doc["Iz"], t + 1)
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        for n, fx, fy, fz in case:
            ops.load(int(n) + 1, float(fx), float(fy), float(fz), 0.0, 0.0, 0.0)
        ops.system("UmfPack")
        ops.numberer("RCM")
        ops.constraints("Plain")
        ops.integrator("LoadControl", 1.0)
        ops.algorithm("Linear")
        ops.analysis("Static")
        if ops.analyze(1) != 0:
            print(json.dumps({"error": "OpenSees analysis failed"}))
            sys.exit(1)
        tr = []
        for n in range(len(nodes)):
            if n in used:
                tr.append([ops.nodeDisp(n + 1, c) for c in (1, 2, 3)])
            else:
                tr.append([0.0, 0.0, 0.0])
        out.append(tr)
    print(json.dumps({"translations": out}))


if __name__ == "__main__":
    main()
