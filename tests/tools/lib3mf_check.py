#!/usr/bin/env python3
"""Opens a 3MF with lib3mf (PyPI `lib3mf`) in strict mode and prints what it read as JSON:
reader warnings, per mesh object the vertex, triangle, beam and beamset counts with each
beamset's name and references, model metadata, and attachments (the embedded wireplan
schedule is registered as a relationship to read). Exits 1 when lib3mf refuses the file
or warns, 2 when lib3mf is missing. Used by tests/outputs.rs.

usage: lib3mf_check.py FILE.3mf
"""
import json
import sys

SCHEDULE_REL = "https://wireplan.dev/3mf/2026/schedule"


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        import lib3mf
    except ImportError as e:
        print(f"lib3mf is not installed for {sys.executable}: {e}", file=sys.stderr)
        return 2
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.AddRelationToRead(SCHEDULE_REL)
    out = {"library": ".".join(str(x) for x in wrapper.GetLibraryVersion()[:3])}
    try:
        reader.ReadFromFile(sys.argv[1])
    except Exception as e:  # lib3mf raises ELib3MFException
        out["error"] = str(e)
    out["warnings"] = []
    for i in range(reader.GetWarningCount()):
        message, code = reader.GetWarning(i)
        out["warnings"].append({"code": code, "message": message})
    objects = []
    if "error" not in out:
        it = model.GetMeshObjects()
        while it.MoveNext():
            obj = it.GetCurrentMeshObject()
            lattice = obj.BeamLattice()
            sets = []
            for k in range(lattice.GetBeamSetCount()):
                bs = lattice.GetBeamSet(k)
                sets.append({"name": bs.GetName(), "identifier": bs.GetIdentifier(), "refs": list(bs.GetReferences())})
            objects.append({
                "vertices": obj.GetVertexCount(),
                "triangles": obj.GetTriangleCount(),
                "beams": lattice.GetBeamCount(),
                "beamsets": lattice.GetBeamSetCount(),
                "beamset_list": sets,
                "manifold": obj.IsValid(),
            })
        meta = {}
        group = model.GetMetaDataGroup()
        for i in range(group.GetMetaDataCount()):
            md = group.GetMetaData(i)
            key = (md.GetNameSpace() + ":" if md.GetNameSpace() else "") + md.GetName()
            meta[key] = md.GetValue()
        out["metadata"] = meta
        atts = []
        for i in range(model.GetAttachmentCount()):
            a = model.GetAttachment(i)
            atts.append({"path": a.GetPath(), "relationship": a.GetRelationShipType(), "bytes": a.GetStreamSize()})
        out["attachments"] = atts
    out["objects"] = objects
    print(json.dumps(out, indent=1, sort_keys=True))
    return 1 if "error" in out or out["warnings"] else 0


if __name__ == "__main__":
    sys.exit(main())
