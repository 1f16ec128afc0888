#pragma once
// Validation plans: many cases (scenes × material bindings × sizes × renderers, or a list),
// each run as one `toonkit validate SCENE …` into DIR/cases/<id>/, locally with N at once, or
// one shard of them. Each case is keyed by a hash of everything that decides its images, so a
// rerun reuses unchanged cases. docs/plans.md describes the format and the folder it writes;
// schemas/plan.schema.json is its schema.

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace toonkit {

struct PlanCase {
    std::string id;                          // stable: readable stems + a hash of the descriptor
    std::string sceneLabel, materialLabel;   // as written in the plan, for people
    std::string scene;                       // absolute path
    std::vector<std::string> materialArgs;   // --material arguments, paths absolute
    std::vector<std::string> materialFiles;  // the files among them (for the cache key)
    int width = 320, height = 240;
    std::vector<std::string> renderers;
    nlohmann::json thresholds;  // renderer -> overrides of toonkit's built-in thresholds (or null)
    std::string thresholdsDir;  // absolute, or empty
    std::string thresholdsDirLabel;  // as written
    std::optional<double> lightIntensity;
    std::string camera, animation;  // as --camera and --animation ("" for the defaults)
    std::optional<double> time;     // as --time
    double timeoutSeconds = 600;
    int shard = 0;  // filled by assignShards
};

struct Plan {
    std::string path;  // absolute
    std::vector<PlanCase> cases;
    int shards = 0;       // for --slurm: how many array tasks (0: one per case)
    int cpusPerTask = 1;  // for --slurm: each task's --cpus-per-task, and its --jobs
};

// Reads and expands a plan. Every error names the file and the key.
Plan loadPlan(const std::string& path);

// Case i of the plan belongs to shard i mod n.
void assignShards(Plan& plan, int n);

struct PlanRunOptions {
    std::string reportDir;
    int jobs = 1;
    int shard = 0, shardCount = 1;
    bool force = false;
    std::string runId;              // empty: a fresh one
    std::string toonkitExecutable;  // absolute path of this toonkit
};

// Runs this shard's cases (reusing cached ones unless force), writes DIR/plan.json, each
// DIR/cases/<id>/case.json, and DIR/shards/<I>-of-<N>.json. `progress` gets one line per
// finished case. Returns the worst verdict of the shard's cases.
std::string runPlan(const Plan& plan, const PlanRunOptions& options,
                    const std::function<void(const std::string&)>& progress);

// DIR/plan.json: which cases a run has, in which shard, and the run's id.
void writePlanRecord(const Plan& plan, const std::string& reportDir, const std::string& runId,
                     int shardCount);

// A fresh run id: time, pid and a counter.
std::string freshRunId();

// The absolute path of the running executable.
std::string selfExecutable();

// Verdicts, worst last: PASS < WARNING < NOT_RUN < FAILURE.
int verdictRank(const std::string& verdict);
// Exit status for a worst verdict: 0 for PASS and WARNING, 1 otherwise.
int verdictExitStatus(const std::string& verdict);

}  // namespace toonkit
