#include "toonkit/export/backends.h"

#include <filesystem>

#include "toonkit/export/blender_exporter.h"
#include "toonkit/export/pov_exporter.h"
#include "toonkit/export/templates.h"
#include "toonkit/util/error.h"
#include "toonkit/util/subprocess.h"

namespace fs = std::filesystem;

namespace toonkit {

namespace {

// --- POV-Ray 3.7 -------------------------------------------------------------------------
std::vector<std::string> writePovExport(const std::string& path, const Scene& scene,
                                        const std::vector<Material>& materials,
                                        const ExportSettings& settings) {
    PovExportOptions o;
    o.width = settings.width;
    o.height = settings.height;
    o.background = settings.background;
    return writePovFiles(path, scene, materials, o);
}

// Run in the scene's folder, so that its #include "hbtoon.inc" is found. -D no display, -A
// no antialiasing (pixel comparisons), +FN8 8-bit PNG, -V -GS -GR quiet.
// POV-Ray splits an option at spaces unless its value is in double quotes (a name with a
// double quote in it cannot be passed at all), so any value but a plain path is quoted. +UA: an
// alpha channel, the background's transmit 1 giving alpha 0, as toonkit's and Blender's images
// have.
RenderCommand povRenderCommand(const std::string& scenePath, const std::string& imagePath,
                               int width, int height) {
    const fs::path scene = fs::absolute(scenePath);
    const std::string name = scene.filename().string(), image = fs::absolute(imagePath).string();
    if (name.find('"') != std::string::npos || image.find('"') != std::string::npos)
        throw Error(scenePath + ": POV-Ray cannot be given a file name with a double quote in it");
    auto value = [](const std::string& v) {
        return v.find_first_not_of(
                   "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._/+-") ==
                       std::string::npos
                   ? v
                   : "\"" + v + "\"";
    };
    return {{"povray", "+I" + value(name), "+O" + value(image), "+W" + std::to_string(width),
             "+H" + std::to_string(height), "-D", "-A", "+FN8", "+UA", "-V", "-GS", "-GR"},
            scene.parent_path().string(),
            scene.parent_path().string()};
}

// --- Blender 3.4 (EEVEE) -------------------------------------------------------------------
std::vector<std::string> writeBlenderExport(const std::string& path, const Scene& scene,
                                            const std::vector<Material>& materials,
                                            const ExportSettings& settings) {
    BlenderExportOptions o;
    o.width = settings.width;
    o.height = settings.height;
    o.background = settings.background;
    writeBlenderSceneFile(path, scene, materials, o);
    return {path};
}

// The script's size comes from its own data; --python-exit-code makes a Python error fail.
// No user preferences or add-ons, no scripts embedded in .blend files (and a HOME of its own,
// runRenderCommand()), so neither Blender nor its Python reads the user's configuration.
RenderCommand blenderRenderCommand(const std::string& scriptPath, const std::string& imagePath, int,
                                   int) {
    const fs::path script = fs::absolute(scriptPath);
    return {{"blender", "-b", "--factory-startup", "--disable-autoexec", "--python-exit-code", "1",
             "-P", script.string(), "--", "-o", fs::absolute(imagePath).string()},
            "",
            script.parent_path().string()};
}

const RendererBackend kBackends[] = {
    {"toonkit", "", "", "", "", nullptr, nullptr},
    {"blender", "blender", ".py", "script",
     "Write a Blender 3.4 Python script that builds the scene with HBToon node materials.\n"
     "  blender -b --factory-startup -P OUT.py -- -o IMAGE.png      renders it (EEVEE)\n"
     "  blender -b --factory-startup -P OUT.py -- --save FILE.blend saves it for artists",
     writeBlenderExport, blenderRenderCommand},
    {"pov", "povray", ".pov", "scene",
     "Write a POV-Ray 3.7 scene (OUT.pov), hbtoon.inc beside it, and OUT_meshes.inc for large "
     "meshes.\n"
     "Render it with: povray +IOUT.pov +OIMAGE.png +W<width> +H<height> -D",
     writePovExport, povRenderCommand},
};

}  // namespace

std::span<const RendererBackend> rendererBackends() { return kBackends; }

const RendererBackend* findRendererBackend(std::string_view name) {
    for (const auto& b : kBackends)
        if (name == b.name) return &b;
    return nullptr;
}

std::vector<std::string> rendererNames() {
    std::vector<std::string> out;
    for (const auto& b : kBackends) out.push_back(b.name);
    return out;
}

std::string rendererNameList(const std::string& separator) {
    std::string out;
    for (const auto& b : kBackends) out += (out.empty() ? "" : separator) + std::string(b.name);
    return out;
}

CompareThresholds builtinThresholds(const std::string& renderer) {
    std::string name = "thresholds/" + renderer + ".json";
    return parseThresholds(exportTemplate(name), "toonkit's built-in " + name);
}

ExternalRender renderExport(const RendererBackend& backend, const std::string& exportPath,
                            const std::string& imagePath, int width, int height,
                            double timeoutSeconds) {
    if (!backend.exports())
        throw Error(std::string("internal: ") + backend.name + " renders in-process");
    TempFolder tmp(std::string("toonkit-") + backend.name);
    const std::string produced = tmp.file("render.png");
    const RenderCommand command = backend.renderCommand(exportPath, produced, width, height);
    return runRenderCommand(backend.program, command, tmp, produced, imagePath, timeoutSeconds);
}

ExternalRender renderPov(const std::string& scenePath, const std::string& imagePath, int width,
                         int height, double timeoutSeconds) {
    return renderExport(*findRendererBackend("pov"), scenePath, imagePath, width, height,
                        timeoutSeconds);
}

ExternalRender renderBlender(const std::string& scriptPath, const std::string& imagePath,
                             double timeoutSeconds) {
    return renderExport(*findRendererBackend("blender"), scriptPath, imagePath, 0, 0,
                        timeoutSeconds);
}

}  // namespace toonkit
