#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/common.h"
#include "toonkit/export/backends.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/util/fileutil.h"

namespace fs = std::filesystem;

namespace toonkit::cli {

namespace {

struct ExportArgs {
    SceneOptions scene;
    std::string output, render, background;
    double timeout = 300;
};

struct Prepared {
    LoadedScene loaded;
    std::optional<glm::vec3> background;
};

// What both exporters do first: check the options, load the scene and bind its materials.
Prepared prepare(const ExportArgs& a, const std::string& ext, const std::string& command) {
    if (fileExtensionLower(a.output) != ext)
        usageError("-o " + a.output + ": the output must end in " + ext);
    if (!a.render.empty() && fileExtensionLower(a.render) != ".png")
        usageError("--render " + a.render + ": the rendered image must be a .png");
    if (!(a.timeout > 0 && a.timeout <= 86400))
        usageError("--timeout must be between 0 and 86400 seconds");
    RenderOptions ro;
    ro.width = a.scene.width;
    ro.height = a.scene.height;
    validateRenderOptions(ro);
    Prepared p;
    if (!a.background.empty()) p.background = parseBackground(a.background);
    p.loaded = loadSceneAndMaterials(a.scene, command);
    returnFreedMemory();
    return p;
}

void addExportOptions(CLI::App* app, ExportArgs& a, const std::string& what) {
    addSceneOptions(*app, a.scene);
    app->add_option("-o,--output", a.output, what)->required();
    app->add_option("--background", a.background,
                    "background colour R,G,B in 0..1 (default: black)");
    app->add_option("--render", a.render,
                    "also render the export to this PNG with the real renderer");
    app->add_option("--timeout", a.timeout, "seconds the renderer may take before it is stopped")
        ->capture_default_str();
}

}  // namespace

Command addExportCommand(CLI::App& root) {
    CLI::App* app = root.add_subcommand(
        "export", "Export a scene and its HBToon materials to POV-Ray or Blender");
    app->require_subcommand(1);
    // One subcommand per renderer backend that exports (export/backends.h).
    std::vector<std::pair<CLI::App*, std::function<int()>>> subcommands;
    for (const RendererBackend& backend : rendererBackends()) {
        if (!backend.exports()) continue;
        auto args = std::make_shared<ExportArgs>();
        const std::string ext = backend.exportExtension;
        CLI::App* sub = app->add_subcommand(backend.name, backend.exportHelp);
        addExportOptions(sub, *args,
                         "output " + std::string(backend.exportNoun) + " (" + ext + ")");
        const std::string command = "export " + std::string(backend.name);
        subcommands.emplace_back(sub, [args, &backend, ext, command]() {
            Prepared p = prepare(*args, ext, command);
            ExportSettings settings{args->scene.width, args->scene.height, p.background};
            std::vector<std::string> written =
                backend.writeExport(args->output, p.loaded.scene, p.loaded.materials, settings);
            std::string list;
            for (const auto& w : written) list += (list.empty() ? "" : ", ") + w;
            std::cerr << "toonkit " << command << ": wrote " << list << "\n";
            if (!args->render.empty()) {
                ExternalRender r = renderExport(backend, args->output, args->render, settings.width,
                                                settings.height, args->timeout);
                std::cerr << "toonkit " << command << ": " << r.summary << "\n";
            }
            return 0;
        });
    }
    return {app, [subcommands]() {
                for (const auto& [sub, run] : subcommands)
                    if (sub->parsed()) return run();
                return 2;
            }};
}

}  // namespace toonkit::cli
