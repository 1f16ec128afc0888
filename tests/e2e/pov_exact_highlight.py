#!/usr/bin/env python3
"""pov_exact_highlight.py OUT_DIR MODE: a hand-written POV-Ray scene that uses hbtoon.inc on a
sphere primitive (exact normals) seen from close, and the HBToon model evaluated analytically
for the same pixels (ref.png), as an independent reference for the template alone.
MODE "exact": HBToon_TextureAt (per-point N.H); "half": HBToon_Texture with one half vector
taken towards the sphere's centre (what the exporter did before issue #17)."""
import math, os, struct, sys, zlib

out, mode = sys.argv[1], sys.argv[2]
W = 320

def norm(v):
    l = math.sqrt(sum(c * c for c in v)); return [c / l for c in v]
def dot(a, b): return sum(x * y for x, y in zip(a, b))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def ss(a, b, x):
    t = min(max((x - a) / (b - a), 0), 1); return t * t * (3 - 2 * t)

C = [0.9, 0.8, -2.2]                      # camera, about 2.5 from the unit sphere at the origin
L = norm([-0.6, 0.7, -0.4])               # towards the light
fwd = norm([-c for c in C]); right = norm(cross([0, 1, 0], fwd)); up = cross(fwd, right)
D = 1.1                                   # direction length: the field of view
M = dict(Color=[0.613, 0.718, 0.932], Amb=[0.104, 0.121, 0.213], T=0.05, S=0.03, SC=[0.9, 0.8, 0.7], SS=0.015, SI=20.0,
         RC=[1, 0.9, 0.8], RS=0.08, RA=0.4, RI=0.6)
v3 = lambda v: "<%r, %r, %r>" % tuple(v)
if mode == "exact":
    tex = "HBToon_TextureAt"; last = v3(C)
else:
    tex = "HBToon_Texture"; last = "vnormalize(%s + vnormalize(%s))" % (v3(L), v3(C))
with open(os.path.join(out, "scene.pov"), "w") as f:
    f.write(f"""#version 3.6;
global_settings {{ ambient_light 1 }}
#include "hbtoon.inc"
camera {{ perspective location {v3(C)} right {v3(right)} up {v3(up)} direction {v3([c * D for c in fwd])} }}
light_source {{ {v3([c * 1000 for c in L])} color rgb 1 parallel point_at 0 }}
sphere {{ 0, 1 texture {{ {tex}({v3(M['Color'])}, {v3(M['Amb'])}, 1, {M['T']}, {M['S']},
  1, {v3(M['SC'])}, {M['SS']}, {M['SI']}, 1, {v3(M['RC'])}, {M['RS']}, {M['RA']}, {M['RI']},
  1, {v3(L)}, <1, 1, 1>, {last}) }} }}
""")
rows = []
for j in range(W):
    row = bytearray()
    for i in range(W):
        x = (i + 0.5) / W - 0.5; y = 0.5 - (j + 0.5) / W
        d = norm([fwd[k] * D + x * right[k] + y * up[k] for k in range(3)])
        b = dot(C, d); disc = b * b - (dot(C, C) - 1)
        if disc < 0:
            row += bytes(3); continue
        t = -b - math.sqrt(disc); N = [C[k] + t * d[k] for k in range(3)]
        V = norm([C[k] - N[k] for k in range(3)])
        li = ss(M['T'] - M['S'], M['T'] + M['S'], max(dot(N, L), 0))   # self-shadowed where N.L <= 0
        base = dot(N, norm([L[k] + V[k] for k in range(3)])) * li
        si = ss(0.01 - M['SS'], 0.01 + M['SS'], M['SC'][0] * (base ** (M['SI'] ** 2) if base > 0 else 0))
        ri = ss(1 - M['RA'] - M['RS'], 1 - M['RA'] + M['RS'], 1 - dot(V, N)) * li * M['RI']
        o = [M['Color'][k] * li + si * M['SC'][k] + ri * M['RC'][k] + M['Amb'][k] for k in range(3)]
        row += bytes(int(math.floor(min(max(c, 0), 1) * 255 + 0.5)) for c in o)
    rows.append(bytes(row))
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
with open(os.path.join(out, "ref.png"), "wb") as f:
    f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, W, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(b"\0" + r for r in rows))) + chunk(b"IEND", b""))
