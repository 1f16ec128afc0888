#!/usr/bin/env python3
"""close_cases.py: random close-range cases for the exporters (issue #17).

  tools/close_cases.py TOONKIT OUTDIR [--cases N] [--seed S] [--size WxH] [--renderers pov,blender]
                       [--segments SEG,RINGS]

Each case is one or two UV spheres over a ground plane, random HBToon materials (specular
and rim on), the sun in a random direction and the camera at about half the usual distance.
It renders the case with toonkit, exports and renders it with each renderer, compares them
with `toonkit diff` (thresholds/<renderer>.json) and prints one line per case and renderer:
differing %, mean, region bias, and the renderer's wall time (export + render).
Pure Python, no numpy: the scene is written as an embedded glTF.
"""
import argparse, base64, json, math, os, random, struct, subprocess, sys, time

def norm(v):
    l = math.sqrt(sum(c * c for c in v))
    return [c / l for c in v]

def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

def quat_from_basis(x, y, z):
    # rotation matrix with columns x, y, z -> quaternion (x, y, z, w)
    m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    t = m[0][0] + m[1][1] + m[2][2]
    if t > 0:
        s = math.sqrt(t + 1) * 2
        return [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1 + m[0][0] - m[1][1] - m[2][2]) * 2
        return [0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
    if m[1][1] > m[2][2]:
        s = math.sqrt(1 + m[1][1] - m[0][0] - m[2][2]) * 2
        return [(m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
    s = math.sqrt(1 + m[2][2] - m[0][0] - m[1][1]) * 2
    return [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s]

def look_rotation(forward, up):
    # -Z along forward
    z = norm([-c for c in forward])
    x = norm(cross(up, z))
    y = cross(z, x)
    return quat_from_basis(x, y, z)

def uv_sphere(segments, rings):
    pos, nrm, idx = [], [], []
    for r in range(rings + 1):
        th = math.pi * r / rings
        for s in range(segments + 1):
            ph = 2 * math.pi * (s % segments) / segments
            n = [math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph)]
            if r == 0 or r == rings: n = [0.0, 1.0 if r == 0 else -1.0, 0.0]
            pos.append(n); nrm.append(n)
    row = segments + 1
    for r in range(rings):
        for s in range(segments):
            a = r * row + s; b = a + 1; c = a + row; d = c + 1
            if r != 0: idx += [a, c, b]
            if r != rings - 1: idx += [b, c, d]
    return pos, nrm, idx

def plane(h):
    pos = [[-h, 0, -h], [h, 0, -h], [h, 0, h], [-h, 0, h]]
    return pos, [[0, 1, 0]] * 4, [0, 2, 1, 0, 3, 2]

def write_gltf(path, meshes, nodes, camera, light_dir, light_color):
    bin_, views, accs, gmeshes, mats = b"", [], [], [], []
    for (pos, nrm, idx) in meshes:
        prim = {}
        for name, data, fmt in (("POSITION", pos, "3f"), ("NORMAL", nrm, "3f")):
            off = len(bin_)
            bin_ += b"".join(struct.pack("<3f", *v) for v in data)
            views.append({"buffer": 0, "byteOffset": off, "byteLength": len(bin_) - off, "target": 34962})
            acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(data), "type": "VEC3"}
            if name == "POSITION":
                acc["min"] = [min(v[i] for v in data) for i in range(3)]
                acc["max"] = [max(v[i] for v in data) for i in range(3)]
            accs.append(acc); prim[name] = len(accs) - 1
        off = len(bin_)
        bin_ += struct.pack("<%dI" % len(idx), *idx)
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(bin_) - off, "target": 34963})
        accs.append({"bufferView": len(views) - 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"})
        gmeshes.append({"attributes": prim, "indices": len(accs) - 1})
    gnodes, gm = [], []
    for n in nodes:
        mats.append({"name": n["material"], "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1]}})
        gm.append({"primitives": [dict(gmeshes[n["mesh"]], material=len(mats) - 1, mode=4)]})
        node = {"name": n["name"], "mesh": len(gm) - 1, "translation": n["t"]}
        if n.get("s", 1) != 1: node["scale"] = [n["s"]] * 3
        gnodes.append(node)
    pos, target, yfov = camera
    gnodes.append({"name": "Camera", "camera": 0, "translation": pos,
                   "rotation": look_rotation(norm([target[i] - pos[i] for i in range(3)]), [0, 1, 0])})
    gnodes.append({"name": "Sun", "rotation": look_rotation([-c for c in light_dir], [0, 1, 0]),
                   "extensions": {"KHR_lights_punctual": {"light": 0}}})
    while len(bin_) % 4: bin_ += b"\0"
    doc = {"asset": {"version": "2.0", "generator": "toonkit close_cases.py"},
           "accessors": accs, "bufferViews": views, "meshes": gm, "materials": mats, "nodes": gnodes,
           "scenes": [{"nodes": list(range(len(gnodes)))}], "scene": 0,
           "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "znear": 0.05, "zfar": 60}}],
           "extensionsUsed": ["KHR_lights_punctual"],
           "extensions": {"KHR_lights_punctual": {"lights": [
               {"name": "Sun", "type": "directional", "color": light_color, "intensity": 1.0}]}},
           "buffers": [{"byteLength": len(bin_),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(bin_).decode()}]}
    with open(path, "w") as f: json.dump(doc, f)

def rand_color(r, lo=0.0, hi=1.0):
    return [round(r.uniform(lo, hi), 3) for _ in range(3)] + [1.0]

def rand_material(r, name, ground=False):
    p = {"_Color": rand_color(r, 0.2, 1.0), "_AmbientColor": rand_color(r, 0.0, 0.4), "_EnableShadows": 1,
         "_ShadowThreshold": round(r.uniform(-0.3, 0.5), 3), "_ShadowSmoothness": round(r.choice([0.01, r.uniform(0.01, 0.2)]), 3),
         "_EnableSpecularLight": 0 if ground else 1, "_SpecularColor": rand_color(r, 0.3, 1.0),
         "_SpecularSmoothness": round(r.uniform(0.001, 0.02), 4), "_SpecularIntensity": round(r.uniform(4, 32), 2),
         "_EnableRimlight": 0 if ground else 1, "_RimColor": rand_color(r, 0.3, 1.0),
         "_RimSmoothness": round(r.uniform(0.01, 0.2), 3), "_RimAmount": round(r.uniform(0.2, 0.8), 3),
         "_RimIntensity": round(r.uniform(0.3, 1.0), 3), "_EnableOutline": 0, "_EnableCastShadows": 1}
    return {"format": "toonkit.material", "version": 1, "shader": "HBToon", "name": name, "properties": p}

def make_case(r, d, segments, rings):
    two = r.random() < 0.6
    spheres = [{"name": "Ball0", "material": "Ball0", "mesh": 0, "t": [0, 1.0, 0], "s": 1.0}]
    if two:
        spheres[0]["t"] = [-1.1, 1.0, 0]
        spheres.append({"name": "Ball1", "material": "Ball1", "mesh": 0, "t": [1.1, 0.8, -0.4], "s": 0.8})
    nodes = spheres + [{"name": "Ground", "material": "Ground", "mesh": 1, "t": [0, 0, 0]}]
    # the usual camera of the bundled scenes stands ~5.4 (one sphere) to ~7.5 (scales) away;
    # half that, looking at the spheres
    target = [0, 0.85, 0]
    az, el = r.uniform(-1.0, 1.0), r.uniform(0.25, 0.6)
    dist = (2.7 if not two else 3.6) * r.uniform(0.9, 1.1)
    cam = [target[0] + dist * math.cos(el) * math.sin(az), target[1] + dist * math.sin(el),
           target[2] + dist * math.cos(el) * math.cos(az)]
    laz, lel = r.uniform(-2.5, 2.5), r.uniform(0.4, 1.2)
    light = [math.cos(lel) * math.sin(laz), math.sin(lel), math.cos(lel) * math.cos(laz)]
    write_gltf(os.path.join(d, "scene.gltf"), [uv_sphere(segments, rings), plane(6.0)], nodes,
               (cam, target, 0.8 if two else 0.75), light, [1.0, round(r.uniform(0.85, 1), 3), round(r.uniform(0.8, 1), 3)])
    args = []
    for n in nodes:
        m = rand_material(r, n["material"], n["name"] == "Ground")
        p = os.path.join(d, n["material"] + ".json")
        with open(p, "w") as f: json.dump(m, f, indent=1)
        args += ["--material", "%s=%s" % (n["material"], p)]
    return args

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("toonkit"); ap.add_argument("out")
    ap.add_argument("--cases", type=int, default=6); ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--size", default="480x480"); ap.add_argument("--renderers", default="pov,blender")
    ap.add_argument("--segments", default="64,40")
    ap.add_argument("--thresholds", default=os.path.join(os.path.dirname(__file__), "..", "thresholds"))
    ap.add_argument("--reuse", action="store_true", help="keep the cases already generated in OUT")
    a = ap.parse_args()
    w, h = a.size.split("x"); seg, rings = (int(v) for v in a.segments.split(","))
    rows = []
    for i in range(a.cases):
        r = random.Random(a.seed * 1000 + i)
        d = os.path.join(a.out, "case%02d" % i); os.makedirs(d, exist_ok=True)
        args = make_case(r, d, seg, rings)
        scene = [os.path.join(d, "scene.gltf"), "--width", w, "--height", h] + args
        subprocess.run([a.toonkit, "render"] + scene + ["-o", os.path.join(d, "toonkit.png")], check=True)
        for ren in a.renderers.split(","):
            ext = "pov" if ren == "pov" else "py"
            img = os.path.join(d, ren + ".png")
            t0 = time.time()
            subprocess.run([a.toonkit, "export", ren] + scene + ["-o", os.path.join(d, "scene." + ext), "--render", img,
                            "--timeout", "1200"], check=True, stdout=subprocess.DEVNULL)
            t = time.time() - t0
            rep = os.path.join(d, "report_" + ren)
            p = subprocess.run([a.toonkit, "diff", os.path.join(d, "toonkit.png"), img, "--report", rep,
                                "--thresholds", os.path.join(a.thresholds, ren + ".json")], capture_output=True, text=True)
            m = json.load(open(os.path.join(rep, "metrics.json")))["metrics"]
            verdict = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "?"
            row = "case%02d %-7s differing %.3f%%  mean %.3f  bias %.2f  time %.1fs  %s" % (
                i, ren, m["differing_percent"], m["mean_abs"], m["max_region_bias"], t, verdict)
            print(row, flush=True); rows.append(row)
    with open(os.path.join(a.out, "summary.txt"), "w") as f: f.write("\n".join(rows) + "\n")

if __name__ == "__main__":
    main()
