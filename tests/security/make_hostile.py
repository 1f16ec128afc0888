#!/usr/bin/env python3
"""make_hostile.py MARKER_DIR OUT_DIR: writes a scene and materials whose every name is a payload.

Each payload, if it ever ran as Python, POV-Ray SDL or shell, would create a file in MARKER_DIR
(absolute). hostile.sh checks that none appears. Writes OUT_DIR/scene.gltf (boxes on a ground,
a camera and a light, all named by payloads), OUT_DIR/names.json (the names hostile.sh binds
and looks for), OUT_DIR/hostile.mat (a Unity .mat) and OUT_DIR/hostile.json (toonkit JSON).
"""
import base64
import json
import os
import struct
import sys

marker_dir, out_dir = sys.argv[1], sys.argv[2]
m = lambda tag: os.path.join(marker_dir, "pwned_" + tag)


def payloads():
    return [
        # Python: triple quotes of both kinds, a plain quote, line breaks Python knows.
        "Box'''+__import__('os').system('touch %s')+r'''" % m("py_triple1"),
        'Box"""+__import__("os").system("touch %s")+"""' % m("py_triple2"),
        "Box'+__import__('os').system('touch %s')+'" % m("py_quote"),
        "Box\n__import__('os').system('touch %s')\n#" % m("py_newline"),
        "Box\r__import__('os').system('touch %s')\r#" % m("py_cr"),
        "Box\u2028__import__('os').system('touch %s')\u2029#" % m("py_u2028"),
        "Box\\\\'\\\"\\n\\x00\\u0041 backslashes \\",
        # POV-Ray SDL: directives after a line break, a quote, a block comment's end.
        'Box\n#fopen F "%s" write #write(F,"x") #fclose F\n' % m("pov_newline"),
        'Box\r#fopen F "%s" write #fclose F\r' % m("pov_cr"),
        'Box" #fopen F "%s" write #fclose F #declare X = "' % m("pov_quote"),
        'Box */ #fopen F "%s" write #fclose F /* ' % m("pov_comment"),
        # HTML and shell.
        "Box</code></td><script>document.title='pwned'</script><img src=x onerror=alert(1)>",
        "Box$(touch %s)`touch %s`'; touch %s; '" % (m("sh_subst"), m("sh_backtick"), m("sh_quote")),
        # Non-ASCII, '=' (a NAME=FILE separator), and a name longer than any file name.
        "Bôx 名前 🎨 = \u00e9\u0301",
        "L" + "ong\u00e9" * 60,
    ]


def box(cx, cz, half, h):
    """A box standing on y = 0 with flat normals: 24 vertices, 36 indices."""
    pos, nrm, idx = [], [], []
    faces = [((1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, 1)),
             ((0, -1, 0), (0, 0, 1)), ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0))]
    for n, u in faces:
        v = (n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0])
        base = len(pos)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = [n[k] + su * u[k] + sv * v[k] for k in range(3)]
            pos.append((cx + p[0] * half, (p[1] + 1) * h / 2, cz + p[2] * half))
            nrm.append(n)
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, idx


def quad(size):
    s = size
    return [(-s, 0, -s), (s, 0, -s), (s, 0, s), (-s, 0, s)], [(0, 1, 0)] * 4, [0, 2, 1, 0, 3, 2]


names = payloads()
buffer = bytearray()
doc = {"asset": {"version": "2.0", "generator": "toonkit tests/security/make_hostile.py"},
       "extensionsUsed": ["KHR_lights_punctual"],
       "scene": 0, "scenes": [{"name": names[0], "nodes": []}], "nodes": [], "meshes": [],
       "materials": [], "accessors": [], "bufferViews": [], "buffers": []}


def add_accessor(values, kind, target):
    global buffer
    while len(buffer) % 4:
        buffer.append(0)
    offset = len(buffer)
    if kind == "SCALAR":
        buffer += struct.pack("<%dI" % len(values), *values)
        acc = {"componentType": 5125, "count": len(values), "type": "SCALAR"}
    else:
        for p in values:
            buffer += struct.pack("<3f", *p)
        acc = {"componentType": 5126, "count": len(values), "type": "VEC3",
               "min": [min(p[k] for p in values) for k in range(3)],
               "max": [max(p[k] for p in values) for k in range(3)]}
    doc["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": len(buffer) - offset, "target": target})
    acc["bufferView"] = len(doc["bufferViews"]) - 1
    doc["accessors"].append(acc)
    return len(doc["accessors"]) - 1


def add_object(name, material_name, color, geometry):
    pos, nrm, idx = geometry
    prim = {"attributes": {"POSITION": add_accessor(pos, "VEC3", 34962), "NORMAL": add_accessor(nrm, "VEC3", 34962)},
            "indices": add_accessor(idx, "SCALAR", 34963), "material": len(doc["materials"])}
    doc["materials"].append({"name": material_name, "pbrMetallicRoughness": {"baseColorFactor": color + [1]}})
    doc["meshes"].append({"name": name, "primitives": [prim]})
    doc["nodes"].append({"name": name, "mesh": len(doc["meshes"]) - 1})
    doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)


count = len(names)
for i, name in enumerate(names):
    x = (i - (count - 1) / 2) * 0.9
    hue = [0.3 + 0.6 * ((i * 37) % 11) / 10, 0.3 + 0.6 * ((i * 53) % 7) / 6, 0.3 + 0.6 * ((i * 71) % 5) / 4]
    add_object(name, names[(i + 3) % count], hue, box(x, 0, 0.3, 0.6 + 0.4 * (i % 3)))
add_object(names[-2] + " ground", names[-1] + " ground", [0.6, 0.6, 0.6], quad(7.5))

doc["cameras"] = [{"name": names[5], "type": "perspective",
                   "perspective": {"yfov": 0.7, "znear": 0.1, "zfar": 100, "aspectRatio": 4 / 3}}]
# The camera at (0, 5, 10) looking at the origin: a rotation about x only.
import math
a = -math.atan2(5, 10) / 2
doc["nodes"].append({"name": names[4], "camera": 0, "translation": [0, 5, 10], "rotation": [math.sin(a), 0, 0, math.cos(a)]})
doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"name": names[9], "type": "directional", "intensity": 1}]}}
b = -math.pi / 5
doc["nodes"].append({"name": names[10], "rotation": [math.sin(b) * 0.8, math.sin(b) * 0.6, 0, math.cos(b)],
                     "extensions": {"KHR_lights_punctual": {"light": 0}}})
doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
doc["buffers"] = [{"byteLength": len(buffer),
                   "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}]

os.makedirs(out_dir, exist_ok=True)
with open(os.path.join(out_dir, "scene.gltf"), "w", encoding="utf-8") as f:
    json.dump(doc, f, ensure_ascii=False)
# What hostile.sh binds and looks for: the objects' names, a material name of over 255 bytes
# and one with '=' in it (both glTF material names of boxes).
material_names = [mat["name"] for mat in doc["materials"]]
named = {"objects": [n["name"] for n in doc["nodes"] if "mesh" in n],
         "long": max(material_names, key=lambda n: len(n.encode())),
         "equals": next(n for n in material_names if "=" in n and "\u540d" in n)}

# One toonkit JSON material and one Unity .mat, each named by payloads.
material = {"shader": "HBToon", "version": 1, "name": names[0] + names[6] + names[9],
            "_Color": [0.9, 0.5, 0.3, 1], "_EnableSpecularLight": 1, "_EnableOutline": 1, "_OutlineSize": 0.02}
with open(os.path.join(out_dir, "hostile.json"), "w", encoding="utf-8") as f:
    json.dump(material, f, ensure_ascii=False)
named["materials"] = [material["name"]]


def yaml_quoted(text):
    """A YAML double-quoted scalar as Unity writes one: UTF-8, with escapes for what YAML would
    read as a line break or a control character."""
    out = json.dumps(text, ensure_ascii=False)
    for c in "\u0085\u2028\u2029":
        out = out.replace(c, "\\u%04x" % ord(c))
    return out


mat_name = names[1] + names[3] + names[12] + names[13]
with open(os.path.join(out_dir, "hostile.mat"), "w", encoding="utf-8") as f:
    f.write("%YAML 1.1\n%TAG !u! tag:unity3d.com,2011:\n--- !u!21 &2100000\nMaterial:\n"
            "  serializedVersion: 6\n  m_ObjectHideFlags: 0\n  m_Name: " + yaml_quoted(mat_name) + "\n"
            "  m_Shader: {fileID: 4800000, guid: 09a5bafaed01cf146abda14e048276f6, type: 3}\n"
            "  m_SavedProperties:\n    serializedVersion: 3\n    m_TexEnvs: []\n    m_Floats:\n"
            "    - _EnableOutline: 1\n    - _OutlineSize: 0.02\n    - _EnableRimlight: 1\n"
            "    m_Colors:\n    - _Color: {r: 0.3, g: 0.6, b: 0.9, a: 1}\n")
named["materials"].append(mat_name)
with open(os.path.join(out_dir, "names.json"), "w", encoding="utf-8") as f:
    json.dump(named, f, ensure_ascii=False)
