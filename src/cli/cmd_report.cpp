#include <iostream>
#include <memory>

#include "cli/common.h"
#include "toonkit/validate/plan.h"
#include "toonkit/validate/plan_report.h"

namespace toonkit::cli {

Command addReportCommand(CLI::App& root) {
    auto dir = std::make_shared<std::string>();
    CLI::App* app = root.add_subcommand("report", "Reports of validation plans.");
    app->require_subcommand(1);
    CLI::App* merge = app->add_subcommand(
        "merge",
        "Build DIR/summary.json, DIR/junit.xml and DIR/index.html from whatever parts of a plan's "
        "report folder exist\n"
        "(the shards of toonkit validate --plan … --shard I/N, or --slurm's tasks). A case without "
        "a result of this\n"
        "run is NOT_RUN. Exit status 0 only if every case passed (PASS or WARNING).");
    merge->add_option("DIR", *dir, "the --report folder of toonkit validate --plan")->required();
    return {app, [dir]() {
                MergeResult r = mergePlanReport(*dir);
                std::cout << mergeResultLines(r, *dir) << std::flush;
                return verdictExitStatus(r.verdict);
            }};
}

}  // namespace toonkit::cli
