#!/usr/bin/env bash
# plan.sh TOONKIT ASSETS OUT SOURCE_DIR  (issue 19)
# A plan of 7 cases (2 scenes x 2 materials with POV-Ray, one Blender case, one case with
# impossibly strict thresholds that must FAIL and whose material file has a hostile name,
# one scene that does not exist) run with --jobs 2; then the same plan in two shards,
# merged; then the cache: a rerun reuses every case, changing one material reruns only its.
set -u
toonkit=$1 assets=$2 out=$3 src=$4
for p in blender povray python3; do
  command -v $p >/dev/null || { echo "SKIPPED: $p is not installed"; exit 77; }
done
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$out/in/scenes" "$out/in/materials"
cp "$assets/sphere_ground.gltf" "$assets/scales.gltf" "$out/in/scenes/"
cp "$assets/materials/ball.json" "$assets/materials/ground.json" "$out/in/materials/"
odd="odd <&'\">"
cp "$assets/materials/ball.json" "$out/in/materials/$odd.json"
cat > "$out/in/plan.json" <<'EOF'
{
  "scenes": ["scenes/sphere_ground.gltf", "scenes/scales.gltf"],
  "materials": ["materials/ball.json", "materials/ground.json"],
  "renderers": ["toonkit", "pov"],
  "width": 64, "height": 48,
  "cases": [
    {"scene": "scenes/sphere_ground.gltf", "material": "materials/odd <&'\">.json",
     "thresholds": {"pov": {"fail_mean_abs": 0, "fail_differing_percent": 0, "fail_region_bias": 0}}},
    {"scene": "scenes/sphere_ground.gltf", "material": "materials/ball.json", "renderers": ["toonkit", "blender"]},
    {"scene": "scenes/missing.gltf", "material": "materials/ball.json"}
  ]
}
EOF
plan=$out/in/plan.json
# verdicts DIR: "id verdict reused" per case, in plan order
verdicts() { python3 -c '
import json, sys
for c in json.load(open(sys.argv[1] + "/summary.json"))["cases"]:
    print(c["id"], c["verdict"], str(c["reused"]).lower())' "$1"; }
field() { verdicts "$1" | awk -v n="$2" '{print $n}' | tr '\n' ' '; }

# --- 1. the whole plan, 2 at once ------------------------------------------------------
t0=$SECONDS
"$toonkit" validate --plan "$plan" --report "$out/a" --jobs 2 > "$out/a.out" 2> "$out/a.err"; status=$?
echo "--jobs 2: $((SECONDS - t0)) s"; cat "$out/a.out" "$out/a.err"
check "exit status 1: the worst case failed" "[[ $status == 1 ]]"
check "7 cases in summary.json" "[[ \$(verdicts '$out/a' | wc -l) == 7 ]]"
check "verdicts: 5 pass, the strict and the missing case fail" \
  "[[ \"\$(field '$out/a' 2)\" == 'PASS PASS PASS PASS FAILURE PASS FAILURE ' ]]"
check "nothing reused on the first run" "! verdicts '$out/a' | grep -q ' true$'"
check "the missing scene's reason names it" \
  "python3 -c 'import json,sys; c=json.load(open(sys.argv[1]))[\"cases\"][6]; sys.exit(not (\"missing.gltf: no such file\" in c[\"reason\"]))' '$out/a/summary.json'"
check "the strict case's reason is the failed gate" "grep -q 'mean absolute difference' '$out/a/summary.json'"
check "one progress line per case, with an ETA" \
  "[[ \$(grep -cE '^toonkit validate: \[[1-7]/7\] (PASS|WARNING|FAILURE) ' '$out/a.err') == 7 ]] && grep -q ', ETA ' '$out/a.err'"
missing=0
for id in $(field "$out/a" 1); do
  [[ $id == missing.* ]] && continue
  for f in report.json index.html toonkit.png case.json; do [[ -s $out/a/cases/$id/$f ]] || { echo "no $id/$f"; missing=1; }; done
done
check "every rendered case has its own report in cases/<id>/" "[[ $missing == 0 ]]"
check "the Blender case rendered with Blender" "ls '$out'/a/cases/sphere_ground.ball.64x48.tb-*/blender.png >/dev/null"
check "junit.xml is well-formed XML with 7 tests and 2 failures" "python3 -c '
import sys, xml.etree.ElementTree as ET
r = ET.parse(sys.argv[1]).getroot()
cases = r.findall(\".//testcase\")
assert r.get(\"tests\") == \"7\" and r.get(\"failures\") == \"2\", r.attrib
assert len(cases) == 7 and sum(1 for c in cases if c.find(\"failure\") is not None) == 2
assert any(\"odd <&\" + chr(39) + chr(34) + \">\" in (c.findtext(\"system-out\") or \"\") for c in cases)
' '$out/a/junit.xml'"
check "index.html escapes the hostile material name" \
  "grep -qF 'odd &lt;&amp;&#39;&quot;&gt;' '$out/a/index.html' && ! grep -qF \"odd <&\" '$out/a/index.html'"
check "index.html lists failures first" \
  "grep -o 'class=\"verdict [A-Z_]*\">' '$out/a/index.html' | sed -n '2,3p' | grep -c FAILURE | grep -q 2"
bad=0
for img in $(grep -o 'src="[^"]*"' "$out/a/index.html" | sed 's/src="//;s/"$//' | sort -u); do
  [[ -s "$out/a/$img" ]] || { echo "missing image $img"; bad=1; }
done
check "every thumbnail index.html shows exists (a toonkit and a pov or blender one per case)" \
  "[[ $bad == 0 ]] && [[ \$(grep -o 'src=\"[^\"]*\"' '$out/a/index.html' | wc -l) == 12 ]]"

# --- 2. shards: a missing shard is NOT_RUN; both shards merged equal the whole run ------
"$toonkit" validate --plan "$plan" --report "$out/b" --shard 0/2 --jobs 2 > "$out/b0.out" 2>&1
"$toonkit" report merge "$out/b" > "$out/b.merge0" 2>&1; status=$?
cat "$out/b0.out" "$out/b.merge0"
check "merge with shard 1 missing exits 1" "[[ $status == 1 ]]"
check "shard 1's three cases are NOT_RUN, shard 0's are not" \
  "[[ \"\$(field '$out/b' 2)\" == 'PASS NOT_RUN PASS NOT_RUN FAILURE NOT_RUN FAILURE ' ]]"
check "junit.xml counts NOT_RUN as errors" "grep -q 'errors=\"3\"' '$out/b/junit.xml'"
"$toonkit" validate --plan "$plan" --report "$out/b" --shard 1/2 --jobs 2 > "$out/b1.out" 2>&1
"$toonkit" report merge "$out/b" > "$out/b.merge1" 2>&1; status=$?
cat "$out/b1.out" "$out/b.merge1"
check "shard + merge gives the whole run's ids and verdicts" "[[ \"\$(field '$out/b' 1)\$(field '$out/b' 2)\" == \"\$(field '$out/a' 1)\$(field '$out/a' 2)\" ]]"
check "and its exit status" "[[ $status == 1 ]]"

# --- 3. the cache ----------------------------------------------------------------------
t0=$SECONDS
"$toonkit" validate --plan "$plan" --report "$out/a" --jobs 2 > "$out/c1.out" 2> "$out/c1.err"
echo "rerun: $((SECONDS - t0)) s"; cat "$out/c1.err"
check "a rerun reuses every case but the one that could not render" \
  "[[ \"\$(field '$out/a' 3)\" == 'true true true true true true false ' ]] && [[ \"\$(field '$out/a' 2)\" == \"\$(field '$out/b' 2)\" ]]"
echo '  ' >> "$out/in/materials/ground.json"
"$toonkit" validate --plan "$plan" --report "$out/a" --jobs 2 > "$out/c2.out" 2> "$out/c2.err"
cat "$out/c2.err"
check "after ground.json changed only its two cases rendered again" \
  "[[ \"\$(field '$out/a' 3)\" == 'true false true false true true false ' ]]"
touch "$out/in/scenes/scales.gltf"
"$toonkit" validate --plan "$plan" --report "$out/a" --jobs 2 > "$out/c3.out" 2> "$out/c3.err"
check "after scales.gltf was touched only its two cases rendered again" \
  "[[ \"\$(field '$out/a' 3)\" == 'true true false false true true false ' ]]"
check "the summary's verdicts are unchanged" "[[ \"\$(field '$out/a' 2)\" == \"\$(field '$out/b' 2)\" ]]"
check "summary.json counts the reused cases" "grep -q '\"reused\": 4,' '$out/a/summary.json'"
"$toonkit" validate --plan "$plan" --report "$out/b" --shard 0/2 --jobs 2 --force > "$out/c4.out" 2>&1
"$toonkit" report merge "$out/b" > /dev/null 2>&1
check "--force renders every case of the shard again" \
  "[[ \"\$(field '$out/b' 3)\" == 'false false false false false false false ' ]]"

# --- 4. the schema accepts this plan and the docs' example, and refuses an unknown key ----
if python3 -c 'import jsonschema' 2>/dev/null; then
  sed -n '/^```json$/,/^```$/p' "$src/docs/plans.md" | awk '/^```json$/{n++; next} /^```$/{next} n==1' > "$out/docs_example.json"
  echo '{"scenes": ["a.gltf"], "colour": 1}' > "$out/unknown_key.json"
  check "schemas/plan.schema.json: the test plan and docs/plans.md's example are valid, an unknown key is not" "python3 -c '
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
jsonschema.Draft202012Validator.check_schema(schema)
v = jsonschema.Draft202012Validator(schema)
for f in sys.argv[2:4]: v.validate(json.load(open(f)))
assert not v.is_valid(json.load(open(sys.argv[4])))
' '$src/schemas/plan.schema.json' '$plan' '$out/docs_example.json' '$out/unknown_key.json'"
else
  echo "note: python3-jsonschema is not installed; the schema check is skipped"
fi

echo "$passes checks passed, $fails failed"
exit $((fails > 0))
