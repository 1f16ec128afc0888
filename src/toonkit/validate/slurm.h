#pragma once
// toonkit validate --plan … --slurm: one Slurm array job (one task per shard, each running
// `toonkit validate --plan … --shard I/N`) and a merge job that depends on it (afterany).
// Task exit statuses are read from files each task writes into DIR/slurm/, not from Slurm's
// accounting, which small installations lack. DIR must be on a file system that the
// submitting machine and every node share.

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "toonkit/validate/plan.h"

namespace toonkit {

struct SlurmOptions {
    std::string reportDir;
    std::vector<std::string> sbatchArgs;  // from --slurm-args, given to both sbatch calls
    bool wait = true;
    bool force = false;
    std::string toonkitExecutable;  // absolute
};

// Submits, prints "slurm array job: ID" and "slurm merge job: ID" to `out`, and, if waiting,
// waits for both and merges. Returns the exit status (of the merged verdict when waiting).
int runPlanOnSlurm(const Plan& plan, const SlurmOptions& options, std::ostream& out,
                   const std::function<void(const std::string&)>& progress);

// --slurm-args "…" split into words as a POSIX shell would split them (quotes and
// backslashes; no expansion). Throws a usage error naming --slurm-args on an open quote.
std::vector<std::string> splitShellWords(const std::string& text);

// The batch scripts, as written to DIR/slurm/ (exposed for tests).
std::string slurmTaskScript(const Plan& plan, const SlurmOptions& o, const std::string& runId,
                            int shards);
std::string slurmMergeScript(const SlurmOptions& o);

}  // namespace toonkit
