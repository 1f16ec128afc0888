#!/usr/bin/env bash
# convert.sh TOONKIT BATCH_DIR OUT_DIR [SEED_DIR]
# The batch holds 8 good materials (one library of two, two names that clash once
# sanitised, one out-of-range value) and 2 bad ones. Checks the summary, the exit status with
# and without --keep-going, the JSON files, that the POV-Ray include parses and that the
# Blender library holds every material. With SEED_DIR (the original Unity project's
# materials, when present): 27 converted and Wavy.mat refused.
set -u
toonkit=$1 batch=$2 out=$3 seed=${4:-}
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$(dirname "$out")"
"$toonkit" convert "$batch" -o "$out/a" > "$out.a.txt" 2> "$out.a.err"; status=$?
cat "$out.a.txt"
check "exit 1 when something is refused" "[[ $status == 1 ]]"
check "summary counts" "grep -q 'converted 8 materials, 1 warning, refused 2' '$out.a.txt'"
check "refusals name their files" "grep -q 'refused: .*nan.mat' '$out.a.txt' && grep -q 'refused: .*other_shader.mat' '$out.a.txt'"
clash=$(sed -n "s/^  renamed: .* is '\\(Flat_Toon_[0-9a-f]\\{8\\}\\)'.*/\\1/p" "$out.a.txt")
check "clash made unique with a short hash and reported (got '$clash')" "[[ -n '$clash' && -f '$out/a/json/$clash.json' ]]"
check "8 JSON files" "[[ \$(ls '$out/a/json' | wc -l) == 8 ]]"
check "no temporary files left" "! ls -a '$out/a' '$out/a/json' | grep -q '^.tmp-'"
"$toonkit" convert "$batch" -o "$out/b" --keep-going --to json > /dev/null 2>&1
check "--keep-going exits 0" "[[ $? == 0 ]]"
check "--to json writes JSON only" "[[ -d '$out/b/json' && ! -e '$out/b/hbtoon_library.py' ]]"
"$toonkit" convert "$batch/nan.mat" -o "$out/c" > /dev/null 2>&1
check "nothing written when all are refused" "[[ ! -e '$out/c' ]]"
if command -v povray >/dev/null; then
  cat > "$out/a/scene.pov" <<'POV'
#version 3.6;
global_settings { ambient_light 1 }
#declare HBToon_LightDir = <0.45, 0.8, 0.35>;
#include "hbtoon_materials.inc"
camera { location <0, 1, -4> look_at <0, 1, 0> }
light_source { HBToon_LightDir * 1000 color rgb 1 parallel point_at 0 }
sphere { <0, 1, 0>, 1 texture { HBToon_Mat_ToonFull } }
POV
  (cd "$out/a" && povray +Iscene.pov +Oscene.png +W40 +H30 -D -GS -GR > pov.log 2>&1)
  check "POV-Ray parses the include" "[[ -s '$out/a/scene.png' ]]"
else
  echo "skipped the POV-Ray check: povray is not installed"
fi
count_py="import bpy; print('count:', sum(1 for m in bpy.data.materials if m.node_tree and any(n.type == 'GROUP' and n.node_tree and n.node_tree.name == 'HBToon' for n in m.node_tree.nodes)))"
if command -v blender >/dev/null; then
  blender -b --factory-startup --python-exit-code 1 -P "$out/a/hbtoon_library.py" -- --save "$out/a/lib.blend" > "$out/a/blender.log" 2>&1
  n=$(blender -b --factory-startup "$out/a/lib.blend" --python-expr "$count_py" 2>/dev/null | sed -n 's/^count: //p')
  check "the Blender library holds 8 HBToon materials (got '$n')" "[[ '$n' == 8 ]]"
else
  echo "skipped the Blender check: blender is not installed"
fi
# A Unity project's textured material: the texture copied into textures/, and referenced from
# the POV-Ray include (a uv-mapped quad shows the texture's many colours, not one) and from
# the Blender library (an Image Texture node on the checker, packed in the saved .blend).
unity_mat=$(dirname "$batch")/unity_project/Assets/Materials/x.mat
"$toonkit" convert "$unity_mat" -o "$out/t" > "$out.t.txt" 2>&1
check "textured convert exits 0 ($(tail -1 "$out.t.txt"))" "[[ $? == 0 ]]"
check "the texture is copied into textures/" "cmp -s '$(dirname "$unity_mat")/../Textures/checker.png' '$out/t/textures/checker.png'"
check "the POV-Ray include reads textures/checker.png" "grep -q 'image_map { png \"textures/checker.png\" interpolate 2' '$out/t/hbtoon_materials.inc'"
if command -v povray >/dev/null; then
  cat > "$out/t/scene.pov" <<'POV'
#version 3.6;
global_settings { ambient_light 1 }
#declare HBToon_LightDir = <0.45, 0.8, -0.35>;
#include "hbtoon_materials.inc"
camera { orthographic location <0, 1, -4> look_at <0, 1, 0> right 2.2 * x up 2.2 * y }
light_source { HBToon_LightDir * 1000 color rgb 1 parallel point_at 0 }
mesh2 {
  vertex_vectors { 4, <-1, 0, 0>, <1, 0, 0>, <1, 2, 0>, <-1, 2, 0> }
  normal_vectors { 4, <0, 0, -1>, <0, 0, -1>, <0, 0, -1>, <0, 0, -1> }
  uv_vectors { 4, <0, 1>, <1, 1>, <1, 0>, <0, 0> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  uv_mapping texture { HBToon_Mat_CheckerToon }
}
POV
  (cd "$out/t" && povray +Iscene.pov +Oscene.png +W64 +H64 -D -GS -GR > pov.log 2>&1)
  cov=$(python3 "$(dirname "$0")/png_coverage.py" "$out/t/scene.png" 2>/dev/null)
  d=${cov##*distinct=}; d=${d%% *}
  check "POV-Ray renders the library's textured material with the texture ($cov)" "[[ -n '$d' && '$d' -gt 8 ]]"
fi
if command -v blender >/dev/null; then
  blender -b --factory-startup --python-exit-code 1 -P "$out/t/hbtoon_library.py" -- --save "$out/t/lib.blend" > "$out/t/blender.log" 2>&1
  tex_py="import bpy; m = bpy.data.materials['CheckerToon']; print('images:', sorted({n.image.name + (':packed' if n.image.packed_file else '') for n in m.node_tree.nodes if n.type == 'TEX_IMAGE' and n.image}))"
  got=$(blender -b --factory-startup "$out/t/lib.blend" --python-expr "$tex_py" 2>/dev/null | sed -n 's/^images: //p')
  check "the Blender library's material samples the packed checker.png (got $got)" "[[ \"$got\" == \"['checker.png:packed']\" ]]"
fi
if [[ -n $seed && -d $seed ]]; then
  "$toonkit" convert "$seed" -o "$out/seed" > "$out.seed.txt" 2>/dev/null
  check "seed corpus: 27 converted, Wavy.mat refused" "grep -q 'converted 27 materials, .* refused 1' '$out.seed.txt' && grep -q 'refused: .*Wavy.mat' '$out.seed.txt'"
  if command -v blender >/dev/null; then
    blender -b --factory-startup --python-exit-code 1 -P "$out/seed/hbtoon_library.py" -- --save "$out/seed/lib.blend" > /dev/null 2>&1
    n=$(blender -b --factory-startup "$out/seed/lib.blend" --python-expr "$count_py" 2>/dev/null | sed -n 's/^count: //p')
    check "seed library holds 27 materials (got '$n')" "[[ '$n' == 27 ]]"
  fi
else
  echo "no seed corpus here; skipped that part"
fi
echo "$passes passed, $fails failed"
((fails == 0))
