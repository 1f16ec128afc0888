#include "cli/cmd_plan.h"

#include <iostream>

#include "toonkit/util/error.h"
#include "toonkit/validate/plan.h"
#include "toonkit/validate/plan_report.h"
#include "toonkit/validate/slurm.h"

namespace toonkit::cli {

std::shared_ptr<PlanArgs> addPlanOptions(CLI::App& app) {
    auto a = std::make_shared<PlanArgs>();
    auto* plan = app.add_option(
        "--plan", a->plan,
        "a plan of many cases (docs/plans.md); each case's report goes to DIR/cases/<id>/, and "
        "DIR/summary.json, DIR/junit.xml and DIR/index.html cover them all");
    app.add_option("--jobs", a->jobs, "with --plan: cases run at once on this machine")
        ->capture_default_str()
        ->needs(plan);
    app.add_option(
           "--shard", a->shard,
           "with --plan: run only shard I of N (0 <= I < N; case k is in shard k mod N), then "
           "'toonkit report merge DIR' once every shard has run")
        ->type_name("I/N")
        ->needs(plan);
    app.add_flag("--force", a->force,
                 "with --plan: render every case again, even those the cache could reuse")
        ->needs(plan);
    app.add_option("--run-id", a->runId,
                   "with --shard: the same id for every shard of one run (default: a fresh id, or "
                   "'shards' with --shard), so merge counts only this run's results")
        ->needs(plan);
    auto* slurm =
        app.add_flag("--slurm", a->slurm,
                     "with --plan: submit one Slurm array job (one task per shard) and a merge "
                     "job; DIR must be on a file system every node shares")
            ->needs(plan);
    app.add_option("--slurm-args", a->slurmArgs,
                   "extra sbatch options for both jobs, e.g. \"--partition=render --time=2:00:00\"")
        ->needs(slurm);
    app.add_flag("--no-wait", a->noWait, "with --slurm: print the job ids and return at once")
        ->needs(slurm);
    return a;
}

int runPlanCommand(const PlanArgs& a, const std::string& report) {
    auto progress = [](const std::string& line) {
        std::cerr << "toonkit validate: " << line << std::endl;
    };
    if (!(a.jobs >= 1 && a.jobs <= 256)) usageError("--jobs must be between 1 and 256");
    int shard = 0, shardCount = 1;
    if (!a.shard.empty()) {
        size_t slash = a.shard.find('/');
        try {
            size_t u1 = 0, u2 = 0;
            if (slash == std::string::npos) throw std::invalid_argument(a.shard);
            shard = std::stoi(a.shard.substr(0, slash), &u1);
            shardCount = std::stoi(a.shard.substr(slash + 1), &u2);
            if (u1 != slash || u2 != a.shard.size() - slash - 1)
                throw std::invalid_argument(a.shard);
        } catch (const std::exception&) {
            usageError("--shard " + a.shard + ": expected I/N, two whole numbers, e.g. 0/4");
        }
        if (shardCount < 1 || shard < 0 || shard >= shardCount)
            usageError("--shard " + a.shard + ": I must be from 0 to N-1, and N at least 1");
        if (a.slurm) usageError("--shard and --slurm: --slurm makes the shards itself");
    }
    if (a.slurm && a.jobs != 1)
        usageError(
            "--jobs and --slurm: each Slurm task runs as many cases at once as it has CPUs (the "
            "plan's cpus_per_task)");
    if (a.slurm && !a.runId.empty())
        usageError("--run-id and --slurm: --slurm gives its run a fresh id itself");
    Plan plan = loadPlan(a.plan);
    const std::string self = selfExecutable();
    if (a.slurm) {
        SlurmOptions o;
        o.reportDir = report;
        o.sbatchArgs = splitShellWords(a.slurmArgs);
        o.wait = !a.noWait;
        o.force = a.force;
        o.toonkitExecutable = self;
        return runPlanOnSlurm(plan, o, std::cout, progress);
    }
    PlanRunOptions o;
    o.reportDir = report;
    o.jobs = a.jobs;
    o.shard = shard;
    o.shardCount = shardCount;
    o.force = a.force;
    o.runId = !a.runId.empty() ? a.runId : !a.shard.empty() ? "shards" : "";
    o.toonkitExecutable = self;
    progress(std::to_string(plan.cases.size()) + " cases" +
             (shardCount > 1
                  ? ", shard " + std::to_string(shard) + " of " + std::to_string(shardCount)
                  : "") +
             ", " + std::to_string(a.jobs) + " at once");
    std::string worst = runPlan(plan, o, progress);
    if (shardCount > 1) {
        std::cout << "shard " << shard << " of " << shardCount << ": " << worst << "\n"
                  << "when every shard has run: toonkit report merge " << report << "\n";
        return verdictExitStatus(worst);
    }
    MergeResult r = mergePlanReport(report);
    std::cout << mergeResultLines(r, report) << std::flush;
    return verdictExitStatus(r.verdict);
}

}  // namespace toonkit::cli
