#!/usr/bin/env bash
# tools/bench.sh [--quick]: the performance issue's measurements, on this machine, in one run.
#
#  1. Google Benchmark (build/bench/toonkit_bench): every scene at 1920x1080, 1 and 2
#     threads, 5 repetitions; median and minimum per pass, triangles/s, shaded pixels/s.
#  2. The headline scene as a 24 MB .glb (toonkit_gen_assets --bench) through
#     `toonkit render --stats`: load, render and write of 7 processes, whole-process time
#     and peak resident memory, and the resident memory of a process that renders nothing.
#  3. The same scene through the exporters: POV-Ray and Blender (EEVEE) render it at
#     1920x1080; each whole process is timed, export included.
#
# Writes build/bench/report.md (the README's tables) and build/bench/*.json. --quick: 2
# repetitions, 3 CLI runs, no POV-Ray or Blender. TOONKIT_BENCH_REUSE=1 keeps the Google
# Benchmark results of the last run; TOONKIT_BENCH_FILTER=regex runs only those benchmarks.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[[ ${1:-} == --quick ]] && quick=1
build=build
out=$build/bench
[[ -x $build/toonkit && -x $build/bench/toonkit_bench && -x $build/toonkit_gen_assets ]] || tools/build.sh
mkdir -p "$out"
reps=5 runs=7
((quick)) && reps=2 runs=3

if [[ ${TOONKIT_BENCH_REUSE:-0} == 1 && -f $out/raster.json ]]; then
  echo "toonkit bench: reusing $out/raster.json" >&2
else
  echo "toonkit bench: Google Benchmark, $reps repetitions (a few minutes)" >&2
  "$build/bench/toonkit_bench" ${TOONKIT_BENCH_FILTER:+--benchmark_filter=$TOONKIT_BENCH_FILTER} --benchmark_repetitions=$reps --benchmark_report_aggregates_only=true \
    --benchmark_out="$out/raster.json" --benchmark_out_format=json >/dev/null
fi

scene=$out/sphere_1m.glb
[[ -f $scene ]] || "$build/toonkit_gen_assets" --bench "$out"
mats=(--material "Ball=assets/materials/ball.json" --material "Ground=assets/materials/ground.json")
size=(--width 1920 --height 1080)

echo "toonkit bench: toonkit render, $runs processes" >&2
: >"$out/cli.jsonl"
for i in $(seq "$runs"); do
  /usr/bin/time -f '{"elapsed_s": %e, "maxrss_kb": %M}' -o "$out/time.json" \
    "$build/toonkit" render "$scene" "${mats[@]}" "${size[@]}" --stats -o "$out/toonkit.png" >"$out/stats.json" 2>/dev/null
  python3 -c 'import json,sys; a=json.load(open(sys.argv[1])); a.update(json.load(open(sys.argv[2]))); print(json.dumps(a))' \
    "$out/stats.json" "$out/time.json" >>"$out/cli.jsonl"
done
/usr/bin/time -f '{"elapsed_s": %e, "maxrss_kb": %M}' -o "$out/idle.json" "$build/toonkit" --version >/dev/null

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

python3 - "$out" <<'EOF'
import json, os, platform, statistics, subprocess, sys
out = sys.argv[1]
raster = json.load(open(os.path.join(out, "raster.json")))
cli = [json.loads(l) for l in open(os.path.join(out, "cli.jsonl"))]
idle = json.load(open(os.path.join(out, "idle.json")))
ext = [json.loads(l) for l in open(os.path.join(out, "external.jsonl")) if l.strip()]

def cpu():
    for l in open("/proc/cpuinfo"):
        if l.startswith("model name"): return l.split(":", 1)[1].strip()
    return platform.processor()

agg = {}
for b in raster["benchmarks"]:
    if b.get("run_type") != "aggregate": continue
    agg.setdefault(b["run_name"], {})[b["aggregate_name"]] = b

names = [("BM_Headline", "headline: 1M-triangle sphere + ground, shadow + outline + toon"),
         ("BM_NoShadowNoOutline", "the same without shadows and outline"),
         ("BM_Tiny20px", "the sphere 20 px across (sub-pixel triangles)"),
         ("BM_FullScreenFill", "full-screen toon fill"),
         ("BM_ShadowPass2048", "2048² shadow pass alone (1M triangles)"),
         ("BM_Overlap_FrontToBack", "10,000 overlapping 130 px triangles, front to back"),
         ("BM_Overlap_BackToFront", "the same, back to front")]
def ms(a, key="real_time"): return a[key]
def rate(v): return "–" if not v else (f"{v/1e6:.1f} M" if v >= 1e6 else f"{v/1e3:.0f} k" if v >= 1e3 else f"{v:.0f}")
lines = []
lines.append(f"Machine: {os.cpu_count()} cores of an {cpu()}, Debian 12, "
             f"{subprocess.run(['g++', '--version'], capture_output=True, text=True).stdout.splitlines()[0]}; "
             f"{raster['context']['date'][:10]}. Median (minimum) of {agg['BM_Headline/threads:2/real_time']['median']['repetitions']} repetitions.")
lines.append("")
lines.append("| scene | 1 thread | 2 threads | per pass, 2 threads (ms) | triangles/s | shaded pixels/s |")
lines.append("| --- | --- | --- | --- | --- | --- |")
for key, label in names:
    one, two = agg.get(f"{key}/threads:1/real_time"), agg.get(f"{key}/threads:2/real_time")
    if not one or not two: continue
    med, mn = two["median"], two["min"]
    passes = ", ".join(f"{n} {med[c]:.1f}" for c, n in [("vertex_ms", "vertices"), ("shadow_ms", "shadow"), ("main_ms", "main")] if c in med and med[c] > 0)
    lines.append(f"| {label} | {one['median']['real_time']:.1f} ({one['min']['real_time']:.1f}) ms | "
                 f"{med['real_time']:.1f} ({mn['real_time']:.1f}) ms | {passes or '–'} | "
                 f"{rate(med.get('triangles/s'))} | {rate(med.get('shaded_px/s'))} |")
lines.append("")
def mm(k):
    v = sorted(r[k] for r in cli)
    return f"{statistics.median(v):.1f} ({v[0]:.1f})"
rss = sorted(r["maxrss_kb"] for r in cli)
lines.append(f"`toonkit render` of the headline scene as a .glb, {len(cli)} processes, median (minimum):")
lines.append("")
lines.append("| load_ms | render_ms | write_ms | vertex / shadow / main ms | whole process | peak RSS | RSS of `toonkit --version` |")
lines.append("| --- | --- | --- | --- | --- | --- | --- |")
lines.append(f"| {mm('load_ms')} | {mm('render_ms')} | {mm('write_ms')} | "
             f"{statistics.median(r['vertex_ms'] for r in cli):.1f} / {statistics.median(r['shadow_ms'] for r in cli):.1f} / {statistics.median(r['main_ms'] for r in cli):.1f} | "
             f"{mm('elapsed_s')} s | {statistics.median(rss)/1024:.0f} MB | {idle['maxrss_kb']/1024:.0f} MB |")
if ext:
    lines.append("")
    lines.append("The same scene, whole process (export included) at 1920×1080:")
    lines.append("")
    lines.append("| renderer | whole process |")
    lines.append("| --- | --- |")
    lines.append(f"| toonkit | {statistics.median(r['elapsed_s'] for r in cli):.2f} s |")
    for e in ext:
        lines.append(f"| {'POV-Ray 3.7' if e['renderer'] == 'pov' else 'Blender 3.4 EEVEE'} | {e['whole_s']:.1f} s |")
report = "\n".join(lines) + "\n"
open(os.path.join(out, "report.md"), "w").write(report)
print(report)
EOF
