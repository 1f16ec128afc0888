#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "toonkit/image/image.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/util/fileutil.h"

namespace toonkit::cli {

namespace {
struct RenderArgs {
    SceneOptions scene;
    std::string output;
    int samples = 1;
    std::string background;
    bool stats = false;
    unsigned threads = 0;
    int shadowMapSize = kDefaultShadowMapSize;
};
// Resident memory of this process, from /proc/self/statm (0 where there is none).
double residentMb() {
    std::FILE* f = std::fopen("/proc/self/statm", "r");
    if (!f) return 0;
    unsigned long pages = 0, resident = 0;
    const int n = std::fscanf(f, "%lu %lu", &pages, &resident);
    std::fclose(f);
    return n == 2 ? resident * 4096.0 / (1 << 20) : 0;
}

double msSince(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// What --stats prints besides the renderer's own RenderStats.
struct StatsLine {
    double loadMs, renderMs, writeMs, renderRssGrowthMb;
    size_t triangles;
    unsigned threads;
};

// Milliseconds to the microsecond, so the line stays short.
double ms(double v) { return std::round(v * 1000) / 1000; }

// A pass's rasterizer counters, under keys prefixed with the pass ("shadow_triangles_set_up").
void addPassJson(nlohmann::ordered_json& j, const std::string& pass, const RasterStats& p) {
    j[pass + "_triangles_in"] = p.trianglesIn;
    j[pass + "_triangles_cluster_culled"] = p.trianglesClusterCulled;
    j[pass + "_triangles_occluded"] = p.trianglesOccluded;  // behind what was drawn first
    j[pass + "_triangles_occluded_whole"] = p.trianglesOccludedWhole;  // of those, by whole runs
    j[pass + "_triangles_set_up"] = p.trianglesSetUp;                  // after culling and clipping
    j[pass + "_fragments_tested"] = p.fragmentsTested;
    j[pass + "_phases_ms"] = {ms(p.projectMs), ms(p.binMs), ms(p.rasterMs)};
}

// The --stats line.
nlohmann::ordered_json statsJson(const StatsLine& l, const RenderOptions& ro,
                                 const RenderStats& rs) {
    nlohmann::ordered_json j = {
        {"load_ms", ms(l.loadMs)},
        {"render_ms", ms(l.renderMs)},
        {"write_ms", ms(l.writeMs)},
        {"vertex_ms", ms(rs.vertexMs)},
        {"texture_ms", ms(rs.textureMs)},
        {"shadow_ms", ms(rs.shadowMs)},
        {"main_ms", ms(rs.mainMs)},
        {"shade_cpu_ms", ms(rs.shadeCpuMs)},
        {"resolve_ms", ms(rs.resolveMs)},
        {"triangles", l.triangles},
        {"shaded_pixels", rs.shadedPixels},
        {"proven_lit_pixels", rs.provenLitPixels},
        {"uniform_pixels", rs.uniformPixels},
        {"width", ro.width},
        {"height", ro.height},
        {"samples", ro.samples},
        {"threads", l.threads},
        {"render_rss_growth_mb", std::round(l.renderRssGrowthMb * 10) / 10}};
    addPassJson(j, "shadow", rs.shadowPass);
    addPassJson(j, "main", rs.mainPass);
    return j;
}
}  // namespace

Command addRenderCommand(CLI::App& root) {
    auto args = std::make_shared<RenderArgs>();
    CLI::App* app = root.add_subcommand(
        "render", "Render a glTF scene with HBToon materials (toonkit's rasterizer)");
    addSceneOptions(*app, args->scene);
    app->add_option("-o,--output", args->output,
                    "output image: .png (8-bit), .exr (float) or .tif (16-bit)")
        ->required();
    app->add_option("--samples", args->samples, "samples per pixel: 1, 4, 9 or 16 (n×n grid)")
        ->capture_default_str();
    app->add_option("--background", args->background,
                    "background colour R,G,B in 0..1 (default: black, alpha 0)");
    app->add_option("--shadow-map-size", args->shadowMapSize, "shadow map resolution")
        ->capture_default_str();
    app->add_option("--threads", args->threads, "worker threads (0 = all cores)")
        ->capture_default_str();
    app->add_flag("--stats", args->stats,
                  "print one JSON line of timings (load_ms, render_ms, write_ms, ...) on stdout");
    return {app, [args]() {
                if (!isSupportedOutputImage(args->output))
                    usageError("-o " + args->output +
                               ": unsupported output format (use .png, .exr or .tif)");
                RenderOptions ro;
                ro.width = args->scene.width;
                ro.height = args->scene.height;
                ro.samples = args->samples;
                ro.shadowMapSize = args->shadowMapSize;
                if (!args->background.empty()) ro.background = parseBackground(args->background);
                validateRenderOptions(ro);
                if (args->threads > 256) usageError("--threads must be at most 256");

                ThreadPool pool(args->threads);
                auto t0 = std::chrono::steady_clock::now();
                LoadedScene loaded = loadSceneAndMaterials(args->scene, "render", &pool);
                double loadMs = msSince(t0);

                Renderer renderer(pool);
                RenderStats rs;
                auto t1 = std::chrono::steady_clock::now();
                // A PNG is rendered to 8 bits directly: the same pixels, a quarter of the memory.
                const bool png = fileExtensionLower(args->output) == ".png";
                renderer.reserve(loaded.scene, loaded.materials, ro, png);
                returnFreedMemory();
                const double rssBeforeMb = residentMb();
                Image image;
                Image8 image8;
                if (png)
                    image8 = renderer.render8(loaded.scene, loaded.materials, ro, &rs);
                else
                    image = renderer.render(loaded.scene, loaded.materials, ro, &rs);
                double renderMs = msSince(t1);
                const double renderRssMb = residentMb() - rssBeforeMb;

                auto t2 = std::chrono::steady_clock::now();
                if (png)
                    writeImage(args->output, image8, &pool);
                else
                    writeImage(args->output, image, &pool);
                double writeMs = msSince(t2);
                if (args->stats) {
                    StatsLine line{loadMs,
                                   renderMs,
                                   writeMs,
                                   renderRssMb,
                                   loaded.scene.triangleCount(),
                                   pool.threadCount()};
                    std::cout << statsJson(line, ro, rs).dump() << std::endl;
                }
                std::cerr << "toonkit render: wrote " << args->output << " (" << ro.width << "x"
                          << ro.height << ")\n";
                return 0;
            }};
}

}  // namespace toonkit::cli
