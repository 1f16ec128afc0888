# hbtoon_blender.py: builds HBToon materials and toonkit scenes in Blender 3.4 (EEVEE).
# Part of toonkit. toonkit's exporter writes a script that is TOONKIT_DATA_BASE64 (the scene or
# the material library, as base64 of UTF-8 JSON: data, never source) followed by this file; run it as
#     blender -b --factory-startup -P SCRIPT.py -- -o IMAGE.png     render the scene
#     blender -b --factory-startup -P SCRIPT.py -- --save FILE.blend save it for artists
#     (no arguments, or from Blender's Text Editor)                   only build it
#
# The HBToon model (Unity's "Custom/HBToon", docs/hbtoon-model.md in toonkit) is one node
# group, "HBToon", whose inputs are the shader's properties under their Unity names. It
# computes the toon colour with node math on the Geometry node's Normal and Incoming and
# feeds an Emission shader. Received shadows come from EEVEE itself: Shader to RGB of a
# white Diffuse BSDF under the sun reads (N.L / pi) x shadow, which gives the shadow factor.
# Colour management is "Raw": the written numbers are the model's (Unity's Gamma space).
# An albedo texture (_MainTex) is read from the mesh's TEXCOORD_n UV map by Image Texture
# nodes (Non-Color), bilinear between texel centres and wrapped per axis in node math,
# feeding the group's _MainTex input, which multiplies _Color in the lit/shadowed diffuse
# term only.

import base64
import json
import math
import os
import sys

import bpy
import mathutils

GROUP_NAME = "HBToon"
# Blender keeps at most 63 bytes of an ID's name (MAX_ID_NAME 66 less the type code and NUL).
MAX_ID_NAME_BYTES = 63
SMOOTHSTEP_NAME = "HBToon Smoothstep"
# The point attribute that holds HBToon's shading normal: world space, normalised per vertex.
SHADING_NORMAL = "hbtoon_shading_normal"

TOONKIT_DATA = json.loads(base64.b64decode(TOONKIT_DATA_BASE64).decode("utf-8"))
# (Unity name, kind, default, min, max, description), the shader's surface properties in
# its order: toonkit writes them into the data ("parameters") from its parameter table.
PARAMS = [tuple(row) for row in TOONKIT_DATA["parameters"]]


def id_name(name, suffix=""):
    """`name` + `suffix` cut to what Blender keeps, at a UTF-8 boundary (NUL, which Blender
    cannot store, as U+FFFD). set_name() keeps the whole name as a custom property."""
    room = MAX_ID_NAME_BYTES - len(suffix.encode("utf-8"))
    return clean(name).encode("utf-8")[:room].decode("utf-8", "ignore") + suffix


def clean(text):
    return text.replace("\0", "\ufffd")


def set_name(idblock, name):
    """Records the input's whole name on a Blender ID named id_name(name, ...)."""
    idblock["toonkit_name"] = clean(name)
    return idblock


# --- node helpers -------------------------------------------------------------------------
class Builder:
    """Adds nodes to a tree and wires them; inputs are sockets or constants."""

    def __init__(self, tree):
        self.tree = tree
        self.x = 0

    def node(self, kind, **props):
        n = self.tree.nodes.new(kind)
        for k, v in props.items():
            setattr(n, k, v)
        n.location = (self.x, -len(self.tree.nodes) * 30 % 1200)
        self.x += 40
        return n

    def feed(self, socket, value):
        if isinstance(value, bpy.types.NodeSocket):
            self.tree.links.new(value, socket)
        else:
            socket.default_value = value

    def math(self, op, a, b=0.0, clamp=False):
        n = self.node("ShaderNodeMath", operation=op, use_clamp=clamp)
        self.feed(n.inputs[0], a)
        self.feed(n.inputs[1], b)
        return n.outputs[0]

    def vmath(self, op, a, b=None, scale=None):
        n = self.node("ShaderNodeVectorMath", operation=op)
        self.feed(n.inputs[0], a)
        if b is not None:
            self.feed(n.inputs[1], b)
        if scale is not None:
            self.feed(n.inputs["Scale"], scale)
        out = "Value" if op in ("DOT_PRODUCT", "LENGTH", "DISTANCE") else "Vector"
        return n.outputs[out]

    def mix_rgb(self, blend, fac, a, b):
        n = self.node("ShaderNodeMixRGB", blend_type=blend)
        self.feed(n.inputs["Fac"], fac)
        self.feed(n.inputs["Color1"], a)
        self.feed(n.inputs["Color2"], b)
        return n.outputs["Color"]

    def smoothstep(self, a, b, x):
        n = self.node("ShaderNodeGroup")
        n.node_tree = smoothstep_group()
        self.feed(n.inputs["A"], a)
        self.feed(n.inputs["B"], b)
        self.feed(n.inputs["X"], x)
        return n.outputs["Result"]


def new_input(tree, kind, name, default=None, lo=None, hi=None, description=""):
    s = tree.inputs.new(kind, name)
    if default is not None:
        s.default_value = default
    if lo is not None:
        s.min_value = lo
    if hi is not None:
        s.max_value = hi
    s.description = description
    return s


def smoothstep_group():
    """smoothstep(a, b, x) = t^2 (3 - 2t), t = clamp((x - a) / (b - a)): Cg's, exactly."""
    if SMOOTHSTEP_NAME in bpy.data.node_groups:
        return bpy.data.node_groups[SMOOTHSTEP_NAME]
    g = bpy.data.node_groups.new(SMOOTHSTEP_NAME, "ShaderNodeTree")
    for name in ("A", "B", "X"):
        new_input(g, "NodeSocketFloat", name)
    g.outputs.new("NodeSocketFloat", "Result")
    b = Builder(g)
    gi = b.node("NodeGroupInput")
    go = b.node("NodeGroupOutput")
    t = b.math("DIVIDE", b.math("SUBTRACT", gi.outputs["X"], gi.outputs["A"]),
               b.math("SUBTRACT", gi.outputs["B"], gi.outputs["A"]), clamp=True)
    r = b.math("MULTIPLY", b.math("MULTIPLY", t, t), b.math("SUBTRACT", 3.0, b.math("MULTIPLY", 2.0, t)))
    b.feed(go.inputs["Result"], r)
    return g


def hbtoon_group():
    """The reusable HBToon node group: the shader's inputs in, the toon colour out."""
    if GROUP_NAME in bpy.data.node_groups:
        return bpy.data.node_groups[GROUP_NAME]
    g = bpy.data.node_groups.new(GROUP_NAME, "ShaderNodeTree")
    for name, kind, default, lo, hi, desc in PARAMS:
        if kind == "color":
            new_input(g, "NodeSocketColor", name, default, description=desc)
        else:
            new_input(g, "NodeSocketFloat", name, float(default), lo, hi, desc)
    new_input(g, "NodeSocketColor", "_MainTex", (1, 1, 1, 1),
              description="Albedo texture colour: multiplies _Color in the lit/shadowed diffuse term")
    new_input(g, "NodeSocketVector", "Light Direction", (0.0, 0.0, 1.0),
              description="Unit vector towards the sun, world space (set from the scene's sun)")
    new_input(g, "NodeSocketColor", "Light Color", (1, 1, 1, 1),
              description="The sun's colour x intensity (Unity units; 1 = Unity's default light)")
    g.outputs.new("NodeSocketColor", "Color")
    b = Builder(g)
    i = b.node("NodeGroupInput").outputs
    out = b.node("NodeGroupOutput")
    geo = b.node("ShaderNodeNewGeometry")
    V = geo.outputs["Incoming"]
    # N as HBToon has it: normalised per vertex, interpolated and not renormalised. The
    # Attribute node interpolates the point attribute SHADING_NORMAL as it is; the Geometry
    # node's Normal (renormalised) serves meshes without it.
    shading = b.node("ShaderNodeAttribute", attribute_type="GEOMETRY", attribute_name=SHADING_NORMAL)
    has_shading = b.math("GREATER_THAN", b.vmath("LENGTH", shading.outputs["Vector"]), 0.5)
    N = b.vmath("ADD", geo.outputs["Normal"],
                b.vmath("SCALE", b.vmath("SUBTRACT", shading.outputs["Vector"], geo.outputs["Normal"]), scale=has_shading))
    L = i["Light Direction"]

    # Shadow factor s from EEVEE's own shadow map: (N.L / pi) x s under a sun of strength 1,
    # thresholded at half so it is 0 or 1 as a ray tracer's; 0 where N.L <= 0 (self-shadowed).
    nl = b.vmath("DOT_PRODUCT", N, L)
    diffuse = b.node("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (1, 1, 1, 1)
    b.feed(diffuse.inputs["Normal"], geo.outputs["Normal"])
    to_rgb = b.node("ShaderNodeShaderToRGB")
    b.feed(to_rgb.inputs["Shader"], diffuse.outputs["BSDF"])
    bw = b.node("ShaderNodeRGBToBW")
    b.feed(bw.inputs["Color"], to_rgb.outputs["Color"])
    lit = b.math("GREATER_THAN", b.math("MULTIPLY", bw.outputs["Val"], math.pi),
                 b.math("MULTIPLY", b.math("MAXIMUM", nl, 1e-4), 0.5))
    s = b.math("MULTIPLY", lit, b.math("GREATER_THAN", nl, 0.0))
    # d = N.L x (receives ? s : 1)
    receive = i["_EnableCastShadows"]
    factor = b.math("SUBTRACT", 1.0, b.math("MULTIPLY", receive, b.math("SUBTRACT", 1.0, s)))
    d = b.math("MULTIPLY", nl, factor)

    T, S = i["_ShadowThreshold"], i["_ShadowSmoothness"]
    li = b.smoothstep(b.math("SUBTRACT", T, S), b.math("ADD", T, S), d)

    # specular: p = pow(N.H li, SI^2), 0 where the base is <= 0; si = smoothstep on red x p
    H = b.vmath("NORMALIZE", b.vmath("ADD", L, V))
    base = b.math("MULTIPLY", b.vmath("DOT_PRODUCT", N, H), li)
    si2 = b.math("MULTIPLY", i["_SpecularIntensity"], i["_SpecularIntensity"])
    p = b.math("MULTIPLY", b.math("POWER", b.math("MAXIMUM", base, 0.0), si2), b.math("GREATER_THAN", base, 0.0))
    spec_rgb = b.node("ShaderNodeSeparateColor")
    b.feed(spec_rgb.inputs["Color"], i["_SpecularColor"])
    SS = i["_SpecularSmoothness"]
    si = b.smoothstep(b.math("SUBTRACT", 0.01, SS), b.math("ADD", 0.01, SS),
                      b.math("MULTIPLY", spec_rgb.outputs["Red"], p))

    # rim, masked by li
    RA, RS = i["_RimAmount"], i["_RimSmoothness"]
    one_minus_ra = b.math("SUBTRACT", 1.0, RA)
    ri = b.smoothstep(b.math("SUBTRACT", one_minus_ra, RS), b.math("ADD", one_minus_ra, RS),
                      b.math("SUBTRACT", 1.0, b.vmath("DOT_PRODUCT", V, N)))
    ri = b.math("MULTIPLY", b.math("MULTIPLY", ri, li), i["_RimIntensity"])

    # final = albedo (x light when _EnableShadows) + specular + rim + ambient, where
    # albedo = _Color x _MainTex
    albedo = b.vmath("MULTIPLY", i["_Color"], i["_MainTex"])
    light = b.vmath("SCALE", i["Light Color"], scale=li)
    lit_color = b.vmath("MULTIPLY", albedo, light)
    final = b.mix_rgb("MIX", i["_EnableShadows"], albedo, lit_color)
    final = b.vmath("ADD", final, b.vmath("SCALE", i["_SpecularColor"],
                                           scale=b.math("MULTIPLY", si, i["_EnableSpecularLight"])))
    final = b.vmath("ADD", final, b.vmath("SCALE", i["_RimColor"], scale=b.math("MULTIPLY", ri, i["_EnableRimlight"])))
    final = b.vmath("ADD", final, i["_AmbientColor"])
    b.feed(out.inputs["Color"], final)
    return g


def script_dir():
    """The folder of the script toonkit wrote (its textures lie beside it)."""
    path = globals().get("__file__") or ""
    return os.path.dirname(os.path.abspath(path)) if path else os.getcwd()


def load_texture(albedo):
    """The image beside the script, its stored values kept: no colour transform (Non-Color),
    alpha ignored (so fully transparent texels keep their colour), packed on --save."""
    path = os.path.join(script_dir(), albedo["image"])
    image = bpy.data.images.load(path, check_existing=True)
    image.colorspace_settings.name = "Non-Color"
    image.alpha_mode = "NONE"
    return image


def wrap_texel(b, i, mode, n):
    """Texel index i (a float holding an integer) wrapped as glTF samples it, n texels along
    the axis: repeat modulo n, clamp to edge into [0, n - 1], mirrored repeat modulo 2n and
    folded back (Blender's glTF importer mirrors with a PINGPONG node on the uv instead)."""
    if mode == "clamp":
        return b.math("MINIMUM", b.math("MAXIMUM", i, 0.0), n - 1.0)
    w = b.node("ShaderNodeMath", operation="WRAP")
    b.feed(w.inputs[0], i)
    w.inputs[1].default_value = float(2 * n if mode == "mirror" else n)
    w.inputs[2].default_value = 0.0
    if mode == "mirror":
        return b.math("MINIMUM", w.outputs[0], b.math("SUBTRACT", 2.0 * n - 1.0, w.outputs[0]))
    return w.outputs[0]


def texel_sample(b, image, s_index, t_index, width, height):
    """The one texel (s_index, t_index) (glTF's rows, from the top): a Closest lookup at its
    centre, which EEVEE neither filters nor mipmaps."""
    comb = b.node("ShaderNodeCombineXYZ")
    b.feed(comb.inputs["X"], b.math("DIVIDE", b.math("ADD", s_index, 0.5), float(width)))
    b.feed(comb.inputs["Y"],
           b.math("SUBTRACT", 1.0, b.math("DIVIDE", b.math("ADD", t_index, 0.5), float(height))))
    tex = b.node("ShaderNodeTexImage", interpolation="Closest", projection="FLAT",
                 extension="EXTEND")
    tex.image = image
    tex.label = "_MainTex"
    b.feed(tex.inputs["Vector"], comb.outputs["Vector"])
    return tex.outputs["Color"]


def albedo_nodes(b, albedo):
    """UV Map -> glTF uv (V = 1 - Blender's V) -> toonkit's textureFromMeshUv affine ->
    bilinear between texel centres, as the model samples: the four neighbouring texels, each
    index wrapped per axis, read at their centres with Closest interpolation and mixed by the
    fractions. (EEVEE's own Linear interpolation mipmaps where a texel is smaller than a
    pixel, and Blender 3.4 has no preference against it: 22/255 mean off on a minified
    texture.)"""
    image = load_texture(albedo)
    uv = b.node("ShaderNodeUVMap", uv_map=albedo["uv_map"])
    sep = b.node("ShaderNodeSeparateXYZ")
    b.feed(sep.inputs["Vector"], uv.outputs["UV"])
    u = sep.outputs["X"]
    v = b.math("SUBTRACT", 1.0, sep.outputs["Y"])
    m = albedo["matrix"]  # columns (m0, m1), (m2, m3), (m4, m5): s = m0 u + m2 v + m4
    s = b.math("ADD", b.math("ADD", b.math("MULTIPLY", u, m[0]), b.math("MULTIPLY", v, m[2])), m[4])
    t = b.math("ADD", b.math("ADD", b.math("MULTIPLY", u, m[1]), b.math("MULTIPLY", v, m[3])), m[5])
    width, height = image.size
    wrap_s, wrap_t = albedo["wrap"]
    # texel coordinates whose integers are texel centres: x = s W - 1/2
    x = b.math("SUBTRACT", b.math("MULTIPLY", s, float(width)), 0.5)
    y = b.math("SUBTRACT", b.math("MULTIPLY", t, float(height)), 0.5)
    x0, y0 = b.math("FLOOR", x), b.math("FLOOR", y)
    fx, fy = b.math("SUBTRACT", x, x0), b.math("SUBTRACT", y, y0)
    xs = [wrap_texel(b, x0, wrap_s, width), wrap_texel(b, b.math("ADD", x0, 1.0), wrap_s, width)]
    ys = [wrap_texel(b, y0, wrap_t, height), wrap_texel(b, b.math("ADD", y0, 1.0), wrap_t, height)]
    rows = [b.mix_rgb("MIX", fx, texel_sample(b, image, xs[0], yj, width, height),
                      texel_sample(b, image, xs[1], yj, width, height)) for yj in ys]
    return b.mix_rgb("MIX", fy, rows[0], rows[1])


def hbtoon_material(spec, light_dir, light_color):
    """A material named after the HBToon material: group -> Emission -> output."""
    name = spec["name"]
    mat = set_name(bpy.data.materials.new(id_name(name)), name)
    mat.use_nodes = True
    mat.use_backface_culling = True
    mat.blend_method = "OPAQUE"
    mat["toonkit"] = "HBToon material; edit the HBToon group node's inputs"
    tree = mat.node_tree
    tree.nodes.clear()
    b = Builder(tree)
    grp = b.node("ShaderNodeGroup")
    grp.node_tree = hbtoon_group()
    grp.label = "HBToon"
    for pname, kind, default, lo, hi, desc in PARAMS:
        value = spec["properties"].get(pname, default)
        if kind == "color":
            value = tuple(value) + (1.0,) * (4 - len(value))
        grp.inputs[pname].default_value = value
    if spec.get("albedo"):
        b.feed(grp.inputs["_MainTex"], albedo_nodes(b, spec["albedo"]))
    grp.inputs["Light Direction"].default_value = light_dir
    grp.inputs["Light Color"].default_value = tuple(light_color) + (1.0,)
    emission = b.node("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    b.feed(emission.inputs["Color"], grp.outputs["Color"])
    output = b.node("ShaderNodeOutputMaterial")
    b.feed(output.inputs["Surface"], emission.outputs["Emission"])
    return mat


def outline_material(name, color):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.use_backface_culling = True  # the hull is flipped: culling leaves its back faces
    mat.shadow_method = "NONE"       # only the object itself casts
    tree = mat.node_tree
    tree.nodes.clear()
    b = Builder(tree)
    emission = b.node("ShaderNodeEmission")
    emission.inputs["Color"].default_value = tuple(color[:3]) + (1.0,)
    emission.inputs["Strength"].default_value = 1.0
    output = b.node("ShaderNodeOutputMaterial")
    b.feed(output.inputs["Surface"], emission.outputs["Emission"])
    return mat


# --- the live outline hull (Geometry Nodes) ---------------------------------------------
OUTLINE_GROUP_NAME = "HBToon Outline"


def gn_input(tree, kind, name, default=None):
    s = tree.inputs.new(kind, name)
    if default is not None:
        s.default_value = default
    return s


def enabled_input(node, socket_type, name=None):
    for s in node.inputs:
        if s.enabled and s.type == socket_type and (name is None or s.name == name):
            return s
    raise KeyError("%s has no enabled %s input %s" % (node.bl_idname, socket_type, name))


def enabled_output(node, socket_type, name=None):
    for s in node.outputs:
        if s.enabled and s.type == socket_type and (name is None or s.name == name):
            return s
    raise KeyError("%s has no enabled %s output %s" % (node.bl_idname, socket_type, name))


def outline_group():
    """The inverted hull as a Geometry Nodes modifier, live on its source object's mesh:
    each vertex moves by _OutlineSize along its glTF normal (the point attribute
    "hbtoon_normal") normalised in object space, or, with World, by _OutlineSize world units
    along the normal transformed to world space; Smooth sums the normals of coincident
    vertices first (closing hulls of hard-edged meshes). Faces are flipped, so EEVEE's
    back-face culling leaves what a front-face-culled hull shows."""
    if OUTLINE_GROUP_NAME in bpy.data.node_groups:
        return bpy.data.node_groups[OUTLINE_GROUP_NAME]
    g = bpy.data.node_groups.new(OUTLINE_GROUP_NAME, "GeometryNodeTree")
    gn_input(g, "NodeSocketGeometry", "Geometry")
    gn_input(g, "NodeSocketObject", "Object")
    gn_input(g, "NodeSocketFloat", "_OutlineSize", 0.0)
    gn_input(g, "NodeSocketBool", "World Space", False)
    gn_input(g, "NodeSocketBool", "Smooth Normals", False)
    gn_input(g, "NodeSocketMaterial", "Outline Material")
    g.outputs.new("NodeSocketGeometry", "Geometry")
    b = Builder(g)
    gi = b.node("NodeGroupInput")
    go = b.node("NodeGroupOutput")
    info = b.node("GeometryNodeObjectInfo", transform_space="ORIGINAL")
    b.feed(info.inputs["Object"], gi.outputs["Object"])
    geo = info.outputs["Geometry"]
    attr = b.node("GeometryNodeInputNamedAttribute", data_type="FLOAT_VECTOR")
    attr.inputs["Name"].default_value = "hbtoon_normal"
    n = enabled_output(attr, "VECTOR")
    # Smooth: an id per distinct position (its nearest point after merging by 1e-6), then
    # the sum of the normals that share it.
    merged = b.node("GeometryNodeMergeByDistance")
    b.feed(merged.inputs["Geometry"], geo)
    merged.inputs["Distance"].default_value = 1e-6
    pos = b.node("GeometryNodeInputPosition")
    nearest = b.node("GeometryNodeSampleNearest", domain="POINT")
    b.feed(nearest.inputs["Geometry"], merged.outputs["Geometry"])
    b.feed(enabled_input(nearest, "VECTOR"), pos.outputs["Position"])
    acc = b.node("GeometryNodeAccumulateField", data_type="FLOAT_VECTOR", domain="POINT")
    b.feed(enabled_input(acc, "VECTOR"), n)
    b.feed(enabled_input(acc, "INT"), nearest.outputs["Index"])
    total = enabled_output(acc, "VECTOR", "Total")
    pick = b.node("GeometryNodeSwitch", input_type="VECTOR")
    b.feed(pick.inputs[0], gi.outputs["Smooth Normals"])
    b.feed(enabled_input(pick, "VECTOR", "False"), n)
    b.feed(enabled_input(pick, "VECTOR", "True"), total)
    n = enabled_output(pick, "VECTOR")
    # object space: size * normalize(n); world space: size * S^-1 normalize(S^-1 n)
    size = gi.outputs["_OutlineSize"]
    obj_offset = b.vmath("SCALE", b.vmath("NORMALIZE", n), scale=size)
    inv_s = b.vmath("DIVIDE", (1.0, 1.0, 1.0), info.outputs["Scale"])
    world_dir = b.vmath("NORMALIZE", b.vmath("MULTIPLY", n, inv_s))
    world_offset = b.vmath("SCALE", b.vmath("MULTIPLY", world_dir, inv_s), scale=size)
    space = b.node("GeometryNodeSwitch", input_type="VECTOR")
    b.feed(space.inputs[0], gi.outputs["World Space"])
    b.feed(enabled_input(space, "VECTOR", "False"), obj_offset)
    b.feed(enabled_input(space, "VECTOR", "True"), world_offset)
    setpos = b.node("GeometryNodeSetPosition")
    b.feed(setpos.inputs["Geometry"], geo)
    b.feed(setpos.inputs["Offset"], enabled_output(space, "VECTOR"))
    flip = b.node("GeometryNodeFlipFaces")
    b.feed(flip.inputs["Mesh"], setpos.outputs["Geometry"])
    # The source's materials come along with its geometry: the hull gets its own.
    setmat = b.node("GeometryNodeSetMaterial")
    b.feed(setmat.inputs["Geometry"], flip.outputs["Mesh"])
    b.feed(setmat.inputs["Material"], gi.outputs["Outline Material"])
    b.feed(go.inputs["Geometry"], setmat.outputs["Geometry"])
    return g


def add_live_hull(scene, obj, hull):
    """A hull object that follows `obj`: its mesh comes from obj through the modifier."""
    mesh = bpy.data.meshes.new(id_name(obj.name, " outline"))
    material = outline_material(id_name(obj.name, " outline"), hull["color"])
    mesh.materials.append(material)
    hull_obj = bpy.data.objects.new(id_name(obj.name, " outline"), mesh)
    scene.collection.objects.link(hull_obj)
    mod = hull_obj.modifiers.new("HBToon Outline", "NODES")
    mod.node_group = outline_group()
    ids = {s.name: s.identifier for s in mod.node_group.inputs}
    mod[ids["Object"]] = obj
    mod[ids["_OutlineSize"]] = float(hull["size"])
    mod[ids["World Space"]] = hull["space"] == "world"
    mod[ids["Smooth Normals"]] = hull["normals"] == "smooth"
    mod[ids["Outline Material"]] = material
    follow = hull_obj.constraints.new("COPY_TRANSFORMS")
    follow.target = obj
    hull_obj.visible_shadow = False
    hull_obj["toonkit"] = hull["description"]
    return hull_obj


# --- the scene ----------------------------------------------------------------------------
# glTF is Y-up, Blender Z-up: world coordinates are turned by +90 degrees about X.
GLTF_TO_BLENDER = mathutils.Matrix(((1, 0, 0, 0), (0, 0, -1, 0), (0, 1, 0, 0), (0, 0, 0, 1)))


def matrix16(m):
    return mathutils.Matrix([m[0:4], m[4:8], m[8:12], m[12:16]]).transposed()  # column-major in


def build_mesh(name, positions, normals, indices, flip=False):
    mesh = bpy.data.meshes.new(name)
    verts = [positions[i:i + 3] for i in range(0, len(positions), 3)]
    faces = [indices[i:i + 3] for i in range(0, len(indices), 3)]
    if flip:
        faces = [(a, c, b) for a, b, c in faces]
    mesh.from_pydata(verts, [], faces)
    mesh.validate(clean_customdata=False)
    if normals is not None:
        # The exact (glTF) normals, as custom split normals.
        mesh.use_auto_smooth = True
        mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
        mesh.normals_split_custom_set_from_vertices([normals[i:i + 3] for i in range(0, len(normals), 3)])
    mesh.update()
    return mesh


def add_uv_layers(mesh, indices, uv_sets):
    """Each TEXCOORD_n as the UV map "TEXCOORD_n", per face corner (each triangle's corners in
    the order of `indices`), V turned to Blender's (origin bottom-left): 1 - glTF's V."""
    for n, flat in enumerate(uv_sets):
        layer = mesh.uv_layers.new(name="TEXCOORD_%d" % n)
        if not flat:
            continue
        loops = [0.0] * (2 * len(indices))
        for k, i in enumerate(indices):
            loops[2 * k] = flat[2 * i]
            loops[2 * k + 1] = 1.0 - flat[2 * i + 1]
        layer.data.foreach_set("uv", loops)


def setup_render(data):
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_EEVEE"
    # No anisotropic filtering (a user preference, which GPU textures are made with); the
    # albedo's texels are read with Closest anyway (albedo_nodes).
    bpy.context.preferences.system.anisotropic_filter = "FILTER_0"
    scene.render.resolution_x = data["width"]
    scene.render.resolution_y = data["height"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1
    scene.render.dither_intensity = 0
    scene.render.filter_size = 0.01
    scene.render.film_transparent = data.get("background") is None
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.image_settings.color_depth = "8"
    scene.view_settings.view_transform = "Raw"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0
    scene.view_settings.gamma = 1
    scene.sequencer_colorspace_settings.name = "Raw"
    ee = scene.eevee
    ee.taa_render_samples = 1
    ee.use_soft_shadows = False
    ee.shadow_cascade_size = "4096"
    ee.use_shadow_high_bitdepth = True
    ee.use_bloom = False
    ee.use_ssr = False
    ee.use_gtao = False
    ee.use_volumetric_lights = False
    ee.light_threshold = 0.0
    # The world lights nothing; with --background it is seen by camera rays only.
    world = bpy.data.worlds.new("toonkit world")
    scene.world = world
    world.use_nodes = True
    tree = world.node_tree
    tree.nodes.clear()
    b = Builder(tree)
    bg = b.node("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    color = data.get("background") or (0, 0, 0)
    bg.inputs["Color"].default_value = tuple(color) + (1.0,)
    black = b.node("ShaderNodeBackground")
    black.inputs["Color"].default_value = (0, 0, 0, 1)
    black.inputs["Strength"].default_value = 0.0
    path = b.node("ShaderNodeLightPath")
    mix = b.node("ShaderNodeMixShader")
    b.feed(mix.inputs["Fac"], path.outputs["Is Camera Ray"])
    b.feed(mix.inputs[1], black.outputs["Background"])
    b.feed(mix.inputs[2], bg.outputs["Background"])
    out = b.node("ShaderNodeOutputWorld")
    b.feed(out.inputs["Surface"], mix.outputs["Shader"])


def build_scene(data):
    # Start from an empty scene.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    scene = bpy.context.scene
    setup_render(data)

    light = data["light"]
    L = (GLTF_TO_BLENDER.to_3x3() @ mathutils.Vector(light["direction"])).normalized()
    sun_data = bpy.data.lights.new("Sun", "SUN")
    sun_data.energy = 1.0        # the model's light colour is inside HBToon; this sun only casts
    sun_data.color = (1, 1, 1)
    sun_data.angle = 0.0         # hard shadows
    sun_data.use_shadow = True
    sun_data.shadow_buffer_bias = 0.2
    sun_data.shadow_cascade_count = 1
    sun_data.shadow_cascade_max_distance = data["shadow_distance"]
    sun_data.shadow_cascade_fade = 0.0
    sun_data.specular_factor = 0.0
    sun = bpy.data.objects.new("Sun", sun_data)
    scene.collection.objects.link(sun)
    # A sun shines along its local -Z: turn +Z onto L.
    sun.matrix_world = L.to_track_quat("Z", "Y").to_matrix().to_4x4()
    sun["toonkit"] = "Moving the sun changes the shadows; HBToon's Light Direction input sets the shading"

    cam = data["camera"]
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle = cam["yfov"]
    if cam.get("orthographic"):
        # sensor_fit VERTICAL: ortho_scale is the view's height, 2 * ymag.
        cam_data.type = "ORTHO"
        cam_data.ortho_scale = cam["ortho_scale"]
    cam_data.clip_start = cam["znear"]
    cam_data.clip_end = cam["zfar"]
    cam_obj = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam_obj)
    cam_obj.matrix_world = GLTF_TO_BLENDER @ matrix16(cam["matrix"])
    scene.camera = cam_obj

    light_color = light["color"]
    materials = [hbtoon_material(m, L, light_color) for m in data["materials"]]
    for o in data["objects"]:
        mesh = build_mesh(id_name(o["name"]), o["positions"], o["normals"], o["indices"])
        add_uv_layers(mesh, o["indices"], o.get("uvs", []))
        mesh.materials.append(materials[o["material"]])
        obj = set_name(bpy.data.objects.new(id_name(o["name"]), mesh), o["name"])
        scene.collection.objects.link(obj)
        obj.matrix_world = GLTF_TO_BLENDER @ matrix16(o["matrix"])
        # HBToon's shading normals: world space, normalised per vertex (see hbtoon_group)
        # (plain arithmetic: about 2 s for the benchmark's 500k vertices, half of mathutils')
        (a, b, c), (d, e, f), (g, h, k) = obj.matrix_world.to_3x3().inverted_safe().transposed()
        n = o["normals"]
        world = [0.0] * len(n)
        for v in range(0, len(n), 3):
            x, y, z = n[v], n[v + 1], n[v + 2]
            wx, wy, wz = a * x + b * y + c * z, d * x + e * y + f * z, g * x + h * y + k * z
            s = 1 / max(math.sqrt(wx * wx + wy * wy + wz * wz), 1e-30)
            world[v], world[v + 1], world[v + 2] = wx * s, wy * s, wz * s
        mesh.attributes.new(SHADING_NORMAL, "FLOAT_VECTOR", "POINT").data.foreach_set("vector", world)
        hull = o.get("hull")
        if hull and hull.get("live"):
            attr = mesh.attributes.new("hbtoon_normal", "FLOAT_VECTOR", "POINT")
            attr.data.foreach_set("vector", o["normals"])
            add_live_hull(scene, obj, hull)
        elif hull:
            hull_name = id_name(o["name"], " outline")
            hull_mesh = build_mesh(hull_name, hull["positions"], None, o["indices"], flip=True)
            hull_mesh.materials.append(outline_material(hull_name, hull["color"]))
            hull_obj = bpy.data.objects.new(hull_name, hull_mesh)
            scene.collection.objects.link(hull_obj)
            hull_obj.matrix_world = GLTF_TO_BLENDER  # the hull is baked in world space
            hull_obj.visible_shadow = False
            hull_obj["toonkit"] = hull["description"]


def build_library(data):
    """A material library: every material as a node tree on the shared HBToon group."""
    # No scene, so no light: the HBToon group's Light Direction and Light Color get the
    # defaults of hbtoon.inc's named parameters.
    L = (GLTF_TO_BLENDER.to_3x3() @ mathutils.Vector((0.321, 0.766, 0.557))).normalized()
    for m in data["materials"]:
        mat = hbtoon_material(m, L, (1, 1, 1))
        mat.use_fake_user = True  # kept in the .blend for appending even when unused


def parse_args(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    out = {"image": None, "save": None}
    k = 0
    while k < len(args):
        if args[k] in ("-o", "--output") and k + 1 < len(args):
            out["image"] = args[k + 1]
            k += 2
        elif args[k] == "--save" and k + 1 < len(args):
            out["save"] = args[k + 1]
            k += 2
        else:
            raise SystemExit("toonkit script: unknown argument %r (use -o IMAGE.png or --save FILE.blend)" % args[k])
    return out


def main(data):
    args = parse_args(sys.argv)
    if data["kind"] == "scene":
        build_scene(data)
    else:
        build_library(data)
    if args["save"]:
        for image in bpy.data.images:
            if image.source == "FILE" and not image.packed_file:
                image.pack()  # the .blend carries its textures
        bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args["save"]))
        print("toonkit: saved", args["save"])
    if args["image"]:
        if data["kind"] != "scene":
            raise SystemExit("toonkit script: a material library has nothing to render")
        bpy.context.scene.render.filepath = os.path.abspath(args["image"])
        bpy.ops.render.render(write_still=True)
        print("toonkit: rendered", args["image"])


if __name__ == "__main__":
    main(TOONKIT_DATA)
