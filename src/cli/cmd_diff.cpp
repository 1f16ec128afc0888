#include <filesystem>
#include <iostream>
#include <memory>

#include "cli/common.h"
#include "toonkit/image/compare.h"
#include "toonkit/util/fileutil.h"

namespace toonkit::cli {

namespace {
struct DiffArgs {
    std::string reference, candidate, reportDir, thresholds;
};
}  // namespace

Command addDiffCommand(CLI::App& root) {
    auto args = std::make_shared<DiffArgs>();
    CLI::App* app = root.add_subcommand(
        "diff",
        "Compare two renders of the same scene. Last line: PASS, WARNING or FAILURE.\n"
        "Exit status: 0 pass (or warning), 1 failure, 2 unreadable input or different sizes.");
    app->add_option("REF", args->reference, "reference image")->required();
    app->add_option("NEW", args->candidate, "image to check")->required();
    app->add_option("--report", args->reportDir,
                    "folder to write diff.png, heatmap.png, mask.png and metrics.json into");
    app->add_option("--thresholds", args->thresholds,
                    "thresholds JSON (see docs/diff.md; default: toonkit's own)");
    return {
        app, [args]() {
            CompareThresholds t;
            if (!args->thresholds.empty()) t = loadThresholds(args->thresholds);
            Image a, b;
            try {
                a = readImage(args->reference);
                b = readImage(args->candidate);
            } catch (const Error& e) {
                std::cerr << "toonkit diff: " << e.what() << "\nFAILURE\n";
                return 2;
            }
            if (a.width != b.width || a.height != b.height) {
                std::cerr << "toonkit diff: " << args->reference << " is " << a.width << "x"
                          << a.height << " but " << args->candidate << " is " << b.width << "x"
                          << b.height << "\nFAILURE\n";
                return 2;
            }
            DiffResult r = compareImages(a, b, t);
            if (!args->reportDir.empty()) {
                std::filesystem::create_directories(args->reportDir);
                auto p = [&](const char* n) {
                    return (std::filesystem::path(args->reportDir) / n).string();
                };
                writeImage(p("diff.png"), r.diffImage);
                writeImage(p("heatmap.png"), r.heatMap);
                writeImage(p("mask.png"), r.mask);
                writeTextFileAtomically(
                    p("metrics.json"),
                    diffResultJson(r, t, args->reference, args->candidate) + "\n");
            }
            std::printf("thresholds: %s\n", t.name.c_str());
            std::printf("mean abs difference: %.3f/255 (fail > %.3f)\n", r.meanAbs, t.failMeanAbs);
            std::printf(
                "differing pixels:    %.3f%% (%llu, over %.0f/255 after ±%d px; fail > %.3f%%)\n",
                r.differingPercent, static_cast<unsigned long long>(r.differingPixels),
                t.pixelThreshold, t.shiftRadius, t.failDifferingPercent);
            std::printf(
                "largest region bias: %.3f/255 over %zu flat regions (fail > %.3f); max dE2000 "
                "%.3f\n",
                r.maxRegionBias, r.regions.size(), t.failRegionBias, r.maxRegionDeltaE);
            for (const auto& reason : r.reasons) std::printf("  %s\n", reason.c_str());
            std::printf("%s\n", toString(r.verdict));
            return r.verdict == Verdict::Failure ? 1 : 0;
        }};
}

}  // namespace toonkit::cli
