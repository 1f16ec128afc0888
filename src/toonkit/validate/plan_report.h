#pragma once
// The merged report of a plan: DIR/summary.json, DIR/junit.xml and DIR/index.html, built from
// whatever parts of DIR exist (DIR/plan.json, each DIR/cases/<id>/case.json of the same run,
// DIR/shards/*, DIR/slurm/task-*.exit). A case with no result of this run is NOT_RUN.

#include <string>

namespace toonkit {

struct MergeResult {
    std::string verdict;  // the worst case: PASS, WARNING, NOT_RUN or FAILURE
    size_t cases = 0, pass = 0, warning = 0, failure = 0, notRun = 0, reused = 0;
};

// Throws toonkit::Error naming DIR/plan.json if there is no plan record to merge.
MergeResult mergePlanReport(const std::string& reportDir);

// What the commands print after a merge: counts, where the report is, and the verdict last.
std::string mergeResultLines(const MergeResult& r, const std::string& reportDir);

}  // namespace toonkit
