#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/common.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/export/pov_exporter.h"
#include "toonkit/export/render_external.h"
#include "toonkit/export/templates.h"
#include "toonkit/image/image.h"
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
    if (fileExtensionLower(a.output) != ext) usageError("-o " + a.output + ": the output must end in " + ext);
    if (!a.render.empty() && fileExtensionLower(a.render) != ".png")
        usageError("--render " + a.render + ": the rendered image must be a .png");
    if (!(a.timeout > 0 && a.timeout <= 86400)) usageError("--timeout must be between 0 and 86400 seconds");
    RenderOptions ro;
    ro.width = a.scene.width;
    ro.height = a.scene.height;
    validateRenderOptions(ro);
    Prepared p;
    if (!a.background.empty()) p.background = parseBackground(a.background);
    p.loaded = loadSceneAndMaterials(a.scene, command);
    return p;
}

void addExportOptions(CLI::App* app, ExportArgs& a, const std::string& what) {
    addSceneOptions(*app, a.scene);
    app->add_option("-o,--output", a.output, what)->required();
    app->add_option("--background", a.background, "background colour R,G,B in 0..1 (default: black)");
    app->add_option("--render", a.render, "also render the export to this PNG with the real renderer");
    app->add_option("--timeout", a.timeout, "seconds the renderer may take before it is stopped")->capture_default_str();
}

}  // namespace

Command addExportCommand(CLI::App& root) {
    CLI::App* app = root.add_subcommand("export", "Export a scene and its HBToon materials to POV-Ray or Blender");
    app->require_subcommand(1);

    auto pov = std::make_shared<ExportArgs>();
    CLI::App* povApp = app->add_subcommand(
        "pov",
        "Write a POV-Ray 3.7 scene (OUT.pov), hbtoon.inc beside it, and OUT_meshes.inc for large meshes.\n"
        "Render it with: povray +IOUT.pov +OIMAGE.png +W<width> +H<height> -D");
    addExportOptions(povApp, *pov, "output scene (.pov)");

    auto run = [pov]() {
        Prepared p = prepare(*pov, ".pov", "export pov");
        PovExportOptions o;
        o.width = pov->scene.width;
        o.height = pov->scene.height;
        o.background = p.background;
        std::vector<std::string> written = writePovFiles(pov->output, p.loaded.scene, p.loaded.materials, o);
        std::string list;
        for (const auto& w : written) list += (list.empty() ? "" : ", ") + w;
        std::cerr << "toonkit export pov: wrote " << list << "\n";
        if (!pov->render.empty()) {
            ExternalRender r = renderPov(pov->output, pov->render, o.width, o.height, pov->timeout);
            std::cerr << "toonkit export pov: " << r.summary << "\n";
        }
        return 0;
    };
    auto bl = std::make_shared<ExportArgs>();
    CLI::App* blApp = app->add_subcommand(
        "blender",
        "Write a Blender 3.4 Python script that builds the scene with HBToon node materials.\n"
        "  blender -b --factory-startup -P OUT.py -- -o IMAGE.png      renders it (EEVEE)\n"
        "  blender -b --factory-startup -P OUT.py -- --save FILE.blend saves it for artists");
    addExportOptions(blApp, *bl, "output script (.py)");
    auto runBlender = [bl]() {
        Prepared p = prepare(*bl, ".py", "export blender");
        BlenderExportOptions o;
        o.width = bl->scene.width;
        o.height = bl->scene.height;
        o.background = p.background;
        writeBlenderSceneFile(bl->output, p.loaded.scene, p.loaded.materials, o);
        std::cerr << "toonkit export blender: wrote " << bl->output << "\n";
        if (!bl->render.empty()) {
            ExternalRender r = renderBlender(bl->output, bl->render, bl->timeout);
            std::cerr << "toonkit export blender: " << r.summary << "\n";
        }
        return 0;
    };
    return {app, [povApp, run, blApp, runBlender]() {
                if (povApp->parsed()) return run();
                if (blApp->parsed()) return runBlender();
                return 2;
            }};
}

}  // namespace toonkit::cli
