// Seamed surfaces (a UV sphere as exporters write it: the seam's two sides are not the same
// bits, the poles are split) are closed once their seams are welded (shadowIndices()), and the
// shadow pass may then cull their faces away from the light: the shadow map must be the one
// drawing every face gives.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <set>

#include "ball_scene.h"
#include "toonkit/raster/rasterizer.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/topology.h"

using namespace toonkit;

namespace {

// What the shadow pass looks like: an orthographic light over the unit sphere at `centre`.
glm::mat4 lightClip(glm::vec3 towardsLight, glm::vec3 centre) {
    const glm::vec3 up = std::abs(towardsLight.y) > 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    return glm::ortho(-1.3f, 1.3f, -1.3f, 1.3f, 0.1f, 6.0f) *
           glm::lookAt(centre + 3.0f * towardsLight, centre, up);
}

struct Drawn {
    std::vector<float> depth;
    RasterStats stats;
};

Drawn drawDepth(Rasterizer& raster, const MeshData& m, std::span<const uint32_t> indices,
                const glm::mat4& clip, Cull cull, std::span<const TriangleCluster> clusters,
                int size) {
    DrawCall d{m.positions, clip, {}, indices, cull, false, 0, clusters};
    DepthTarget t;
    t.reset(size, size, false);
    Drawn out;
    out.stats = raster.draw(std::span<const DrawCall>(&d, 1), t);
    out.depth.assign(t.depth.begin(), t.depth.end());
    return out;
}

// The largest depth difference, or infinity where one map is covered and the other is not.
float maxDepthDifference(const std::vector<float>& a, const std::vector<float>& b) {
    if (a.size() != b.size()) return INFINITY;
    float worst = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        if ((a[i] == 1.0f) != (b[i] == 1.0f)) return INFINITY;
        worst = std::max(worst, std::abs(a[i] - b[i]));
    }
    return worst;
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

TEST(Topology, ShadowIndicesWeldTheSeamsOnly) {
    const MeshData seamed = makeUvSphereSeamed(1, 160, 96);
    ASSERT_FALSE(isClosedSurface(seamed.positions, seamed.indices));
    const std::vector<uint32_t> welded = shadowIndices(seamed.positions, seamed.indices);
    ASSERT_EQ(welded.size(), seamed.indices.size());
    EXPECT_TRUE(isClosedSurface(seamed.positions, welded));
    size_t moved = 0;
    for (size_t i = 0; i < welded.size(); ++i) {
        if (welded[i] == seamed.indices[i]) continue;
        ++moved;
        const glm::vec3 d = seamed.positions[welded[i]] - seamed.positions[seamed.indices[i]];
        EXPECT_LE(glm::length(d), 1e-5f) << i;
    }
    // The seam column's other side (2 corners of each quad along it, rings 1 to 94) and
    // the pole copies but one, each in its own triangle.
    EXPECT_GT(moved, 94u * 2);
    EXPECT_LT(moved, 94u * 4 + 2u * 160);
    // Closed meshes need nothing; a hole and a crack a hundredth wide are not welded.
    const MeshData welded_sphere = makeUvSphere(1, 48, 24);
    EXPECT_TRUE(shadowIndices(welded_sphere.positions, welded_sphere.indices).empty());
    const MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    const std::vector<uint32_t> holed(box.indices.begin(), box.indices.end() - 6);
    EXPECT_TRUE(shadowIndices(box.positions, holed).empty());
    // The seam's u = 1 side (the last vertex of each ring) moved off by a hundredth: a crack.
    MeshData crackedOne = makeUvSphereSeamed(1, 64, 32);
    for (int r = 0; r < 31; ++r) crackedOne.positions[64 + r * 65 + 64].z += 0.01f;
    EXPECT_TRUE(shadowIndices(crackedOne.positions, crackedOne.indices).empty());
    // Blender 3.4's own 708 × 708 UV sphere, as its glTF exporter writes it, leaves vertices of
    // a few rings at the seam up to 1.5e-5 off their twins (of a radius of 1): welded, within
    // 2^kWeldToleranceExponent of the extent. Eight times that is a gap, as a hundredth is.
    for (const float off : {1.5e-5f, 8 * std::ldexp(2.0f, kWeldToleranceExponent)}) {
        MeshData gapped = makeUvSphereSeamed(1, 64, 32);
        for (int r = 5; r < 9; ++r) gapped.positions[64 + r * 65 + 64].z += off;
        ASSERT_FALSE(isClosedSurface(gapped.positions, gapped.indices));
        const std::vector<uint32_t> w = shadowIndices(gapped.positions, gapped.indices);
        EXPECT_EQ(w.empty(), off > 1e-4f) << off;
        if (!w.empty()) EXPECT_TRUE(isClosedSurface(gapped.positions, w)) << off;
    }
}

TEST(Raster, WeldedSeamShadowMapIsTheOneEveryFaceGives) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    std::mt19937 rng(18);
    std::uniform_real_distribution<float> unit(-1, 1);
    const MeshData sphere = makeUvSphereSeamed(1, 160, 96);
    const std::vector<uint32_t> welded = shadowIndices(sphere.positions, sphere.indices);
    ASSERT_FALSE(welded.empty());
    const std::vector<TriangleCluster> clusters =
        buildTriangleClusters(sphere.positions, sphere.indices);  // as the loader builds them
    const size_t triangles = sphere.indices.size() / 3;
    for (int trial = 0; trial < 12; ++trial) {
        glm::vec3 L(unit(rng), unit(rng), unit(rng));
        if (trial == 0) L = glm::vec3(0, 0, 1);  // looking straight at the seam
        if (trial == 1) L = glm::vec3(0, 1, 0);  // down on a pole
        L = glm::normalize(L);
        const glm::vec3 centre(0.1f * unit(rng), 1.05f, 0.1f * unit(rng));
        const glm::mat4 clip = lightClip(L, centre);
        const int size = trial % 2 ? 1024 : 2048;
        const Drawn all = drawDepth(raster, sphere, sphere.indices, clip, Cull::None, {}, size);
        const Drawn culled = drawDepth(raster, sphere, welded, clip, Cull::Back, clusters, size);
        EXPECT_LT(culled.stats.trianglesSetUp, triangles / 2 + 200) << trial;
        // The same pixels covered; depth moved only where a welded vertex moved (by about
        // 2e-7 here) and the surface is seen edge-on, by at most 1e-5 of the depth range: the
        // renderer's shadow bias is at least one texel, 2e-4 of the range in this setup.
        EXPECT_LT(maxDepthDifference(all.depth, culled.depth), 1e-5f) << trial;
    }
}

// The loader's shadowIndices reach the shadow pass: the image is the one an uncull shadow
// pass gives, with half the shadow triangles.
TEST(Renderer, SeamedMeshShadowCullingChangesNothing) {
    Scene s;
    const MeshData sphere = makeUvSphereSeamed(1, 80, 48);
    auto instance = [](const MeshData& d, const char* name, const glm::mat4& worldFromObject) {
        MeshInstance m = meshInstance(d, name, worldFromObject);
        m.closed = isClosedSurface(d.positions, d.indices);
        if (!m.closed) m.shadowIndices = shadowIndices(d.positions, d.indices);
        return m;
    };
    s.meshes = {instance(sphere, "ball", glm::translate(glm::mat4(1), glm::vec3(0, 1.1f, 0))),
                instance(makePlane(6), "ground", glm::mat4(1))};
    EXPECT_FALSE(s.meshes[0].closed);
    EXPECT_FALSE(s.meshes[0].shadowIndices.empty());
    EXPECT_TRUE(s.meshes[1].shadowIndices.empty());
    viewBallOverGround(s, {0.5f, 0.8f, 0.2f});
    const Material m = shadowTestMaterial();
    const RenderOptions o = shadowTestOptions();
    ThreadPool pool(2);
    Renderer r(pool);
    RenderStats culledStats, allStats;
    const Image culled = r.render(s, {m}, o, &culledStats);
    s.meshes[0].shadowIndices.clear();
    const Image all = r.render(s, {m}, o, &allStats);
    EXPECT_EQ(culled.rgba, all.rgba);
    EXPECT_LT(culledStats.shadowPass.trianglesSetUp, sphere.indices.size() / 3 / 2 + 50);
    EXPECT_GT(allStats.shadowPass.trianglesSetUp, sphere.indices.size() / 3 * 3 / 4);
}
