#!/usr/bin/env bash
# slurm_plan.sh TOONKIT ASSETS OUT  (issue 19)
# On a real single-node Slurm cluster (started here, stopped however the test ends):
# 1. a plan of 5 small cases (one must FAIL) through --slurm gives the same summary, JUnit
#    file and per-case verdicts as the same plan with --jobs 2, and the merged exit status;
# 2. in a --no-wait run, one cancelled array task (scancel) leaves its case NOT_RUN in the
#    summary the merge job writes, and `toonkit report merge` says so too.
# The report folder's name holds quotes, spaces, '$' and ';': the batch scripts quote it.
set -euo pipefail
toonkit=$1 assets=$2 out=$3
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v slurmctld >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  echo "SKIPPED: Slurm is not installed (apt-get install slurm-wlm munge)"; exit 77
fi
for p in povray python3; do command -v $p >/dev/null || { echo "SKIPPED: $p is not installed"; exit 77; }; done
[[ $(id -u) == 0 ]] || { echo "FAILED: the Slurm fixture starts munged, slurmctld and slurmd, and needs root"; exit 1; }
source "$here/cluster.sh"
diagnose() {
  echo "--- squeue -t all -r"; squeue -t all -r 2>&1 || true
  echo "--- sinfo -R"; sinfo -R 2>&1 || true
  tail -n 30 /var/log/slurm/*.log 2>&1 || true
}
stop() { local rc=$?; ((rc == 0)) || diagnose; slurm_stop; exit $rc; }
trap stop EXIT
t0=$SECONDS
slurm_start

fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$out/in"
cp "$assets/sphere_ground.gltf" "$assets/scales.gltf" "$assets/materials/ball.json" "$assets/materials/ground.json" "$out/in/"
cat > "$out/in/plan.json" <<'JSON'
{
  "scenes": ["sphere_ground.gltf", "scales.gltf"],
  "materials": ["ball.json", "ground.json"],
  "renderers": ["toonkit", "pov"],
  "width": 64, "height": 48,
  "cases": [{"scene": "sphere_ground.gltf", "material": "ball.json",
             "thresholds": {"pov": {"fail_mean_abs": 0, "fail_differing_percent": 0, "fail_region_bias": 0}}}]
}
JSON
plan=$out/in/plan.json
odd="$out/report 'q' \$HOME;x"
summary() { python3 -c '
import json, sys
s = json.load(open(sys.argv[1] + "/summary.json"))
print(s["verdict"], *[c["id"] + "=" + c["verdict"] for c in s["cases"]])' "$1"; }
junit() { python3 -c '
import sys, xml.etree.ElementTree as ET
r = ET.parse(sys.argv[1] + "/junit.xml").getroot()
print(r.get("tests"), r.get("failures"), r.get("errors"), *sorted(c.get("name") + ":" + ("F" if c.find("failure") is not None else "E" if c.find("error") is not None else "ok") for c in r.iter("testcase")))' "$1"; }
case_verdicts() { for d in "$1"/cases/*/; do python3 -c '
import json, sys
r = json.load(open(sys.argv[1] + "report.json"))
print(sys.argv[1].rstrip("/").rsplit("/", 1)[1], *[x["name"] + ":" + x.get("verdict", "-") for x in r["renderers"]])' "$d"; done; }

# --- 1. --slurm against --jobs 2 ----------------------------------------------------------
t1=$SECONDS
set +e
"$toonkit" validate --plan "$plan" --report "$out/local" --jobs 2 > "$out/local.out" 2>&1; local_status=$?
t2=$SECONDS
"$toonkit" validate --plan "$plan" --report "$odd" --slurm > "$out/slurm.out" 2> "$out/slurm.err"; slurm_status=$?
t3=$SECONDS
set -e
echo "--jobs 2: $((t2 - t1)) s; --slurm: $((t3 - t2)) s"
cat "$out/slurm.out" "$out/slurm.err"
check "--slurm prints the array job's id on a line of its own" "grep -Eq '^slurm array job: [0-9]+$' '$out/slurm.out'"
check "--slurm ends with the merged verdict" "[[ \$(tail -n 1 '$out/slurm.out') == FAILURE ]]"
check "--slurm exits as --jobs 2 does (1: one case fails)" "[[ $slurm_status == 1 && $local_status == 1 ]]"
check "summary.json: the same cases and verdicts" "[[ \"\$(summary \"\$odd\")\" == \"\$(summary '$out/local')\" ]]"
check "the failing case is a FAILURE, the others pass" \
  "[[ \$(summary \"\$odd\" | tr ' ' '\n' | grep -c '=FAILURE$') == 1 && \$(summary \"\$odd\" | tr ' ' '\n' | grep -c '=PASS$') == 4 ]]"
check "junit.xml: the same tests and outcomes" "[[ \"\$(junit \"\$odd\")\" == \"\$(junit '$out/local')\" ]]"
check "per-case reports: the same verdicts" "[[ \"\$(case_verdicts \"\$odd\")\" == \"\$(case_verdicts '$out/local')\" ]]"
check "every task's exit status was written to DIR/slurm" "[[ \$(ls \"\$odd\"/slurm/task-*.exit | wc -l) == 5 ]]"
check "the merge job ran and wrote its status" "[[ \$(cat \"\$odd/slurm/merge.exit\") == 1 ]]"

# --- 2. a cancelled task is NOT_RUN ----------------------------------------------------------
# Two CPUs a task on this 2-CPU node: one task at a time, so task 3 is still pending when cancelled.
"$toonkit" validate --plan "$plan" --report "$out/cancel" --slurm --no-wait --slurm-args "--cpus-per-task=2" > "$out/cancel.out"
cat "$out/cancel.out"
job=$(sed -n 's/^slurm array job: \([0-9]*\)$/\1/p' "$out/cancel.out")
merge=$(sed -n 's/^slurm merge job: \([0-9]*\)$/\1/p' "$out/cancel.out")
check "--no-wait prints both job ids" "[[ -n '$job' && -n '$merge' ]]"
scancel "${job}_3"
slurm_wait "$job,$merge" 300
slurm_task_status "$job"
cancelled=$(python3 -c 'import json,sys; print([c["id"] for c in json.load(open(sys.argv[1]))["cases"] if c["shard"] == 3][0])' "$out/cancel/plan.json")
check "the merge job wrote a summary" "[[ -s '$out/cancel/summary.json' ]]"
check "the cancelled task's case is NOT_RUN, every other case has its verdict" \
  "[[ \"\$(summary '$out/cancel')\" == \"\$(summary '$out/local' | sed 's/^[A-Z_]* /FAILURE /; s/$cancelled=[A-Z_]*/$cancelled=NOT_RUN/')\" ]]"
set +e
"$toonkit" report merge "$out/cancel" > "$out/cancel.merge"; merge_status=$?
set -e
check "report merge agrees, and exits 1" "[[ $merge_status == 1 ]] && grep -q '1 NOT_RUN' '$out/cancel.merge'"
check "junit.xml counts the NOT_RUN case as an error" "junit '$out/cancel' | grep -q '^5 1 1 '"

echo "$passes checks passed, $fails failed (whole test $((SECONDS - t0)) s)"
((fails == 0))
