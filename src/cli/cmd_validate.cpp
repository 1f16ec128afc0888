#include <iostream>
#include <memory>
#include <sstream>

#include "cli/cmd_plan.h"
#include "cli/common.h"
#include "toonkit/export/backends.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/validate/validate.h"

namespace toonkit::cli {

namespace {
struct ValidateArgs {
    SceneOptions scene;
    std::string renderers = rendererNameList(",");
    std::string report;
    std::string thresholdsDir;
    double timeout = 600;
};
}  // namespace

Command addValidateCommand(CLI::App& root) {
    auto a = std::make_shared<ValidateArgs>();
    a->scene.width = 320;
    a->scene.height = 240;
    CLI::App* app = root.add_subcommand(
        "validate",
        "Render a scene with toonkit, Blender and POV-Ray, diff each against toonkit's, and write\n"
        "DIR/report.json and DIR/index.html. Exit status 0 only if every pair passes; a renderer\n"
        "that is missing or fails counts as a failure.\n"
        "With --plan PLAN.json instead of SCENE: every case of the plan, locally (--jobs N), one "
        "shard (--shard I/N)\n"
        "or as a Slurm array job (--slurm); exit status that of the worst case.");
    addSceneOptions(*app, a->scene);
    app->add_option("--renderers", a->renderers, "comma-separated: " + rendererNameList(","))
        ->capture_default_str();
    app->add_option("--report", a->report, "folder for the report and its images")->required();
    app->add_option(
        "--thresholds-dir", a->thresholdsDir,
        "folder with <renderer>.json thresholds (default: toonkit's own, from thresholds/)");
    app->add_option("--timeout", a->timeout, "seconds each external renderer may take")
        ->capture_default_str();
    app->get_option("SCENE")->required(false);
    std::shared_ptr<PlanArgs> plan = addPlanOptions(*app);
    return {
        app, [a, plan, app]() {
            if (!plan->plan.empty()) {
                for (const char* o : {"SCENE", "--material", "--width", "--height",
                                      "--light-intensity", "--renderers", "--thresholds-dir",
                                      "--timeout", "--camera", "--animation", "--time"})
                    if (app->get_option(o)->count())
                        usageError(std::string("--plan: ") + o +
                                   " comes from the plan (docs/plans.md), not the command line");
                return runPlanCommand(*plan, a->report);
            }
            if (a->scene.scene.empty()) usageError("a SCENE (or --plan PLAN.json) is required");
            ValidateConfig c;
            c.scenePath = a->scene.scene;
            c.materialArgs = a->scene.materials;
            c.poseArgs = a->scene.poseArgs();
            c.width = a->scene.width;
            c.height = a->scene.height;
            c.reportDir = a->report;
            c.thresholdsDir = a->thresholdsDir;
            c.timeoutSeconds = a->timeout;
            RenderOptions ro;
            ro.width = c.width;
            ro.height = c.height;
            validateRenderOptions(ro);
            if (!(a->timeout > 0 && a->timeout <= 86400))
                usageError("--timeout must be between 0 and 86400 seconds");
            c.renderers.clear();
            std::stringstream ss(a->renderers);
            std::string r;
            while (std::getline(ss, r, ',')) {
                if (!findRendererBackend(r))
                    usageError("--renderers: unknown renderer '" + r +
                               "' (known: " + rendererNameList() + ")");
                c.renderers.push_back(r);
            }
            LoadedScene loaded = loadSceneAndMaterials(a->scene, "validate");
            returnFreedMemory();
            ValidateReport rep =
                runValidation(c, loaded.scene, loaded.materials, [](const std::string& line) {
                    std::cerr << "toonkit validate: " << line << std::endl;
                });
            writeValidateReport(rep);
            std::cout << "report: " << c.reportDir << "/index.html (and report.json)\n";
            for (const auto& res : rep.results)
                if (!res.reference)
                    std::cout << "toonkit vs " << res.name << ": "
                              << (!res.ran ? std::string("FAILURE (") +
                                                 res.failure.substr(0, res.failure.find('\n')) + ")"
                                           : std::string(toString(res.diff->verdict)))
                              << "\n";
            std::cout << (rep.passed() ? "PASS" : "FAILURE") << "\n";
            return rep.passed() ? 0 : 1;
        }};
}

}  // namespace toonkit::cli
