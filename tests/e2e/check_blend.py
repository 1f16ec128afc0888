# Run inside Blender on a saved toonkit .blend: the "HBToon" group exists with the shader's
# inputs, every HBToon material uses it, and changing _Color changes the rendered pixels.
import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]
group = bpy.data.node_groups.get("HBToon")
assert group is not None, "no HBToon node group"
names = [s.name for s in group.inputs]
for required in ("_Color", "_ShadowThreshold", "_SpecularIntensity", "_RimAmount", "_EnableCastShadows"):
    assert required in names, "HBToon group lacks input " + required
# Albedo textures travel inside the .blend (packed on --save).
images = [i for i in bpy.data.images if i.source == "FILE"]
assert all(i.packed_file for i in images), "unpacked images: %s" % [i.name for i in images if not i.packed_file]
users = [m for m in bpy.data.materials if m.node_tree and any(
    n.type == "GROUP" and n.node_tree == group for n in m.node_tree.nodes)]
assert users, "no material uses the HBToon group"


def render(path):
    bpy.context.scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = list(img.pixels)
    bpy.data.images.remove(img)
    return px


before = render(out + "/before.png")
node = next(n for n in users[0].node_tree.nodes if n.type == "GROUP")
node.inputs["_Color"].default_value = (0.0, 0.0, 1.0, 1.0)
after = render(out + "/after.png")
changed = sum(1 for a, b in zip(before, after) if abs(a - b) > 0.02)
assert changed > 100, "changing _Color changed only %d values" % changed
# The outline hull is live: its modifier rebuilds it from the object, so a larger
# _OutlineSize moves its vertices.
hulls = [o for o in bpy.data.objects if any(m.type == "NODES" and m.node_group and m.node_group.name == "HBToon Outline"
                                            for m in o.modifiers)]
assert hulls, "no live outline hull (HBToon Outline modifier)"
mod = next(m for m in hulls[0].modifiers if m.type == "NODES")
ident = next(s.identifier for s in mod.node_group.inputs if s.name == "_OutlineSize")


def first_vertex(obj):
    dg = bpy.context.evaluated_depsgraph_get()
    return obj.evaluated_get(dg).to_mesh().vertices[0].co.copy()


a = first_vertex(hulls[0])
mod[ident] = mod[ident] + 0.1
hulls[0].update_tag()
bpy.context.view_layer.update()
moved = (first_vertex(hulls[0]) - a).length
assert moved > 0.05, "changing _OutlineSize moved the hull by only %g" % moved

print("check_blend: live outline hull moved %.3f when _OutlineSize grew by 0.1;" % moved, end=" ")
print("check_blend: HBToon group with %d inputs, %d materials use it, _Color change moved %d values,"
      " %d packed images" % (len(names), len(users), changed, len(images)))
