# The benchmark's headline scene as an artist's file is made: Blender's own UV sphere (708 × 708,
# 1,001,112 triangles, smooth) over a 12 m ground plane, with the camera and sun of
# toonkit_gen_assets --bench, written by Blender's own glTF exporter. Its triangle order and
# its seam are Blender's, not toonkit's: each run of 64 triangles spreads from pole to pole,
# and a few seam vertices lie up to 1.5e-5 off their twins.
#
#   blender -b --factory-startup -P tools/blender_headline.py -- OUT.glb [SEGMENTS RINGS]
#
# Blender's glTF exporter needs numpy (Debian's python3-numpy). About 1.5 minutes.
import sys

import bpy
from mathutils import Quaternion, Vector

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not argv or len(argv) not in (1, 3):
    sys.exit("usage: blender -b --factory-startup -P tools/blender_headline.py -- OUT.glb [SEGMENTS RINGS]")
out = argv[0]
segments, rings = (int(argv[1]), int(argv[2])) if len(argv) == 3 else (708, 708)

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def from_gltf(v):
    """glTF's y-up frame to Blender's z-up one, as the exporter converts back."""
    return Vector((v[0], -v[2], v[1]))


def aim(obj, gltf_rotation_xyzw):
    """Points obj's -Z (cameras and lights look along it) as the glTF rotation does."""
    x, y, z, w = gltf_rotation_xyzw
    forward = from_gltf(Quaternion((w, x, y, z)) @ Vector((0, 0, -1)))
    obj.rotation_euler = forward.to_track_quat('-Z', 'Y').to_euler()


# What toonkit_gen_assets --bench writes (tools/gen_assets.cpp), in glTF's frame.
bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0,
                                     location=from_gltf((0, 1.05, 0)))
ball = bpy.context.active_object
ball.name = "Sphere"
bpy.ops.object.shade_smooth()
ball.data.materials.append(bpy.data.materials.new("Ball"))

bpy.ops.mesh.primitive_plane_add(size=12, location=(0, 0, 0))
ground = bpy.context.active_object
ground.name = "Ground"
ground.data.materials.append(bpy.data.materials.new("Ground"))

camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(camera)
camera.location = from_gltf((2.2, 1.9, 3.0))
aim(camera, (-0.12442276626825333, 0.30844512581825256, 0.040732335299253464, 0.9421897530555725))
camera.data.sensor_fit = 'VERTICAL'
camera.data.angle_y = 0.75
camera.data.clip_start = 0.1
camera.data.clip_end = 50.0
scene.camera = camera

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
sun.data.energy = 1.0  # written as 683 lux, which toonkit reads as intensity 1
sun.data.color = (1.0, 0.96, 0.9)
scene.collection.objects.link(sun)
aim(sun, (-0.4114960730075836, 0.3905453681945801, 0.20125605165958405, 0.7985244393348694))

scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
bpy.ops.export_scene.gltf(filepath=out, export_format='GLB', export_cameras=True,
                          export_lights=True, export_apply=True)
print("blender_headline.py: wrote %s, %d triangles in the sphere"
      % (out, sum(len(p.vertices) - 2 for p in ball.data.polygons)))
