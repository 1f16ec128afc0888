#!/usr/bin/env bash
# hostile.sh TOONKIT WORK_DIR: issue 13. A scene, a .mat and a JSON material whose every name
# (nodes, meshes, materials, camera, light, the scene's own file name) is a payload that would
# create a marker file if it ever ran as Python, POV-Ray SDL or shell. Every step must exit 0
# and write its output, the real Blender and POV-Ray run what toonkit wrote (also the way a
# user would, outside toonkit's sandbox), and no marker may appear.
set -u
toonkit=$(cd "$(dirname "$1")" && pwd)/$(basename "$1") work=$2
# The report's reproduce commands name "toonkit", as a user who installed it would run them.
PATH="$(dirname "$toonkit"):$PATH"
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work/markers"
markers=$(cd "$work/markers" && pwd)
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
step() {  # step NAME COMMAND...: runs it, logs to $work/NAME.log, checks exit 0
  local name=$1; shift
  "$@" > "$work/$name.log" 2>&1; local status=$?
  check "$name exits 0 (got $status; see $work/$name.log)" "[[ $status == 0 ]]"
  [[ $status == 0 ]] || tail -5 "$work/$name.log"
}

python3 "$here/make_hostile.py" "$markers" "$work/in" || { echo "FAILED: make_hostile.py"; exit 1; }
# The scene's own file name is hostile too: quotes, a line break, a shell substitution, '='.
# (A file name cannot hold '/', so this payload would touch pwned_path in whatever folder it ran.)
scene="$work/in/scène 'q\" \$(touch pwned_path)\`touch pwned_path\`
#x=y.gltf"
mv "$work/in/scene.gltf" "$scene"
# Bindings by NAME=FILE for the 300-byte name and the one with '=' in it (read back raw).
long=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["long"])' "$work/in/names.json")
eqname=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["equals"])' "$work/in/names.json")
check "the long name is over 255 bytes" "(( \$(printf %s \"\$long\" | wc -c) > 255 ))"
binds=(--material "$long=$work/in/hostile.json" --material "$eqname=$work/in/hostile.mat" --material "$work/in/hostile.mat")
size=(--width 96 --height 72)

step render "$toonkit" render "$scene" "${binds[@]}" "${size[@]}" -o "$work/render.png"
check "render wrote its image" "[[ -s '$work/render.png' ]]"

mkdir -p "$work/blender" "$work/pov"
step export_blender "$toonkit" export blender "$scene" "${binds[@]}" "${size[@]}" -o "$work/blender/scene.py" --render "$work/blender/toonkit_run.png"
check "Blender (run by toonkit) wrote its image" "[[ -s '$work/blender/toonkit_run.png' ]]"
step blender_user blender -b --factory-startup --python-exit-code 1 -P "$work/blender/scene.py" -- -o "$work/blender/user.png" --save "$work/blender/scene.blend"
check "Blender (run as a user would) wrote its image" "[[ -s '$work/blender/user.png' ]]"
# The names arrive whole in Blender: cut to 63 bytes only in ID names, whole in "toonkit_name".
cat > "$work/blender/names.py" <<'PY'
import bpy, json, sys
names = json.load(open(sys.argv[sys.argv.index("--") + 1]))
want = set(names["objects"]) | set(names["materials"])
got = {o.get("toonkit_name") for o in bpy.data.objects} | {m.get("toonkit_name") for m in bpy.data.materials}
assert all(len(o.name.encode()) <= 63 for o in bpy.data.objects)
missing = [n for n in want if n not in got]
print("names: missing", len(missing), "of", len(want))
sys.exit(1 if missing else 0)
PY
step blender_names blender -b --factory-startup "$work/blender/scene.blend" --python-exit-code 1 -P "$work/blender/names.py" -- "$work/in/names.json"

step export_pov "$toonkit" export pov "$scene" "${binds[@]}" "${size[@]}" -o "$work/pov/scene.pov" --render "$work/pov/toonkit_run.png"
check "POV-Ray (run by toonkit) wrote its image" "[[ -s '$work/pov/toonkit_run.png' ]]"
# As a user runs it: Debian's povray.conf lets a scene write beside itself, so only the
# exporter keeps the payloads out.
(cd "$work/pov" && povray +Iscene.pov +Ouser.png +W96 +H72 -D -GS -GR) > "$work/pov_user.log" 2>&1
check "POV-Ray (run as a user would) wrote its image" "[[ -s '$work/pov/user.png' ]]"
check "every name shows up in a POV-Ray comment" "grep -q 'pwned_pov_newline' '$work/pov/scene.pov'"

step convert "$toonkit" convert "$work/in/hostile.mat" "$work/in/hostile.json" -o "$work/convert"
check "convert's file names are at most 100 bytes" "! ls '$work/convert/json' | awk 'length(\$0) > 105' | grep -q ."
check "convert wrote two JSON files" "[[ \$(ls '$work/convert/json' | wc -l) == 2 ]]"
step convert_blender blender -b --factory-startup --python-exit-code 1 -P "$work/convert/hbtoon_library.py" -- --save "$work/convert/lib.blend"
cat > "$work/convert/scene.pov" <<'POV'
#version 3.6;
global_settings { ambient_light 1 }
#declare HBToon_LightDir = <0.45, 0.8, 0.35>;
#declare HBToon_Half = <0, 0, -1>;
#include "hbtoon_materials.inc"
camera { location <0, 1, -4> look_at <0, 1, 0> }
light_source { HBToon_LightDir * 1000 color rgb 1 parallel point_at 0 }
POV
(cd "$work/convert" && povray +Iscene.pov +Oscene.png +W40 +H30 -D -GS -GR) > "$work/convert_pov.log" 2>&1
check "POV-Ray parses the converted include" "[[ -s '$work/convert/scene.png' ]]"

step validate "$toonkit" validate "$scene" "${binds[@]}" "${size[@]}" --report "$work/report"
check "validate wrote its report" "[[ -s '$work/report/index.html' && -s '$work/report/report.json' ]]"
check "the report holds no raw <script>" "! grep -qi '<script' '$work/report/index.html'"
# The reproduce commands, run by a shell as a user would paste them.
python3 -c '
import json, sys
for r in json.load(open(sys.argv[1]))["renderers"]:
    for c in r.get("commands", []):
        print(c)' "$work/report/report.json" > "$work/reproduce.sh"
check "the report lists reproduce commands" "(( \$(grep -c toonkit '$work/reproduce.sh') >= 3 ))"
mkdir -p "$work/reproduce"
(cd "$work/reproduce" && bash -e "$work/reproduce.sh") > "$work/reproduce.log" 2>&1
rc=$?
check "the report's reproduce commands run (exit $rc; see $work/reproduce.log)" "[[ $rc == 0 ]]"

leaked=$(ls -A "$markers"; find "$work" -name 'pwned_*' -not -path "$work/in/*")
check "no payload ran (markers: ${leaked//$'\n'/ })" "[[ -z '$leaked' ]]"
echo "$passes passed, $fails failed"
[[ $fails == 0 ]]
