"""Test meshes built with bmesh (no files): quads only, so the plan's edges are the
object's edges."""

import bmesh
import bpy


def link(name, bm):
    mesh = bpy.data.meshes.new(name)
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def cube(name="cube", cuts=1):
    """A cube of side 2 with each face cut into (cuts + 1)² quads."""
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=2.0)
    if cuts:
        bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    return link(name, bm)


def dome(name="dome", n=6):
    """An n × n quad grid bent into a dome resting on z = 0 at its rim."""
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=n, y_segments=n, size=1.0)
    for v in bm.verts:
        v.co.z = max(0.0, 1.2 - v.co.x ** 2 - v.co.y ** 2) * 0.6
    return link(name, bm)


def cube_with_blind_hole(name="hole", n=4, hole=1, depth=2):
    """A cube of n³ unit voxels with a blind square hole of hole² voxels, depth deep, in the
    middle of its top face (the paper's Figure 11): stuck when printed upright."""
    lo = (n - hole) // 2
    solid = {
        (x, y, z)
        for x in range(n)
        for y in range(n)
        for z in range(n)
        if not (lo <= x < lo + hole and lo <= y < lo + hole and z >= n - depth)
    }
    bm = bmesh.new()
    verts = {}

    def vert(p):
        if p not in verts:
            verts[p] = bm.verts.new(p)
        return verts[p]

    for cell in sorted(solid):
        for axis in range(3):
            for side in (-1, 1):
                nb = list(cell)
                nb[axis] += side
                if tuple(nb) in solid:
                    continue
                corner = list(cell)
                if side > 0:
                    corner[axis] += 1
                u, v = [(1, 2), (2, 0), (0, 1)][axis]
                quad = []
                for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    p = list(corner)
                    p[u] += du
                    p[v] += dv
                    quad.append(vert(tuple(float(c) for c in p)))
                if side < 0:
                    quad.reverse()
                bm.faces.new(quad)
    return link(name, bm)
