// Seamed surfaces (a UV sphere as exporters write it: the seam's two sides and the pole
// copies are not the same bits) are closed once projected, and the shadow pass may cull
// their faces away from the light: the shadow map must be, bit for bit, the one drawing
// every face gives.
#include <gtest/gtest.h>

#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <set>

#include "toonkit/raster/rasterizer.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/topology.h"

using namespace toonkit;

namespace {

// What the shadow pass looks like: an orthographic light over the unit sphere at `centre`.
glm::mat4 lightClip(glm::vec3 towardsLight, glm::vec3 centre) {
    const glm::vec3 up =
        std::abs(towardsLight.y) > 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    return glm::ortho(-1.3f, 1.3f, -1.3f, 1.3f, 0.1f, 6.0f) *
           glm::lookAt(centre + 3.0f * towardsLight, centre, up);
}

struct Drawn {
    std::vector<float> depth;
    RasterStats stats;
};

Drawn drawDepth(Rasterizer& raster, const MeshData& m, const glm::mat4& clip, Cull cull,
                std::span<const TriangleCluster> clusters, std::span<const uint32_t> seams,
                int size) {
    DrawCall d{m.positions, clip, {}, m.indices, cull, false, 0, clusters, nullptr, 0, seams};
    DepthTarget t;
    t.reset(size, size, false);
    Drawn out;
    out.stats = raster.draw(std::span<const DrawCall>(&d, 1), t);
    out.depth.assign(t.depth.begin(), t.depth.end());
    return out;
}

bool sameBits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(Topology, SeamEdgesAreTheSeams) {
    const MeshData seamed = makeUvSphereSeamed(1, 48, 24);
    ASSERT_FALSE(isClosedSurface(seamed.positions, seamed.indices));
    const std::vector<uint32_t> edges = seamEdges(seamed.positions, seamed.indices, 100000);
    // The seam's edges on either side (22 quads between the pole rings, each side) and the two
    // pole triangles' edges at it, each a pole copy and a seam vertex.
    EXPECT_EQ(edges.size() / 2, 2u * 22 + 4);
    for (uint32_t v : edges) {
        const glm::vec3 p = seamed.positions[v];
        EXPECT_NEAR(p.z, 0.0f, 1e-6f) << v;  // phi = 0 or 2 pi
        EXPECT_GE(p.x, -1e-6f) << v;
    }
    EXPECT_TRUE(seamEdges(seamed.positions, seamed.indices, 20).empty());  // over the limit
    // A welded sphere is closed: nothing to close.
    const MeshData welded = makeUvSphere(1, 48, 24);
    EXPECT_TRUE(seamEdges(welded.positions, welded.indices, 100000).empty());
    // A box with a face missing: its hole's four edges, which no projection closes.
    const MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    const std::vector<uint32_t> open(box.indices.begin(), box.indices.end() - 6);
    EXPECT_EQ(seamEdges(box.positions, open, 100).size(), 8u);
}

TEST(Raster, SeamedShadowMapIsTheOneEveryFaceGives) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    std::mt19937 rng(18);
    std::uniform_real_distribution<float> unit(-1, 1);
    const MeshData sphere = makeUvSphereSeamed(1, 160, 96);
    const std::vector<TriangleCluster> clusters =
        buildTriangleClusters(sphere.positions, sphere.indices);
    const std::vector<uint32_t> seams = seamEdges(sphere.positions, sphere.indices, 100000);
    ASSERT_FALSE(seams.empty());
    const size_t triangles = sphere.indices.size() / 3;
    for (int trial = 0; trial < 12; ++trial) {
        glm::vec3 L(unit(rng), unit(rng), unit(rng));
        if (trial == 0) L = glm::vec3(0, 0, 1);  // looking straight at the seam
        if (trial == 1) L = glm::vec3(0, 1, 0);  // down on a pole
        L = glm::normalize(L);
        const glm::vec3 centre(0.1f * unit(rng), 1.05f, 0.1f * unit(rng));
        const glm::mat4 clip = lightClip(L, centre);
        const int size = trial % 2 ? 1024 : 2048;
        const Drawn all = drawDepth(raster, sphere, clip, Cull::None, {}, {}, size);
        const Drawn culled = drawDepth(raster, sphere, clip, Cull::Back, clusters, seams, size);
        EXPECT_EQ(culled.stats.seamsOpen, 0u) << trial;
        EXPECT_LT(culled.stats.trianglesSetUp, triangles / 2 + 200) << trial;
        EXPECT_GT(all.stats.trianglesSetUp, triangles * 9 / 10) << trial;
        EXPECT_TRUE(sameBits(all.depth, culled.depth)) << trial;
    }
}

TEST(Raster, SeamsThatDoNotCloseCullNothing) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    // The seam's u = 1 side moved off the u = 0 side by a pixel or so: a real crack.
    MeshData sphere = makeUvSphereSeamed(1, 64, 32);
    const std::vector<uint32_t> seams = seamEdges(sphere.positions, sphere.indices, 100000);
    ASSERT_FALSE(seams.empty());
    std::set<uint32_t> seamVertices(seams.begin(), seams.end());
    for (uint32_t v : seamVertices)
        if (sphere.positions[v].x > 1e-6f && v % 65 == 0) sphere.positions[v].z += 0.01f;
    const glm::mat4 clip = lightClip(glm::normalize(glm::vec3(0.3f, 0.4f, 1)), {0, 1.05f, 0});
    const Drawn all = drawDepth(raster, sphere, clip, Cull::None, {}, {}, 512);
    const Drawn seamed = drawDepth(raster, sphere, clip, Cull::Back, {}, seams, 512);
    EXPECT_EQ(seamed.stats.seamsOpen, 1u);
    EXPECT_EQ(seamed.stats.trianglesSetUp, all.stats.trianglesSetUp);
    EXPECT_TRUE(sameBits(all.depth, seamed.depth));
    // The box with a hole: open whatever the projection.
    const MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    MeshData holed = box;
    holed.indices.resize(holed.indices.size() - 6);
    const std::vector<uint32_t> hole = seamEdges(holed.positions, holed.indices, 100);
    const Drawn boxAll = drawDepth(raster, holed, clip, Cull::None, {}, {}, 256);
    const Drawn boxSeamed = drawDepth(raster, holed, clip, Cull::Back, {}, hole, 256);
    EXPECT_EQ(boxSeamed.stats.seamsOpen, 1u);
    EXPECT_TRUE(sameBits(boxAll.depth, boxSeamed.depth));
}

// The renderer passes a mesh's seam edges to the shadow pass: the image is the one an uncull
// shadow pass gives, with half the shadow triangles.
TEST(Renderer, SeamedMeshShadowCullingChangesNothing) {
    Scene s;
    const MeshData sphere = makeUvSphereSeamed(1, 80, 48);
    auto instance = [](const MeshData& d, const char* name, const glm::mat4& worldFromObject) {
        MeshInstance m;
        m.name = name;
        m.materialSlot = 0;
        m.objectPositions = d.positions;
        m.objectNormals = d.normals;
        m.indices = d.indices;
        m.worldFromObject = worldFromObject;
        m.closed = isClosedSurface(d.positions, d.indices);
        if (!m.closed) m.seamEdges = seamEdges(d.positions, d.indices, m.triangleCount() / 4);
        return m;
    };
    s.meshes = {instance(sphere, "ball", glm::translate(glm::mat4(1), glm::vec3(0, 1.1f, 0))),
                instance(makePlane(6), "ground", glm::mat4(1))};
    EXPECT_FALSE(s.meshes[0].closed);
    EXPECT_FALSE(s.meshes[0].seamEdges.empty());
    EXPECT_TRUE(s.meshes[1].seamEdges.empty());
    s.materialSlots = {{"m", glm::vec4(1)}};
    s.camera.fromFile = true;
    s.camera.worldFromCamera =
        glm::inverse(glm::lookAt(glm::vec3(3, 2.5f, 4), glm::vec3(0, 0.8f, 0), glm::vec3(0, 1, 0)));
    s.camera.yfov = 0.8f;
    s.camera.znear = 0.1f;
    s.camera.zfar = 30;
    s.light.towardsLight = glm::normalize(glm::vec3(0.5f, 0.8f, 0.2f));
    Material m;
    m.shadowThreshold = 0.2f;
    m.ambientColor = glm::vec4(0.1f, 0.1f, 0.1f, 1);
    RenderOptions o;
    o.width = 240;
    o.height = 180;
    o.shadowMapSize = 512;
    ThreadPool pool(2);
    Renderer r(pool);
    RenderStats culledStats, allStats;
    const Image culled = r.render(s, {m}, o, &culledStats);
    s.meshes[0].seamEdges.clear();
    const Image all = r.render(s, {m}, o, &allStats);
    EXPECT_EQ(culled.rgba, all.rgba);
    EXPECT_EQ(culledStats.shadowPass.seamsOpen, 0u);
    EXPECT_LT(culledStats.shadowPass.trianglesSetUp, sphere.indices.size() / 3 / 2 + 50);
    EXPECT_GT(allStats.shadowPass.trianglesSetUp, sphere.indices.size() / 3 * 9 / 10);
}
