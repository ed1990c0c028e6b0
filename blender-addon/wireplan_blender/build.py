"""Builds the result object from a schedule the CLI wrote: a mesh of edges with the print
order as attributes, a colour ramp by order and a Geometry Nodes reveal driven by the
scene frame. Decides nothing about the print: every number comes from the schedule.
"""

import bpy
from mathutils import Matrix, Vector

from . import cli

REVEAL_GROUP = "wireplan reveal"
REVEAL_VERSION = 2
#: Bands of the order ramp for Solid view: the tubes of band k get the material
#: `wireplan band k+1/N`, the order material with the band's colour as its viewport
#: display colour (Solid view colours by material; renders still use the smooth ramp).
BANDS = 8
#: The point-domain copy of the order ramp, the mesh's active colour attribute.
VERTEX_COLOUR = "order_color_vertex"
#: Colour of edges the plan leaves unprinted (distinct from every colour of the ramp).
UNPRINTED_COLOUR = (1.0, 0.0, 0.0, 1.0)
#: Colour stops of the order ramp (viridis-like: first printed dark purple, last yellow).
RAMP = (
    (0.0, (0.267, 0.005, 0.329)),
    (0.25, (0.229, 0.322, 0.546)),
    (0.5, (0.128, 0.567, 0.551)),
    (0.75, (0.369, 0.789, 0.383)),
    (1.0, (0.993, 0.906, 0.144)),
)


class Created:
    """Every datablock made for one run, so a failure can take them all away again."""

    def __init__(self):
        self.items = []

    def add(self, idblock):
        self.items.append(idblock)
        return idblock

    def discard(self):
        """Removes every datablock made, newest first; ones already gone are skipped."""
        collections = {
            bpy.types.Object: bpy.data.objects,
            bpy.types.Mesh: bpy.data.meshes,
            bpy.types.Material: bpy.data.materials,
            bpy.types.NodeTree: bpy.data.node_groups,
        }
        for idblock in reversed(self.items):
            try:
                for cls, coll in collections.items():
                    if isinstance(idblock, cls):
                        coll.remove(idblock)
                        break
            except ReferenceError:
                pass
        self.items.clear()


def printing_to_input(placement):
    """The matrix taking printing-frame points (mm) back to the input file's frame.

    The CLI places a point p as p' = R·p·scale + t (`placement.rotation` row-major), so
    p = Rᵀ·(p' − t) / scale. Returns None when the plan carries no usable placement.
    """
    try:
        rows = placement["rotation"]
        scale = float(placement["scale"])
        t = Vector(placement["translation"])
        r = Matrix([list(map(float, row)) for row in rows])
    except (KeyError, TypeError, ValueError):
        return None
    if len(rows) != 3 or any(len(row) != 3 for row in rows) or len(t) != 3 or not scale > 0.0:
        return None
    inv = r.transposed().to_4x4() @ Matrix.Diagonal((1.0 / scale,) * 3 + (1.0,)) @ Matrix.Translation(-t)
    return inv


def ramp_colour(t):
    """The colour of the ramp at t in [0, 1], RGBA."""
    t = min(1.0, max(0.0, t))
    for (t0, c0), (t1, c1) in zip(RAMP, RAMP[1:]):
        if t <= t1:
            w = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
            return tuple(a + (b - a) * w for a, b in zip(c0, c1)) + (1.0,)
    return RAMP[-1][1] + (1.0,)


def edge_orders(schedule):
    """(print_order, strip) per edge: the step index and strip, -1 for unprinted edges."""
    ne = len(schedule["edges"])
    order = [-1] * ne
    strip = [-1] * ne
    for k, step in enumerate(schedule.get("steps") or []):
        order[step["edge"]] = k
        strip[step["edge"]] = int(step.get("strip", -1))
    return order, strip


def wire_mesh(name, schedule, to_object, created):
    """A mesh with the schedule's vertices (mapped by `to_object`) and edges, in edge order,
    carrying `print_order`, `strip`, `unprinted` and `order_color` on the edge domain."""
    verts = [to_object @ Vector(v) for v in schedule["vertices"]]
    edges = schedule["edges"]
    mesh = created.add(bpy.data.meshes.new(name))
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", [c for v in verts for c in v])
    mesh.edges.add(len(edges))
    mesh.edges.foreach_set("vertices", [i for e in edges for i in e])
    mesh.update()
    if len(mesh.edges) != len(edges):
        raise RuntimeError(f"mesh has {len(mesh.edges)} edges, the plan {len(edges)}")

    order, strip = edge_orders(schedule)
    printed = max(1, len(schedule.get("steps") or []))
    unprinted = [o < 0 for o in order]
    colours = []
    for o in order:
        colours.extend(UNPRINTED_COLOUR if o < 0 else ramp_colour(o / max(1, printed - 1)))
    mesh.attributes.new("print_order", "INT", "EDGE").data.foreach_set("value", order)
    mesh.attributes.new("strip", "INT", "EDGE").data.foreach_set("value", strip)
    mesh.attributes.new("unprinted", "BOOLEAN", "EDGE").data.foreach_set("value", unprinted)
    bands = [-1 if o < 0 else min(BANDS - 1, o * BANDS // printed) for o in order]
    mesh.attributes.new("order_band", "INT", "EDGE").data.foreach_set("value", bands)
    mesh.attributes.new("order_color", "FLOAT_COLOR", "EDGE").data.foreach_set("color", colours)
    vertex_colour_attribute(mesh, order, colours)
    return mesh


def vertex_colour_attribute(mesh, order, colours):
    """`order_color_vertex`, the order ramp on the point domain, made the active and the
    render colour attribute, so Solid view (Viewport Shading ▸ Color ▸ Attribute) and
    Workbench show the ramp. Colour attributes live on points or corners only, so each
    vertex takes the colour of the first printed edge at it (unprinted edges' red when it
    has no printed edge)."""
    nv = len(mesh.vertices)
    first = [None] * nv
    for i, e in enumerate(mesh.edges):
        for v in e.vertices:
            k = first[v]
            o = order[i]
            if k is None or (o >= 0 and (order[k] < 0 or o < order[k])):
                first[v] = i
    flat = []
    for k in first:
        flat.extend(colours[4 * k : 4 * k + 4] if k is not None else UNPRINTED_COLOUR)
    attr = mesh.color_attributes.new(VERTEX_COLOUR, "FLOAT_COLOR", "POINT")
    attr.data.foreach_set("color", flat)
    mesh.color_attributes.active_color = attr
    mesh.color_attributes.render_color_index = mesh.color_attributes.active_color_index


def is_order_material(mat):
    """Whether `mat` is a material order_material made (kept across re-plans)."""
    if mat is None or mat.node_tree is None:
        return False
    return any(n.type == "ATTRIBUTE" and n.attribute_name == "order_color" for n in mat.node_tree.nodes)


def previous_result(name, role):
    """The result object `name` an earlier run made (for `role`), to be replaced; None when
    there is none or the object of that name is not one of ours."""
    obj = bpy.data.objects.get(name)
    if obj is None or obj.type != "MESH" or "wireplan_status" not in obj:
        return None
    if obj.get("wireplan_role", "plan") != role:
        return None
    return obj


def replace_previous(old, new, name):
    """Puts `new` in the place of the earlier result `old`: `old` (and its mesh, when nothing
    else uses it) is removed, and `new` and its mesh take the name `name`."""
    if old is not None:
        old_mesh = old.data
        bpy.data.objects.remove(old)
        if old_mesh is not None and old_mesh.users == 0:
            bpy.data.meshes.remove(old_mesh)
    new.name = name
    new.data.name = name


def order_material(name, created):
    """A material that colours by the `order_color` attribute (base colour and emission)."""
    mat = created.add(bpy.data.materials.new(name))
    if mat.node_tree is None:  # Blender < 5.0 makes node trees on request
        mat.use_nodes = True
    # Solid view colours by this: the order material is left only on unprinted tubes (the
    # bands take the rest, see reveal_group), so red.
    mat.diffuse_color = UNPRINTED_COLOUR
    nodes = mat.node_tree.nodes
    bsdf = next((n for n in nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is None:
        bsdf = nodes.new("ShaderNodeBsdfPrincipled")
        out = next((n for n in nodes if n.type == "OUTPUT_MATERIAL"), None) or nodes.new("ShaderNodeOutputMaterial")
        mat.node_tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_type = "GEOMETRY"
    attr.attribute_name = "order_color"
    attr.location = (bsdf.location.x - 300, bsdf.location.y)
    mat.node_tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    for socket_name in ("Emission Color", "Emission"):
        if socket_name in bsdf.inputs:
            mat.node_tree.links.new(attr.outputs["Color"], bsdf.inputs[socket_name])
            break
    if "Emission Strength" in bsdf.inputs:
        bsdf.inputs["Emission Strength"].default_value = 0.5
    return mat


def band_materials(created):
    """The materials of the ramp's bands (shared between results, made once)."""
    mats = []
    for k in range(BANDS):
        name = f"wireplan band {k + 1}/{BANDS}"
        mat = bpy.data.materials.get(name)
        if mat is None or not is_order_material(mat) or mat.get("wireplan_band") != k:
            mat = order_material(name, created)
            mat["wireplan_band"] = k
        mat.diffuse_color = ramp_colour((k + 0.5) / BANDS)
        mats.append(mat)
    return mats


def assign_band_materials(ng, created):
    for k, mat in enumerate(band_materials(created)):
        node = ng.nodes.get(f"band {k + 1}")
        if node is not None:
            node.inputs["Material"].default_value = mat


def reveal_group(created):
    """The Geometry Nodes group that plays the print: it deletes the edges whose
    `print_order` is at least (frame − Start Frame + 1) × Edges per Frame, optionally turns
    the rest into tubes, and sets the material. Shared between results; made once."""
    ng = bpy.data.node_groups.get(REVEAL_GROUP)
    if ng is not None and ng.bl_idname == "GeometryNodeTree" and ng.get("wireplan_reveal_version") == REVEAL_VERSION:
        assign_band_materials(ng, created)
        return ng
    ng = created.add(bpy.data.node_groups.new(REVEAL_GROUP, "GeometryNodeTree"))
    ng["wireplan_reveal_version"] = REVEAL_VERSION
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    io = ng.interface
    io.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    start = io.new_socket("Start Frame", in_out="INPUT", socket_type="NodeSocketFloat")
    start.default_value = 1.0
    rate = io.new_socket("Edges per Frame", in_out="INPUT", socket_type="NodeSocketFloat")
    rate.default_value = 1.0
    rate.min_value = 0.0
    show = io.new_socket("Show Unprinted", in_out="INPUT", socket_type="NodeSocketBool")
    show.default_value = True
    tubes = io.new_socket("Tubes", in_out="INPUT", socket_type="NodeSocketBool")
    tubes.default_value = False
    radius = io.new_socket("Tube Radius", in_out="INPUT", socket_type="NodeSocketFloat")
    radius.default_value = 0.4
    radius.min_value = 0.0
    io.new_socket("Material", in_out="INPUT", socket_type="NodeSocketMaterial")
    io.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")

    n, link = ng.nodes, ng.links.new
    gin = n.new("NodeGroupInput")
    gin.location = (-900, 0)
    gout = n.new("NodeGroupOutput")
    gout.location = (900, 0)
    time = n.new("GeometryNodeInputSceneTime")
    time.location = (-900, 300)

    since = n.new("ShaderNodeMath")
    since.operation = "SUBTRACT"
    link(time.outputs["Frame"], since.inputs[0])
    link(gin.outputs["Start Frame"], since.inputs[1])
    plus_one = n.new("ShaderNodeMath")
    plus_one.operation = "ADD"
    link(since.outputs[0], plus_one.inputs[0])
    plus_one.inputs[1].default_value = 1.0
    visible = n.new("ShaderNodeMath")
    visible.operation = "MULTIPLY"
    link(plus_one.outputs[0], visible.inputs[0])
    link(gin.outputs["Edges per Frame"], visible.inputs[1])

    order = n.new("GeometryNodeInputNamedAttribute")
    order.data_type = "FLOAT"
    order.inputs["Name"].default_value = "print_order"
    future = n.new("FunctionNodeCompare")
    future.data_type = "FLOAT"
    future.operation = "GREATER_EQUAL"
    link(order.outputs["Attribute"], future.inputs["A"])
    link(visible.outputs[0], future.inputs["B"])

    unprinted = n.new("GeometryNodeInputNamedAttribute")
    unprinted.data_type = "BOOLEAN"
    unprinted.inputs["Name"].default_value = "unprinted"
    hidden = n.new("FunctionNodeBooleanMath")
    hidden.operation = "NIMPLY"  # unprinted and not shown
    link(unprinted.outputs["Attribute"], hidden.inputs[0])
    link(gin.outputs["Show Unprinted"], hidden.inputs[1])
    drop = n.new("FunctionNodeBooleanMath")
    drop.operation = "OR"
    link(future.outputs["Result"], drop.inputs[0])
    link(hidden.outputs[0], drop.inputs[1])

    delete = n.new("GeometryNodeDeleteGeometry")
    delete.domain = "EDGE"
    link(gin.outputs["Geometry"], delete.inputs["Geometry"])
    link(drop.outputs[0], delete.inputs["Selection"])

    to_curve = n.new("GeometryNodeMeshToCurve")
    link(delete.outputs["Geometry"], to_curve.inputs["Mesh"])
    circle = n.new("GeometryNodeCurvePrimitiveCircle")
    circle.inputs["Resolution"].default_value = 6
    link(gin.outputs["Tube Radius"], circle.inputs["Radius"])
    to_mesh = n.new("GeometryNodeCurveToMesh")
    link(to_curve.outputs["Curve"], to_mesh.inputs["Curve"])
    link(circle.outputs["Curve"], to_mesh.inputs["Profile Curve"])
    switch = n.new("GeometryNodeSwitch")
    if hasattr(switch, "input_type"):
        switch.input_type = "GEOMETRY"
    link(gin.outputs["Tubes"], switch.inputs["Switch"])
    link(delete.outputs["Geometry"], switch.inputs["False"])
    link(to_mesh.outputs["Mesh"], switch.inputs["True"])

    set_mat = n.new("GeometryNodeSetMaterial")
    link(switch.outputs[0], set_mat.inputs["Geometry"])
    link(gin.outputs["Material"], set_mat.inputs["Material"])
    # Solid view: band k's faces take band k's material (the band read on the faces is
    # the mean of their points'; faces between two bands keep the order material).
    band = n.new("GeometryNodeInputNamedAttribute")
    band.data_type = "FLOAT"
    band.inputs["Name"].default_value = "order_band"
    band.location = (500, -300)
    last = set_mat
    for k in range(BANDS):
        is_k = n.new("ShaderNodeMath")
        is_k.operation = "COMPARE"
        link(band.outputs["Attribute"], is_k.inputs[0])
        is_k.inputs[1].default_value = float(k)
        is_k.inputs[2].default_value = 0.5
        is_k.location = (600 + 40 * k, -300 - 40 * k)
        sm = n.new("GeometryNodeSetMaterial")
        sm.name = f"band {k + 1}"
        sm.location = (600 + 40 * k, 200 - 40 * k)
        link(last.outputs["Geometry"], sm.inputs["Geometry"])
        link(is_k.outputs[0], sm.inputs["Selection"])
        last = sm
    link(last.outputs["Geometry"], gout.inputs[0])
    gout.location = (1100, 0)
    assign_band_materials(ng, created)

    for i, node in enumerate([since, plus_one, visible, order, future, unprinted, hidden, drop, delete, to_curve, circle, to_mesh, switch, set_mat]):
        node.location = (-600 + 110 * i, 250 - 60 * (i % 5))
    return ng


def set_modifier_input(mod, name, value):
    for item in mod.node_group.interface.items_tree:
        if getattr(item, "in_out", None) == "INPUT" and item.name == name:
            mod[item.identifier] = value
            return
    raise KeyError(name)


def reveal_modifier(obj, material, frame_start, edges_per_frame, tubes, tube_radius, created):
    """Adds the reveal to `obj` as a Geometry Nodes modifier named `wireplan reveal`."""
    mod = obj.modifiers.new("wireplan reveal", "NODES")
    mod.node_group = reveal_group(created)
    set_modifier_input(mod, "Start Frame", float(frame_start))
    set_modifier_input(mod, "Edges per Frame", float(edges_per_frame))
    set_modifier_input(mod, "Tubes", bool(tubes))
    set_modifier_input(mod, "Tube Radius", float(tube_radius))
    set_modifier_input(mod, "Material", material)
    return mod


def select_edges(obj, edges):
    """Selects exactly `edges` (and their vertices) of `obj`'s mesh."""
    mesh = obj.data
    chosen = set(edges)
    edge_sel = [i in chosen for i in range(len(mesh.edges))]
    vert_sel = [False] * len(mesh.vertices)
    for i in chosen:
        a, b = mesh.edges[i].vertices
        vert_sel[a] = vert_sel[b] = True
    mesh.vertices.foreach_set("select", vert_sel)
    mesh.edges.foreach_set("select", edge_sel)
    mesh.update()


def wire_radius_mm(schedule):
    """Half the wire diameter of the schedule's printer profile, mm (0.4 when not given)."""
    try:
        d = float(schedule["printer"]["gcode"]["wire_diameter_mm"])
    except (KeyError, TypeError, ValueError):
        return 0.4
    return d / 2 if d > 0 else 0.4


def build_result(context, name, schedule, source, collection, created, world_offset=None, tubes=True, material=None):
    """The result object for `schedule`, placed back over `source`.

    The schedule's vertices are in the printing frame; `placement` maps the exported
    (world-space) OBJ into it, so its inverse followed by the inverse of `source`'s world
    matrix gives object-local coordinates, and the result takes `source`'s world matrix
    (moved by `world_offset` when given). `material`, when given, is reused instead of a
    new order material (a re-plan keeps the material of the result it replaces). Returns
    (object, notes).
    """
    notes = []
    back = printing_to_input(schedule.get("placement") or {})
    if back is None:
        notes.append("the plan has no placement; the wireframe is left in the printing frame (mm)")
        back = Matrix.Identity(4)
    world = source.matrix_world.copy()
    try:
        to_object = world.inverted() @ back
    except ValueError:
        notes.append(f"{source.name} has a singular transform; the wireframe is placed in world space")
        world = Matrix.Identity(4)
        to_object = back

    mesh = wire_mesh(name, schedule, to_object, created)
    obj = created.add(bpy.data.objects.new(name, mesh))
    collection.objects.link(obj)
    if world_offset is not None:
        world = Matrix.Translation(world_offset) @ world
    obj.matrix_world = world

    mat = material if is_order_material(material) else order_material(f"{name} order", created)
    mesh.materials.append(mat)
    scene = context.scene
    frames = max(1, scene.frame_end - scene.frame_start + 1)
    printed = len(schedule.get("steps") or [])
    placement = schedule.get("placement") or {}
    scale = float(placement.get("scale") or 1.0)
    # Tubes as wide as the wire in the printing frame, in the object's units.
    radius = wire_radius_mm(schedule) / (scale if scale > 0 else 1.0)
    reveal_modifier(obj, mat, scene.frame_start, max(printed, 1) / frames, tubes, radius, created)

    f = schedule_figures(schedule)
    obj["wireplan_status"] = f["status"] or ""
    obj["wireplan_printed"] = f["printed"]
    obj["wireplan_edges"] = f["edges"]
    obj["wireplan_strips"] = f["strips"]
    obj["wireplan_total_rotation_deg"] = f["total_rotation_deg"]
    obj["wireplan_source"] = source.name
    obj["wireplan_role"] = "plan"
    return obj, notes


def schedule_figures(schedule):
    return cli.summary(schedule)
