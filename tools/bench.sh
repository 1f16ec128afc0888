#!/usr/bin/env bash
# tools/bench.sh [--quick]: the performance issue's measurements, on this machine, in one run.
#
#  1. Google Benchmark (build/bench/toonkit_bench): every scene at 1920x1080, 1 and 2
#     threads, 5 repetitions; median and minimum per pass, triangles/s, shaded pixels/s.
#  2. The headline scene as a .glb (toonkit_gen_assets --bench), welded (24 MB) and seamed as
#     exporters write it (28 MB), through `toonkit render --stats`: load, render and write of
#     7 processes each, whole-process time and peak resident memory.
#  3. Start-up: CPU time and peak RSS of `toonkit --version`, of a tiny render (64×48) and of
#     `povray --version`, 20 processes each (rusage of each child).
#  4. Mesa's llvmpipe drawing the same three passes (build/bench/toonkit_gl_reference, when
#     built) on both headline scenes, LP_NUM_THREADS = the core count, median of 10 frames;
#     then five turns, each toonkit's welded, seamed and textured headlines and the seamed
#     .glb itself (Google Benchmark, 3 repetitions), then llvmpipe's seamed .glb: the median
#     of the turns' ratios (llvmpipe / toonkit on the same .glb, seamed / welded, textured /
#     welded) is the acceptance figure.
#     Where Blender is installed, the same turns also time both on the headline as Blender's
#     own exporter writes it (tools/blender_headline.py, made once): Blender's UV sphere, its
#     triangle order and its seam.
#  5. The seamed headline scene through the exporters: POV-Ray and Blender (EEVEE) render it
#     at 1920x1080; each whole process is timed, export included.
#
# Writes build/bench/report.md (the README's tables and the issue's acceptance ratios) and
# build/bench/*.json. --quick: 2 repetitions, 3 CLI runs, no POV-Ray, Blender or turns.
# TOONKIT_BENCH_REUSE=1 keeps the Google Benchmark results of the last run;
# TOONKIT_BENCH_FILTER=regex runs only those benchmarks; TOONKIT_BENCH_TURNS=n, n paired
# turns instead of 5.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[[ ${1:-} == --quick ]] && quick=1
turns=${TOONKIT_BENCH_TURNS:-5}
[[ $turns =~ ^[1-9][0-9]*$ ]] || {
  echo "toonkit bench: TOONKIT_BENCH_TURNS must be a positive integer, not '$turns'" >&2
  exit 2
}
build=build
out=$build/bench
[[ -x $build/toonkit && -x $build/bench/toonkit_bench && -x $build/toonkit_gen_assets ]] || tools/build.sh
mkdir -p "$out"
reps=5 runs=7
((quick)) && reps=2 runs=3

welded=$out/sphere_1m.glb seamed=$out/sphere_1m_seamed.glb
[[ -f $welded && -f $seamed ]] || "$build/toonkit_gen_assets" --bench "$out"
mats=(--material "Ball=assets/materials/ball.json" --material "Ground=assets/materials/ground.json")
# The headline as an artist's file is made: Blender's UV sphere and glTF exporter.
blender_glb=$out/sphere_1m_blender.glb
if [[ ! -f $blender_glb ]] && ((!quick)) && command -v blender >/dev/null; then
  echo "toonkit bench: the headline as Blender writes it (tools/blender_headline.py, about 1.5 minutes, once)" >&2
  if blender -b --factory-startup -P tools/blender_headline.py -- "$out/blender_headline.tmp.glb" >"$out/blender_headline.log" 2>&1 &&
    [[ -s $out/blender_headline.tmp.glb ]]; then
    mv "$out/blender_headline.tmp.glb" "$blender_glb"
  else
    echo "toonkit bench: Blender could not write it ($out/blender_headline.log), skipped" >&2
  fi
fi
kinds=(welded seamed)
declare -A file_of=([welded]=$welded [seamed]=$seamed)
if [[ -f $blender_glb ]]; then
  kinds+=(blender)
  file_of[blender]=$blender_glb
fi

if [[ ${TOONKIT_BENCH_REUSE:-0} == 1 && -f $out/raster.json ]]; then
  echo "toonkit bench: reusing $out/raster.json" >&2
else
  echo "toonkit bench: Google Benchmark, $reps repetitions (a few minutes)" >&2
  "$build/bench/toonkit_bench" --scene "$seamed" "${mats[@]}" ${TOONKIT_BENCH_FILTER:+--benchmark_filter=$TOONKIT_BENCH_FILTER} --benchmark_repetitions=$reps --benchmark_report_aggregates_only=true \
    --benchmark_out="$out/raster.json" --benchmark_out_format=json >/dev/null
fi

size=(--width 1920 --height 1080)

echo "toonkit bench: toonkit render, $runs processes per scene" >&2
: >"$out/cli.jsonl"
for kind in "${kinds[@]}"; do
  scene=${file_of[$kind]}
  for i in $(seq "$runs"); do
    /usr/bin/time -f '{"elapsed_s": %e, "maxrss_kb": %M}' -o "$out/time.json" \
      "$build/toonkit" render "$scene" "${mats[@]}" "${size[@]}" --stats -o "$out/toonkit_$kind.png" >"$out/stats.json" 2>/dev/null
    python3 -c 'import json,sys; a=json.load(open(sys.argv[1])); a.update(json.load(open(sys.argv[2]))); a["scene"]=sys.argv[3]; print(json.dumps(a))' \
      "$out/stats.json" "$out/time.json" "$kind" >>"$out/cli.jsonl"
  done
done
/usr/bin/time -f '{"elapsed_s": %e, "maxrss_kb": %M}' -o "$out/idle.json" "$build/toonkit" --version >/dev/null

echo "toonkit bench: start-up, 20 processes each" >&2
python3 - "$out/startup.json" "$build/toonkit" <<'EOF2'
import json, os, shutil, statistics, subprocess, sys
out, toonkit = sys.argv[1], sys.argv[2]
tiny = os.path.join(os.path.dirname(out), "tiny.png")
cases = {"toonkit --version": [toonkit, "--version"],
         "toonkit render, 64x48 sphere_ground.gltf": [toonkit, "render", "assets/sphere_ground.gltf",
                                                      "--width", "64", "--height", "48", "-o", tiny]}
if shutil.which("povray"): cases["povray --version"] = ["povray", "--version"]
result = {}
for name, cmd in cases.items():
    cpu, rss = [], []
    for _ in range(20):
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(p.pid, 0)
        cpu.append((usage.ru_utime + usage.ru_stime) * 1000)
        rss.append(usage.ru_maxrss)
    result[name] = {"cpu_ms": statistics.median(cpu), "cpu_ms_min": min(cpu), "maxrss_kb": statistics.median(rss)}
json.dump(result, open(out, "w"))
EOF2

: >"$out/gl.jsonl"
if [[ -x $build/bench/toonkit_gl_reference ]]; then
  echo "toonkit bench: llvmpipe reference, ${kinds[*]}" >&2
  for kind in "${kinds[@]}"; do
    scene=${file_of[$kind]}
    LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe LP_NUM_THREADS=$(nproc) \
      "$build/bench/toonkit_gl_reference" "$scene" "${mats[@]}" "${size[@]}" --frames 10 \
      --png "$out/llvmpipe_$kind.png" 2>"$out/gl_$kind.log" |
      python3 -c 'import json,sys; a=json.loads(sys.stdin.read()); a["kind"]=sys.argv[1]; print(json.dumps(a))' "$kind" >>"$out/gl.jsonl" ||
      echo "toonkit bench: llvmpipe reference failed ($out/gl_$kind.log)" >&2
  done
else
  echo "toonkit bench: build/bench/toonkit_gl_reference not built (libegl-dev, libgles-dev), skipped" >&2
fi
# The acceptance's frame ratios again in turns, five times: the machine's speed drifts within
# a run (by half, some hours; the ratio moved between 9x and 16x within an hour), and the full
# runs above measure the frames minutes apart. A
# turn is toonkit's welded, seamed and textured headlines and the seamed .glb itself
# (Google Benchmark, one process), then llvmpipe's seamed .glb.
: >"$out/paired.jsonl"
if ((!quick)); then
  echo "toonkit bench: the headlines, $turns turns of toonkit and llvmpipe" >&2
  for turn in $(seq "$turns"); do
    toonkit=$("$build/bench/toonkit_bench" --scene "$seamed" "${mats[@]}" \
      --benchmark_filter='^BM_(Headline(Seamed|Textured)?|SceneFile)/threads:2/' \
      --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_format=json 2>/dev/null |
      python3 -c 'import json,sys; m={b["run_name"].split("/")[0]: b["real_time"] for b in json.load(sys.stdin)["benchmarks"] if b.get("aggregate_name") == "median"}; print(json.dumps({"file_ms": m["BM_SceneFile"], "toonkit_ms": m["BM_HeadlineSeamed"], "welded_ms": m["BM_Headline"], "textured_ms": m["BM_HeadlineTextured"]}))')
    llvmpipe_ms=null
    if [[ -x $build/bench/toonkit_gl_reference ]]; then
      llvmpipe_ms=$(LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe LP_NUM_THREADS=$(nproc) \
        "$build/bench/toonkit_gl_reference" "$seamed" "${mats[@]}" "${size[@]}" --frames 10 2>/dev/null |
        python3 -c 'import json,sys; print(json.loads(sys.stdin.read())["median_ms"])')
    fi
    # The Blender-written file: toonkit's frame of it, then llvmpipe's.
    blender_ms=null llvmpipe_blender_ms=null
    if [[ -f $blender_glb ]]; then
      blender_ms=$("$build/bench/toonkit_bench" --scene "$blender_glb" "${mats[@]}" \
        --benchmark_filter='^BM_SceneFile/threads:2/' \
        --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_format=json 2>/dev/null |
        python3 -c 'import json,sys; print([b["real_time"] for b in json.load(sys.stdin)["benchmarks"] if b.get("aggregate_name") == "median"][0])')
      if [[ -x $build/bench/toonkit_gl_reference ]]; then
        llvmpipe_blender_ms=$(LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe LP_NUM_THREADS=$(nproc) \
          "$build/bench/toonkit_gl_reference" "$blender_glb" "${mats[@]}" "${size[@]}" --frames 10 2>/dev/null |
          python3 -c 'import json,sys; print(json.loads(sys.stdin.read())["median_ms"])')
      fi
    fi
    python3 -c 'import json,sys; a=json.loads(sys.argv[2]); a["turn"]=int(sys.argv[1]); a["llvmpipe_ms"]=json.loads(sys.argv[3]); a["blender_file_ms"]=json.loads(sys.argv[4]); a["llvmpipe_blender_ms"]=json.loads(sys.argv[5]); print(json.dumps(a))' \
      "$turn" "$toonkit" "$llvmpipe_ms" "$blender_ms" "$llvmpipe_blender_ms" >>"$out/paired.jsonl"
  done
fi
scene=$seamed

: >"$out/external.jsonl"
if ((!quick)); then
  for renderer in pov blender; do
    if ! command -v "$([[ $renderer == pov ]] && echo povray || echo blender)" >/dev/null; then
      echo "toonkit bench: $renderer is not installed, skipped" >&2
      continue
    fi
    echo "toonkit bench: $renderer, export and render (POV-Ray ~15 s, Blender ~25 s)" >&2
    ext=$([[ $renderer == pov ]] && echo pov || echo py)
    mkdir -p "$out/$renderer"
    start=$(date +%s.%N)
    /usr/bin/time -f '{"elapsed_s": %e, "maxrss_kb": %M}' -o "$out/time.json" \
      "$build/toonkit" export "$renderer" "$scene" "${mats[@]}" "${size[@]}" -o "$out/$renderer/scene.$ext" \
      --render "$out/$renderer.png" --timeout 900 2>"$out/$renderer.log"
    end=$(date +%s.%N)
    python3 -c 'import json,sys; a=json.load(open(sys.argv[1])); print(json.dumps({"renderer": sys.argv[2], "whole_s": float(sys.argv[4]) - float(sys.argv[3]), "toonkit_maxrss_kb": a["maxrss_kb"]}))' \
      "$out/time.json" "$renderer" "$start" "$end" >>"$out/external.jsonl"
  done
fi

python3 - "$out" "$build/toonkit" <<'EOF'
import json, os, platform, statistics, subprocess, sys
out, toonkit = sys.argv[1], sys.argv[2]
raster = json.load(open(os.path.join(out, "raster.json")))
cli = [json.loads(l) for l in open(os.path.join(out, "cli.jsonl"))]
idle = json.load(open(os.path.join(out, "idle.json")))
ext = [json.loads(l) for l in open(os.path.join(out, "external.jsonl")) if l.strip()]
startup = json.load(open(os.path.join(out, "startup.json")))
gl = {g["kind"]: g for g in (json.loads(l) for l in open(os.path.join(out, "gl.jsonl")) if l.strip())}
paired = [json.loads(l) for l in open(os.path.join(out, "paired.jsonl")) if l.strip()]

def cpu():
    for l in open("/proc/cpuinfo"):
        if l.startswith("model name"): return l.split(":", 1)[1].strip()
    return platform.processor()

agg = {}
for b in raster["benchmarks"]:
    if b.get("run_type") != "aggregate": continue
    agg.setdefault(b["run_name"], {})[b["aggregate_name"]] = b

names = [("BM_Headline", "headline: 1M-triangle sphere + ground, shadow + outline + toon"),
         ("BM_HeadlineSeamed", "the same sphere seamed as exporters write it"),
         ("BM_SceneFile", "the seamed sphere's .glb, its camera and light, ball.json and ground.json (what llvmpipe draws)"),
         ("BM_HeadlineTextured", "the headline with both materials textured (512² PNG)"),
         ("BM_HeadlineSmoothOutline", "the seamed headline, its outline on smooth normals"),
         ("BM_NoShadowNoOutline", "the same without shadows and outline"),
         ("BM_Tiny20px", "the sphere 20 px across (sub-pixel triangles)"),
         ("BM_FullScreenFill", "full-screen toon fill"),
         ("BM_ShadowPass2048", "2048² shadow pass alone (1M triangles)"),
         ("BM_DeriveTopology", "the seamed sphere's load-time topology (`deriveTopology()`)"),
         ("BM_LocalOrder", "the seamed sphere's triangles shuffled, put in a local order at load (`localOrder()`, after the scatter test)"),
         ("BM_DecodeTexture", "the textured headline's 512² PNG decoded into a texture (one thread)"),
         ("BM_Overlap_FrontToBack", "10,000 overlapping 130 px triangles, front to back"),
         ("BM_Overlap_BackToFront", "the same, back to front")]
def ms(a, key="real_time"): return a[key]
def rate(v): return "–" if not v else (f"{v/1e6:.1f} M" if v >= 1e6 else f"{v/1e3:.0f} k" if v >= 1e3 else f"{v:.0f}")
lines = []
lines.append(f"Machine: {os.cpu_count()} cores of an {cpu()}, Debian 12, "
             f"{subprocess.run(['g++', '--version'], capture_output=True, text=True).stdout.splitlines()[0]}, "
             f"{subprocess.run([toonkit, '--version'], capture_output=True, text=True).stdout.strip()}; "
             f"{raster['context']['date'][:10]}. Median (minimum) of {agg['BM_Headline/threads:2/real_time']['median']['repetitions']} repetitions.")
lines.append("")
lines.append("| scene | 1 thread | 2 threads | per pass, 2 threads (ms) | triangles/s | shaded pixels/s |")
lines.append("| --- | --- | --- | --- | --- | --- |")
for key, label in names:
    one, two = agg.get(f"{key}/threads:1/real_time"), agg.get(f"{key}/threads:2/real_time")
    if not one or not two: continue
    med, mn = two["median"], two["min"]
    passes = ", ".join(f"{n} {med[c]:.1f}" for c, n in [("vertex_ms", "vertices"), ("shadow_ms", "shadow"), ("main_ms", "main"), ("project_ms", "project"), ("bin_ms", "bin"), ("raster_ms", "raster"), ("closed_ms", "closed test"), ("shadow_indices_ms", "shadow indices"), ("clusters_ms", "clusters"), ("run_vertices_ms", "run stretches"), ("scatter_test_ms", "scatter test")] if c in med and med[c] > 0)
    lines.append(f"| {label} | {one['median']['real_time']:.1f} ({one['min']['real_time']:.1f}) ms | "
                 f"{med['real_time']:.1f} ({mn['real_time']:.1f}) ms | {passes or '–'} | "
                 f"{rate(med.get('triangles/s'))} | {rate(med.get('shaded_px/s'))} |")
lines.append("")
def median(rows, k): return statistics.median(r[k] for r in rows)
def mm(rows, k, digits=1):
    v = sorted(r[k] for r in rows)
    return f"{statistics.median(v):.{digits}f} ({v[0]:.{digits}f})"
by_scene = {kind: [r for r in cli if r.get("scene") == kind] for kind in ("welded", "seamed", "blender")}
shown_kind = {"welded": "welded", "seamed": "seamed", "blender": "seamed, as Blender writes it"}
lines.append(f"`toonkit render` of the headline scene as a .glb, {len(by_scene['welded'])} processes per scene, median (minimum):")
lines.append("")
lines.append("| scene | load_ms | render_ms | write_ms | vertex / shadow / main ms | whole process | peak RSS |")
lines.append("| --- | --- | --- | --- | --- | --- | --- |")
for kind, rows in by_scene.items():
    if not rows: continue
    lines.append(f"| {shown_kind[kind]} | {mm(rows, 'load_ms')} | {mm(rows, 'render_ms')} | {mm(rows, 'write_ms')} | "
                 f"{median(rows, 'vertex_ms'):.1f} / {median(rows, 'shadow_ms'):.1f} / {median(rows, 'main_ms'):.1f} | "
                 f"{mm(rows, 'elapsed_s', 2)} s | {statistics.median(r['maxrss_kb'] for r in rows)/1024:.0f} MB |")
lines.append("")
lines.append("Start-up, 20 processes each, CPU time (user + system) and peak RSS, median (minimum):")
lines.append("")
lines.append("| command | CPU | peak RSS |")
lines.append("| --- | --- | --- |")
for name, v in startup.items():
    lines.append(f"| `{name}` | {v['cpu_ms']:.1f} ({v['cpu_ms_min']:.1f}) ms | {v['maxrss_kb']/1024:.0f} MB |")
if gl:
    lines.append("")
    lines.append(f"Mesa llvmpipe, the same three passes at 1920×1080 (`toonkit_gl_reference`, "
                 f"{next(iter(gl.values()))['gl_renderer']}, LP_NUM_THREADS={next(iter(gl.values()))['lp_num_threads']}), "
                 "median (minimum) of 10 frames after a first one:")
    lines.append("")
    lines.append("| scene | frame | first frame | upload |")
    lines.append("| --- | --- | --- | --- |")
    for kind, g in gl.items():
        lines.append(f"| {shown_kind[kind]} | {g['median_ms']:.1f} ({g['min_ms']:.1f}) ms | {g['first_frame_ms']:.0f} ms | {g['upload_ms']:.0f} ms |")
if ext:
    lines.append("")
    lines.append("The seamed scene, whole process (export included) at 1920×1080:")
    lines.append("")
    lines.append("| renderer | whole process |")
    lines.append("| --- | --- |")
    if by_scene["seamed"]:
        lines.append(f"| toonkit | {median(by_scene['seamed'], 'elapsed_s'):.2f} s |")
    for e in ext:
        lines.append(f"| {'POV-Ray 3.7' if e['renderer'] == 'pov' else 'Blender 3.4 EEVEE'} | {e['whole_s']:.1f} s |")

# The issue's acceptance: ratios from this one run, so that the machine's speed cancels out.
# toonkit's frames are Google Benchmark's when it has both headlines, render_ms otherwise:
# both from the same source.
gb = {k: agg.get(f"{name}/threads:2/real_time") for k, name in (("welded", "BM_Headline"), ("seamed", "BM_HeadlineSeamed"))}
def frame_ms(kind):
    if all(gb.values()): return gb[kind]["median"]["real_time"], "Google Benchmark"
    rows = by_scene[kind]
    return (median(rows, "render_ms"), "render_ms") if rows else (None, "")
ratios = []
seamed_ms, seamed_src = frame_ms("seamed")
welded_ms, welded_src = frame_ms("welded")
# With the paired turns, the median of their ratios is the measure, each turn shown.
def paired_ratio(num, den):
    turns = [p for p in paired if p.get(num) and p.get(den)]
    if not turns: return None
    values = sorted(p[num] / p[den] for p in turns)
    shown = ", ".join(f"{p[num]:.1f} / {p[den]:.1f} ms" for p in turns)
    return values[len(values) // 2], values[0], values[-1], shown, len(turns)
# The acceptance: both renderers on the same file, with its camera and light and the same
# materials (BM_SceneFile); the in-memory headline (BM_HeadlineSeamed, the README's history)
# for comparison.
file_turns = paired_ratio("llvmpipe_ms", "file_ms")
if file_turns:
    r, lo, hi, shown, n = file_turns
    ratios.append((f"headline frame, seamed .glb: llvmpipe / toonkit on the same file, the median of {n} paired turns", f"{shown} (Google Benchmark's BM_SceneFile, llvmpipe's median of 10 frames)", f"{r:.1f}× ({lo:.1f}–{hi:.1f}×)", "≥ 12× (goal 24×)", r >= 12))
blender_turns = paired_ratio("llvmpipe_blender_ms", "blender_file_ms")
if blender_turns:
    r, lo, hi, shown, n = blender_turns
    ratios.append((f"headline frame, the same scene as Blender's own UV sphere and glTF exporter write it: llvmpipe / toonkit on that file, the median of {n} paired turns", f"{shown} (Google Benchmark's BM_SceneFile, llvmpipe's median of 10 frames)", f"{r:.1f}× ({lo:.1f}–{hi:.1f}×)", "≥ 12× (goal 24×)", r >= 12))
gl_turns = paired_ratio("llvmpipe_ms", "toonkit_ms")
if gl_turns:
    r, lo, hi, shown, n = gl_turns
    ratios.append((f"headline frame, seamed: llvmpipe / toonkit's in-memory headline, the median of {n} paired turns", f"{shown} (Google Benchmark's BM_HeadlineSeamed, llvmpipe's median of 10 frames)", f"{r:.1f}× ({lo:.1f}–{hi:.1f}×)", "(for comparison)" if file_turns else "≥ 12× (goal 24×)", None if file_turns else r >= 12))
if seamed_ms and "seamed" in gl:
    r = gl["seamed"]["median_ms"] / seamed_ms
    ratios.append(("headline frame, seamed: llvmpipe / toonkit" + (", the full runs above" if paired else ""), f"{gl['seamed']['median_ms']:.1f} / {seamed_ms:.1f} ms ({seamed_src})", f"{r:.1f}×", "(for comparison)" if paired else "≥ 12× (goal 24×)", None if paired else r >= 12))
# For a view of what one `toonkit render` process feels: its only frame (render_ms, buffers
# faulted in) against llvmpipe's first (its shaders compiled). Not the acceptance's measure,
# which is the steady frame above.
if by_scene["seamed"] and "seamed" in gl:
    t = median(by_scene["seamed"], "render_ms")
    r = gl["seamed"]["first_frame_ms"] / t
    ratios.append(("a process's first frame, seamed: llvmpipe's first / `toonkit render` render_ms", f"{gl['seamed']['first_frame_ms']:.0f} / {t:.1f} ms", f"{r:.1f}×", "(for comparison)", None))
seam_turns = paired_ratio("toonkit_ms", "welded_ms")
if seam_turns:
    r, lo, hi, shown, n = seam_turns
    ratios.append((f"seamed / welded frame, the median of {n} paired turns", f"{shown} (Google Benchmark)", f"{r:.2f}× ({lo:.2f}–{hi:.2f}×)", "≤ 1.15×", r <= 1.15))
if seamed_ms and welded_ms:
    r = seamed_ms / welded_ms
    ratios.append(("seamed / welded frame" + (", the full runs above" if seam_turns else ""), f"{seamed_ms:.1f} / {welded_ms:.1f} ms ({seamed_src})", f"{r:.2f}×", "(for comparison)" if seam_turns else "≤ 1.15×", None if seam_turns else r <= 1.15))
if "povray --version" in startup:
    a, b = startup["toonkit --version"]["cpu_ms"], startup["povray --version"]["cpu_ms"]
    ratios.append(("`toonkit --version` / `povray --version` CPU", f"{a:.1f} / {b:.1f} ms", f"{a/b:.2f}×", "≤ 2×", a / b <= 2))
pov = [e for e in ext if e["renderer"] == "pov"]
if pov and by_scene["seamed"]:
    t = median(by_scene["seamed"], "elapsed_s")
    r = pov[0]["whole_s"] / t
    ratios.append(("export pov + povray / toonkit render, whole process", f"{pov[0]['whole_s']:.1f} / {t:.2f} s", f"{r:.0f}×", "≥ 50×", r >= 50))
# Issue 16's bound: the textured headline frame against the untextured one. The renderer
# decodes the image in its first frame only; that frame is given too.
tex, plain = agg.get("BM_HeadlineTextured/threads:2/real_time"), gb["welded"]
tex_ratios = []
tex_turns = paired_ratio("textured_ms", "welded_ms")
if tex_turns:
    r, lo, hi, shown, n = tex_turns
    tex_ratios.append((f"textured / untextured headline frame (issue #16), the median of {n} paired turns", f"{shown} (Google Benchmark)", f"{r:.2f}× ({lo:.2f}–{hi:.2f}×)", "≤ 1.3×", r <= 1.3))
if tex and plain:
    t, u = tex["median"]["real_time"], plain["median"]["real_time"]
    decoding = tex["median"].get("decoding_frame_ms", 0.0)
    tex_ratios.append(("textured / untextured headline frame (issue #16)" + (", the full runs above" if tex_turns else ""), f"{t:.1f} / {u:.1f} ms (Google Benchmark)", f"{t/u:.2f}×", "(for comparison)" if tex_turns else "≤ 1.3×", None if tex_turns else t / u <= 1.3))
    if decoding:
        tex_ratios.append(("the same, a frame that decodes the image (its buffers warm)", f"{decoding:.1f} / {u:.1f} ms", f"{decoding/u:.2f}×", "≤ 1.3×", decoding / u <= 1.3))
if ratios:
    lines.append("")
    lines.append("Acceptance of the start-up and speed issue (#18), from this run:")
    lines.append("")
    lines.append("| ratio | measured | ratio | wanted | |")
    lines.append("| --- | --- | --- | --- | --- |")
    for name, measured, value, wanted, ok in ratios + tex_ratios:
        lines.append(f"| {name} | {measured} | {value} | {wanted} | {'' if ok is None else 'met' if ok else 'not met'} |")
report = "\n".join(lines) + "\n"
open(os.path.join(out, "report.md"), "w").write(report)
print(report)
EOF
