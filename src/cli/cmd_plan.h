#pragma once
// The plan options of `toonkit validate` (--plan, --jobs, --shard, --force, --slurm, …):
// declared beside their help, and run in place of the single-scene validation when --plan is given.

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace toonkit::cli {

struct PlanArgs {
    std::string plan;
    int jobs = 1;
    std::string shard;
    bool force = false;
    std::string runId;
    bool slurm = false;
    std::string slurmArgs;
    bool noWait = false;
};

std::shared_ptr<PlanArgs> addPlanOptions(CLI::App& app);

// Runs the plan into `report`; the exit status of its worst case.
int runPlanCommand(const PlanArgs& a, const std::string& report);

}  // namespace toonkit::cli
