// toonkit's rasterizer under Google Benchmark, at 1920×1080. Scenes are built in memory.
//   build/bench/toonkit_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// With --scene FILE.glb [--material [NAME=]FILE]..., as toonkit_gl_reference takes them, it also
// runs BM_SceneFile: that file, its camera and light and those materials, loaded as
// `toonkit render` loads them, so that llvmpipe and toonkit can be timed on the same scene.
// Each benchmark runs with 1 and 2 threads (the /threads:N suffix is toonkit's pool size).
// A frame is Renderer::render8(), the 8-bit image `toonkit render -o x.png` writes: the float
// image of render() (33 MB at 1080p, for EXR and TIFF output) costs a third more on one thread.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <glm/gtc/matrix_transform.hpp>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"
#include "toonkit/scene/topology.h"

using namespace toonkit;

namespace {

MeshInstance instance(const MeshData& d, int slot, glm::mat4 m, const std::string& name) {
    MeshInstance i;
    i.name = name;
    i.materialSlot = slot;
    i.objectPositions = d.positions;
    i.objectNormals = d.normals;
    i.indices = d.indices;
    i.worldFromObject = m;
    deriveTopology(i);  // as the glTF loader does
    return i;
}

Camera lookFrom(glm::vec3 eye, glm::vec3 at, float yfov = 0.75f) {
    Camera c;
    c.fromFile = true;
    c.worldFromCamera = glm::inverse(glm::lookAt(eye, at, glm::vec3(0, 1, 0)));
    c.yfov = yfov;
    c.znear = 0.1f;
    c.zfar = 50;
    return c;
}

struct BenchScene {
    Scene scene;
    std::vector<Material> materials;
};

Material toon(bool outline) {
    Material m;
    m.color = {1, 0.74f, 0.46f, 1};
    m.ambientColor = {0.2f, 0.1f, 0.15f, 1};
    m.shadowThreshold = 0.1f;
    m.enableSpecular = m.enableRim = true;
    m.specularIntensity = 18;
    m.enableOutline = outline;
    m.outlineSize = 0.02f;
    return m;
}

// ~1,000,000-triangle sphere over a ground plane; seamed: the sphere as exporters write it
// (makeUvSphereSeamed: split seam and poles), the same size.
const BenchScene& headline(float sphereScale = 1.0f, float distance = 3.8f, bool seamed = false) {
    static std::map<std::tuple<float, float, bool>, std::unique_ptr<BenchScene>> cache;
    auto& slot = cache[{sphereScale, distance, seamed}];
    if (!slot) {
        slot = std::make_unique<BenchScene>();
        Scene& s = slot->scene;
        MeshData sphere = seamed ? makeUvSphereSeamed(1, 708, 708) : makeUvSphere(1, 708, 708);
        s.meshes.push_back(instance(sphere, 0,
                                    glm::translate(glm::mat4(1), {0, 1.05f, 0}) *
                                        glm::scale(glm::mat4(1), glm::vec3(sphereScale)),
                                    "sphere"));
        s.meshes.push_back(instance(makePlane(6), 1, glm::mat4(1), "ground"));
        s.materialSlots = {{"Ball", glm::vec4(1)}, {"Ground", glm::vec4(1)}};
        glm::vec3 dir = glm::normalize(glm::vec3(2.2f, 0.9f, 3.0f));
        s.camera = lookFrom(glm::vec3(0, 0.9f, 0) + dir * distance, {0, 0.95f, 0});
        s.light.towardsLight = glm::normalize(glm::vec3(0.45f, 0.8f, 0.35f));
        slot->materials = {toon(true), toon(false)};
        slot->materials[1].color = {0.45f, 0.65f, 0.4f, 1};
    }
    return *slot;
}

// 10,000 large overlapping triangles facing the camera, near to far or far to near.
const BenchScene& overlapping(bool frontToBack) {
    static std::unique_ptr<BenchScene> cache[2];
    auto& slot = cache[frontToBack];
    if (!slot) {
        slot = std::make_unique<BenchScene>();
        MeshData d;
        const int n = 10000;
        for (int i = 0; i < n; ++i) {
            int k = frontToBack ? i : n - 1 - i;
            float z = -1.0f - 8.0f * k / n;
            float ox = std::sin(i * 1.3f) * 0.3f, oy = std::cos(i * 0.7f) * 0.3f;
            uint32_t b = static_cast<uint32_t>(d.positions.size());
            float r = -z * 0.12f;  // about 130 px across at 1080p
            d.positions.insert(d.positions.end(),
                               {{ox - r, oy - r, z}, {ox + r * 1.2f, oy - r, z}, {ox, oy + r, z}});
            d.normals.insert(d.normals.end(), 3, glm::vec3(0, 0, 1));
            d.indices.insert(d.indices.end(), {b, b + 1, b + 2});
        }
        slot->scene.meshes.push_back(instance(d, 0, glm::mat4(1), "layers"));
        slot->scene.materialSlots = {{"Layer", glm::vec4(1)}};
        slot->scene.camera = lookFrom({0, 0, 0}, {0, 0, -1}, 1.2f);
        slot->scene.light.towardsLight = glm::normalize(glm::vec3(0.2f, 0.3f, 1));
        slot->materials = {toon(false)};
    }
    return *slot;
}

const BenchScene& fullScreen() {
    static std::unique_ptr<BenchScene> slot;
    if (!slot) {
        slot = std::make_unique<BenchScene>();
        MeshData d;
        d.positions = {{-10, -10, -1}, {10, -10, -1}, {10, 10, -1}, {-10, 10, -1}};
        d.normals.assign(4, glm::vec3(0, 0, 1));
        d.indices = {0, 1, 2, 0, 2, 3};
        slot->scene.meshes.push_back(instance(d, 0, glm::mat4(1), "quad"));
        slot->scene.materialSlots = {{"Fill", glm::vec4(1)}};
        slot->scene.camera = lookFrom({0, 0, 0}, {0, 0, -1});
        slot->scene.light.towardsLight = glm::normalize(glm::vec3(0.2f, 0.3f, 1));
        slot->materials = {toon(false)};
    }
    return *slot;
}

void run(benchmark::State& state, const BenchScene& bs, RenderOptions o) {
    ThreadPool pool(static_cast<unsigned>(state.range(0)));
    Renderer renderer(pool);
    o.width = 1920;
    o.height = 1080;
    RenderStats st;
    double shadow = 0, main = 0, shade = 0, vertex = 0, project = 0, bin = 0, firstTexture = -1;
    for (auto _ : state) {
        Image8 img = renderer.render8(bs.scene, bs.materials, o, &st);
        if (firstTexture < 0) firstTexture = st.textureMs;
        benchmark::DoNotOptimize(img.rgba.data());
        shadow += st.shadowMs;
        main += st.mainMs;
        shade += st.shadeCpuMs;
        vertex += st.vertexMs;
        project += st.mainPass.projectMs;
        bin += st.mainPass.binMs;
    }
    // What decoding the images adds to a frame whose buffers are warm: a frame without the
    // textures makes the renderer drop them, and the next frame decodes them again (the
    // median of three such frames).
    std::vector<double> decodingFrames;
    std::vector<Material> untextured = bs.materials;
    for (Material& m : untextured) m.mainTex.reset();
    if (untextured != bs.materials)
        for (int k = 0; k < 3; ++k) {
            renderer.render8(bs.scene, untextured, o);
            const auto t0 = std::chrono::steady_clock::now();
            benchmark::DoNotOptimize(renderer.render8(bs.scene, bs.materials, o).rgba.data());
            decodingFrames.push_back(
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count());
        }
    std::sort(decodingFrames.begin(), decodingFrames.end());
    const double n = static_cast<double>(state.iterations());
    state.counters["vertex_ms"] = vertex / n;
    state.counters["shadow_ms"] = shadow / n;
    state.counters["main_ms"] = main / n;
    // The main pass's projection and binning phases; the rest of it rasterizes and shades.
    state.counters["main_project_ms"] = project / n;
    state.counters["main_bin_ms"] = bin / n;
    state.counters["shade_cpu_ms"] = shade / n;
    // The renderer decodes each image in its first frame and keeps it: how long decoding
    // takes (on one thread, while the others transform vertices), and that frame's time.
    state.counters["first_frame_texture_ms"] = firstTexture;
    if (!decodingFrames.empty()) state.counters["decoding_frame_ms"] = decodingFrames[1];
    const double tris = static_cast<double>(bs.scene.triangleCount()) *
                        ((o.shadows ? 1 : 0) + (o.outlines ? 2 : 1));
    state.counters["triangles/s"] =
        benchmark::Counter(tris, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["shaded_px/s"] = benchmark::Counter(
        static_cast<double>(st.shadedPixels), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Headline(benchmark::State& s) { run(s, headline(), {}); }
void BM_HeadlineSeamed(benchmark::State& s) { run(s, headline(1.0f, 3.8f, true), {}); }
// The seamed headline with the outline on smooth normals (_OutlineNormals: smooth): each
// frame averages the normals of the sphere's coincident vertices (smoothOutlineNormals()).
void BM_HeadlineSmoothOutline(benchmark::State& s) {
    static const BenchScene bs = [] {
        BenchScene smooth = headline(1.0f, 3.8f, true);  // copied once, not per repetition
        smooth.materials[0].outlineNormals = OutlineNormals::Smooth;
        return smooth;
    }();
    run(s, bs, {});
}
void BM_NoShadowNoOutline(benchmark::State& s) {
    RenderOptions o;
    o.shadows = o.outlines = false;
    run(s, headline(), o);
}
void BM_Tiny20px(benchmark::State& s) { run(s, headline(0.02f, 20.0f), {}); }
void BM_FullScreenFill(benchmark::State& s) {
    RenderOptions o;
    o.shadows = false;
    run(s, fullScreen(), o);
}
void BM_Overlap_FrontToBack(benchmark::State& s) {
    RenderOptions o;
    o.shadows = false;
    run(s, overlapping(true), o);
}
void BM_Overlap_BackToFront(benchmark::State& s) {
    RenderOptions o;
    o.shadows = false;
    run(s, overlapping(false), o);
}

// The 2048² shadow pass alone, through the rasterizer.
void BM_ShadowPass2048(benchmark::State& state) {
    const BenchScene& bs = headline();
    ThreadPool pool(static_cast<unsigned>(state.range(0)));
    Rasterizer raster(pool);
    FrameSetup f = computeFrameSetup(bs.scene, 1920, 1080, 2048);
    DepthTarget target;
    double project = 0, bin = 0, rasterMs = 0;
    for (auto _ : state) {
        const RasterStats st = drawShadowMap(bs.scene, f, 2048, raster, target);  // as rendered
        benchmark::DoNotOptimize(target.depth.data());
        project += st.projectMs;
        bin += st.binMs;
        rasterMs += st.rasterMs;
    }
    // The three phases: runs decided and vertices projected, triangles binned, bands drawn.
    const double n = static_cast<double>(state.iterations());
    state.counters["project_ms"] = project / n;
    state.counters["bin_ms"] = bin / n;
    state.counters["raster_ms"] = rasterMs / n;
    state.counters["triangles/s"] =
        benchmark::Counter(static_cast<double>(bs.scene.triangleCount()),
                           benchmark::Counter::kIsIterationInvariantRate);
}

// The load-time topology of the seamed headline sphere (deriveTopology(), as the glTF
// loader runs it), part by part: closed-surface test, welded shadow indices, clusters and
// each run's vertex stretches.
void BM_DeriveTopology(benchmark::State& state) {
    const BenchScene& bs = headline(1.0f, 3.8f, true);
    ThreadPool pool(static_cast<unsigned>(state.range(0)));
    MeshInstance m = bs.scene.meshes[0];
    using Clock = std::chrono::steady_clock;
    double parts[4] = {};
    for (auto _ : state) {
        const auto t0 = Clock::now();
        m.closed = isClosedSurface(m.objectPositions, m.indices, &pool);
        const auto t1 = Clock::now();
        m.shadowIndices = shadowIndices(m.objectPositions, m.indices, &pool);
        const auto t2 = Clock::now();
        m.clusters = buildTriangleClusters(m.objectPositions, m.indices, &pool);
        const auto t3 = Clock::now();
        m.runVertices = runVertexStretches(m.indices, &pool);
        m.shadowRunVertices = runVertexStretches(m.shadowIndices, &pool);
        const auto t4 = Clock::now();
        const Clock::time_point at[5] = {t0, t1, t2, t3, t4};
        for (int k = 0; k < 4; ++k)
            parts[k] += std::chrono::duration<double, std::milli>(at[k + 1] - at[k]).count();
        benchmark::DoNotOptimize(m.clusters.data());
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["closed_ms"] = parts[0] / n;
    state.counters["shadow_indices_ms"] = parts[1] / n;
    state.counters["clusters_ms"] = parts[2] / n;
    state.counters["run_vertices_ms"] = parts[3] / n;
}

// The seamed sphere's triangles in a scattered order, as Blender's exporter writes a UV sphere,
// put in a local order (what deriveTopology() does first to such a mesh): the scatter test
// and localOrder().
void BM_LocalOrder(benchmark::State& state) {
    const BenchScene& bs = headline(1.0f, 3.8f, true);
    ThreadPool pool(static_cast<unsigned>(state.range(0)));
    const MeshInstance& seamed = bs.scene.meshes[0];
    const std::vector<uint32_t> scattered = shuffledTriangles(seamed.indices, 19);
    using Clock = std::chrono::steady_clock;
    double scatterMs = 0;
    for (auto _ : state) {
        const auto t0 = Clock::now();
        const bool found = runsAreScattered(seamed.objectPositions, scattered, &pool);
        scatterMs += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (!found) state.SkipWithError("the shuffled sphere is not found scattered");
        const LocalOrder local = localOrder(seamed.objectPositions, scattered, &pool);
        benchmark::DoNotOptimize(local.indices.data());
    }
    state.counters["scatter_test_ms"] = scatterMs / static_cast<double>(state.iterations());
}

}  // namespace

double minimum(const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end());
}

#define TOONKIT_BENCH(fn)               \
    BENCHMARK(fn)                       \
        ->Arg(1)                        \
        ->Arg(2)                        \
        ->ArgName("threads")            \
        ->Unit(benchmark::kMillisecond) \
        ->UseRealTime()                 \
        ->ComputeStatistics("min", minimum)
TOONKIT_BENCH(BM_Headline);
TOONKIT_BENCH(BM_HeadlineSeamed);
TOONKIT_BENCH(BM_HeadlineSmoothOutline);
TOONKIT_BENCH(BM_NoShadowNoOutline);
TOONKIT_BENCH(BM_Tiny20px);
TOONKIT_BENCH(BM_FullScreenFill);
TOONKIT_BENCH(BM_ShadowPass2048);
TOONKIT_BENCH(BM_DeriveTopology);
TOONKIT_BENCH(BM_LocalOrder);
TOONKIT_BENCH(BM_Overlap_FrontToBack);
TOONKIT_BENCH(BM_Overlap_BackToFront);

// --- issue 16: the headline frame with both materials textured (a 512² texture, repeated 4×
// on the ground) against BM_Headline: within 1.3× is the target. The renderer decodes the
// image in its first frame only (decoding_frame_ms is such a frame).
#include <filesystem>

#include "toonkit/image/image.h"
#include "toonkit/model/texture.h"

namespace {

const BenchScene& headlineTextured() {
    static std::unique_ptr<BenchScene> slot;
    if (!slot) {
        slot = std::make_unique<BenchScene>(headline());
        const std::string png =
            (std::filesystem::temp_directory_path() / "toonkit_bench_texture.png").string();
        Image8 tex(512, 512);
        for (int y = 0; y < 512; ++y)
            for (int x = 0; x < 512; ++x) {
                uint8_t* p = tex.at(x, y);
                p[0] = static_cast<uint8_t>(x / 2);
                p[1] = static_cast<uint8_t>(y / 2);
                p[2] = ((x / 32 + y / 32) % 2) ? 230 : 40;
                p[3] = 255;
            }
        writeImage(png, tex);
        const int segments = 708, rings = 708;
        auto& sphereUv = slot->scene.meshes[0].texcoords.emplace_back();
        for (int r = 0; r <= rings; ++r)
            for (int sg = 0; sg <= segments; ++sg)
                sphereUv.push_back({float(sg) / segments, float(r) / rings});
        auto& ground = slot->scene.meshes[1];
        auto& groundUv = ground.texcoords.emplace_back();
        for (const auto& p : ground.objectPositions)
            groundUv.push_back({p.x / 12 + 0.5f, p.z / 12 + 0.5f});
        for (auto& m : slot->materials) {
            TextureRef ref;
            ref.path = png;
            ref.referencedBy = "raster_bench";
            m.mainTex = ref;
        }
        slot->materials[1].mainTex->scale = {4, 4};
    }
    return *slot;
}

void BM_HeadlineTextured(benchmark::State& s) { run(s, headlineTextured(), {}); }

// That scene's 512² PNG decoded into a Texture, as a textured frame's first decode does it (on
// one thread, whatever the pool: the /threads:N suffix only keeps the table's shape).
void BM_DecodeTexture(benchmark::State& state) {
    const std::string path = headlineTextured().materials[0].mainTex->path;
    for (auto _ : state) {
        const Texture t = decodeTexture(path);
        benchmark::DoNotOptimize(t.rgb.data());
    }
}

}  // namespace

TOONKIT_BENCH(BM_HeadlineTextured);
TOONKIT_BENCH(BM_DecodeTexture);

namespace {

// --scene and --material taken out of argv, the rest left for Google Benchmark.
struct FileArgs {
    std::string scene;
    std::vector<std::string> materials;
};
FileArgs takeFileArgs(int& argc, char** argv) {
    FileArgs out;
    int kept = 1;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if ((a == "--scene" || a == "--material") && i + 1 < argc) {
            (a == "--scene" ? out.scene : out.materials.emplace_back()) = argv[++i];
            continue;
        }
        if (a == "--scene" || a == "--material")
            throw Error("toonkit_bench: " + a + " needs a value");
        argv[kept++] = argv[i];
    }
    argc = kept;
    if (out.scene.empty() && !out.materials.empty())
        throw Error("toonkit_bench: --material needs --scene");
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    BenchScene file;
    try {
        const FileArgs args = takeFileArgs(argc, argv);
        if (!args.scene.empty()) {
            Diagnostics diag;
            file.scene = loadGltfScene(args.scene, {}, diag);
            file.materials = bindMaterials(file.scene, parseMaterialBindings(args.materials), diag);
            diag.print("toonkit_bench");
            benchmark::RegisterBenchmark("BM_SceneFile",
                                         [&file](benchmark::State& s) { run(s, file, {}); })
                ->Arg(1)
                ->Arg(2)
                ->ArgName("threads")
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime()
                ->ComputeStatistics("min", minimum);
        }
    } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
        return 2;
    }
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
