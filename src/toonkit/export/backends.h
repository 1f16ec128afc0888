#pragma once
// The renderers toonkit knows, one entry each: its name (for --renderers, `toonkit export
// <name>`, the report and thresholds/<name>.json), how a scene is exported for it, and the
// command line that renders the export. `toonkit validate`, `toonkit export` and the
// validation report all read this table; adding a renderer means adding one entry.
// toonkit's own rasterizer is the first entry, the reference every other render is held
// against: it has nothing to export and renders in-process.

#include <glm/vec3.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "toonkit/export/render_external.h"
#include "toonkit/image/compare.h"
#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

// What every exporter is told.
struct ExportSettings {
    int width = 640, height = 480;
    std::optional<glm::vec3> background;
};

struct RendererBackend {
    const char* name;             // "toonkit", "blender", "pov"
    const char* program;          // the executable that renders an export; "" for toonkit
    const char* exportExtension;  // of the exported file (".py"); "" when nothing is exported
    const char* exportNoun;       // what that file is, for -o's help: "script", "scene"
    const char* exportHelp;       // `toonkit export <name> --help`'s description
    // Writes the export to `path` (and any include files beside it), each atomically;
    // returns the paths written, `path` first. Null for toonkit.
    std::vector<std::string> (*writeExport)(const std::string& path, const Scene& scene,
                                            const std::vector<Material>& materials,
                                            const ExportSettings& settings);
    // The command that renders the export at `exportPath` into `imagePath`: what runs, and
    // what the report prints to reproduce it. Null for toonkit.
    RenderCommand (*renderCommand)(const std::string& exportPath, const std::string& imagePath,
                                   int width, int height);

    bool exports() const { return writeExport != nullptr; }
};

// Every backend, toonkit first.
std::span<const RendererBackend> rendererBackends();
// Null if there is no backend of that name.
const RendererBackend* findRendererBackend(std::string_view name);
// The backends' names, in the table's order: {"toonkit", "blender", "pov"}.
std::vector<std::string> rendererNames();
// The same joined by `separator`, for usage lines and messages.
std::string rendererNameList(const std::string& separator = ", ");

// The thresholds toonkit ships for comparing `renderer`'s images with its own
// (thresholds/<renderer>.json, embedded at build time).
CompareThresholds builtinThresholds(const std::string& renderer);

// Runs backend.renderCommand for the export at `exportPath` under a timeout, in a private
// temporary folder, and moves the image to `imagePath` only if it is complete. Throws
// Error(ErrorKind::External) naming the renderer, with the last lines of its log.
ExternalRender renderExport(const RendererBackend& backend, const std::string& exportPath,
                            const std::string& imagePath, int width, int height,
                            double timeoutSeconds);

}  // namespace toonkit
