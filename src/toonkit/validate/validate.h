#pragma once
// toonkit validate: renders one scene with toonkit and, through the exporters, with Blender
// and POV-Ray; diffs each against toonkit's; writes DIR/report.json and DIR/index.html with
// the images beside them.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/export/backends.h"
#include "toonkit/image/compare.h"
#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct ValidateConfig {
    std::string scenePath;
    std::vector<std::string> materialArgs;  // as given to --material, for the reproduce commands
    std::vector<std::string> poseArgs;      // --camera, --animation, --time as given, likewise
    int width = 320, height = 240;
    std::vector<std::string> renderers = rendererNames();  // export/backends.h
    std::string reportDir;
    double timeoutSeconds = 600;
    std::string thresholdsDir;  // empty: the thresholds built into toonkit (thresholds/*.json)
    std::string toonkitExecutable = "toonkit";
};

struct RegionStat {
    std::string material, band;
    uint64_t pixels = 0;
    double meanDeltaE = 0, maxDeltaE = 0, deltaEOfMeans = 0;
    double meanSigned[3] = {0, 0, 0};  // candidate − toonkit, 1/255
};

struct RendererResult {
    std::string name;
    bool reference = false;  // toonkit's own render, which every other is held against
    bool ran = false;
    std::string failure;  // why it did not render, for a person
    double seconds = 0;
    std::vector<std::string> commands;  // to reproduce this render
    std::string image;                  // file name in the report folder
    std::optional<DiffResult> diff;     // against toonkit (not for toonkit itself)
    CompareThresholds thresholds;
    std::vector<RegionStat> regions;
    bool passed() const;
};

struct ValidateReport {
    ValidateConfig config;
    std::vector<RendererResult> results;
    std::vector<std::string> materialNames;
    bool passed() const;
};

// `progress` receives one line per step, with elapsed time.
ValidateReport runValidation(const ValidateConfig& config, const Scene& scene,
                             const std::vector<Material>& materials,
                             const std::function<void(const std::string&)>& progress);

void writeValidateReport(const ValidateReport& report);

}  // namespace toonkit
