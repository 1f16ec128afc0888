// Cluster culling may only skip work: with a mesh's clusters the rasterizer must write the
// same depth and ids, bit for bit, as when it tests every triangle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <random>

#include "toonkit/raster/binning.h"
#include "toonkit/raster/rasterizer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/topology.h"
#include "toonkit/util/threadpool.h"

using namespace toonkit;

namespace {

// A flat grid of n × n quads in XZ (facing +Y), row by row.
MeshData makeGrid(int n, float size) {
    MeshData m;
    for (int z = 0; z <= n; ++z)
        for (int x = 0; x <= n; ++x) {
            m.positions.push_back(
                glm::vec3((float(x) / n - 0.5f) * size, 0, (float(z) / n - 0.5f) * size));
            m.normals.push_back(glm::vec3(0, 1, 0));
        }
    for (int z = 0; z < n; ++z)
        for (int x = 0; x < n; ++x) {
            uint32_t a = z * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
            m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
        }
    return m;
}

struct Outcome {
    bool same;
    uint64_t clusterCulled, triangles;
};

// Draws `mesh` under clipFromPosition into W×H with and without its clusters.
Outcome drawBothWays(Rasterizer& raster, const MeshData& mesh, const glm::mat4& clipFromPosition,
                     Cull cull, bool mirrored, int W, int H) {
    const std::vector<TriangleCluster> clusters =
        buildTriangleClusters(mesh.positions, mesh.indices);
    const std::vector<RunVertices> runVertices = runVertexStretches(mesh.indices);
    DrawCall d{mesh.positions, clipFromPosition, {}, mesh.indices, cull, mirrored, 0, {}};
    DepthTarget plain, culled;
    plain.reset(W, H, true);
    raster.draw(std::span<const DrawCall>(&d, 1), plain);
    // The mesh elsewhere in between, so that a vertex the culled draw does not project again
    // (it reads only vertices of runs it does not cull) holds a wrong position.
    DrawCall moved = d;
    moved.clipFromPosition = clipFromPosition * glm::translate(glm::mat4(1), glm::vec3(0.3f));
    DepthTarget scratch;
    scratch.reset(W, H, true);
    raster.draw(std::span<const DrawCall>(&moved, 1), scratch);
    d.clusters = clusters;
    d.runVertices = runVertices;
    culled.reset(W, H, true);
    const RasterStats st = raster.draw(std::span<const DrawCall>(&d, 1), culled);
    const bool same = std::equal(plain.id.begin(), plain.id.end(), culled.id.begin()) &&
                      std::memcmp(plain.depth.data(), culled.depth.data(),
                                  plain.depth.size() * sizeof(float)) == 0;
    return {same, st.trianglesClusterCulled, mesh.indices.size() / 3};
}

}  // namespace

TEST(Topology, ClusterBoundsHoldEveryTriangle) {
    const MeshData grid = makeGrid(12, 2.0f);  // 288 triangles: 4 full clusters and one of 32
    const auto clusters = buildTriangleClusters(grid.positions, grid.indices);
    ASSERT_EQ(clusters.size(), 5u);
    for (size_t k = 0; k < clusters.size(); ++k) {
        const TriangleCluster& c = clusters[k];
        EXPECT_NEAR(c.axis.y, 1.0f, 1e-6f);
        EXPECT_GT(c.cosSpread, 0.999f);
        EXPECT_NEAR(c.minDoubleArea, (2.0f / 12) * (2.0f / 12), 1e-4f);
        EXPECT_NEAR(c.maxEdge, std::sqrt(2.0f) * 2.0f / 12, 1e-4f);
        for (size_t t = k * kClusterTriangles;
             t < std::min(grid.indices.size() / 3, (k + 1) * kClusterTriangles); ++t)
            for (int i = 0; i < 3; ++i)
                EXPECT_LE(glm::length(grid.positions[grid.indices[t * 3 + i]] - c.center),
                          c.radius);
    }

    // A degenerate face leaves its run without an area bound; a fold past 90° without a cone.
    MeshData bad = makeGrid(4, 1.0f);
    bad.indices[2] = bad.indices[1];
    bad.positions.push_back(glm::vec3(0, -1, 0));
    const uint32_t below = static_cast<uint32_t>(bad.positions.size() - 1);
    bad.indices.insert(bad.indices.end(),
                       {0, 1, below});  // a second run: one face up, one sideways
    bad.indices.insert(bad.indices.end(), {0, 5, 1});
    const auto badClusters = buildTriangleClusters(bad.positions, bad.indices);
    ASSERT_EQ(badClusters.size(), 1u);
    EXPECT_EQ(badClusters[0].minDoubleArea, 0.0f);
    MeshData folded;
    folded.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1},  {0, 0, 0}, {0, 1, 0},
                        {1, 0, 0}, {0, 0, 0}, {0, -1, 0}, {1, 0, 0}};
    folded.indices = {0, 2, 1, 3, 5, 4, 6, 8, 7};  // up, towards +z, towards -z: a half-space apart
    EXPECT_LE(buildTriangleClusters(folded.positions, folded.indices)[0].cosSpread, 0.0f);
}

TEST(Topology, RunVertexStretchesHoldEveryIndex) {
    const MeshData sphere = makeUvSphere(1.0f, 120, 60);
    MeshData shuffled = sphere;  // indices in no order: the stretches may be wide, never short
    std::mt19937 rng(7);
    std::shuffle(shuffled.indices.begin(), shuffled.indices.end(), rng);
    for (const MeshData* m : std::initializer_list<const MeshData*>{&sphere, &shuffled}) {
        ThreadPool pool(2);
        const auto runs = runVertexStretches(m->indices, &pool);
        ASSERT_EQ(runs.size(), (m->indices.size() / 3 + kClusterTriangles - 1) / kClusterTriangles);
        size_t covered = 0;
        for (size_t k = 0; k < runs.size(); ++k) {
            const RunVertices& c = runs[k];
            for (size_t i = k * kClusterTriangles * 3;
                 i < std::min(m->indices.size(), (k + 1) * kClusterTriangles * 3); ++i) {
                const uint32_t v = m->indices[i];
                bool held = false;
                for (int s = 0; s < c.count; ++s) held |= v >= c.first[s] && v <= c.last[s];
                EXPECT_TRUE(held) << "run " << k << " index " << v;
            }
            ASSERT_GE(c.count, 1);
            ASSERT_LE(c.count, RunVertices::kMaxStretches);
            for (int s = 0; s < c.count; ++s) covered += c.last[s] - c.first[s] + 1;
        }
        // Along a UV sphere's rings a run reads two stretches of two rings: 2 × 33 vertices.
        if (m == &sphere) EXPECT_LE(covered, runs.size() * 2 * 40);
    }
}

// TriangleCluster's fields as its definition states them, a length at a time (the loader's
// first version): buildTriangleClusters() must give these bits.
std::vector<TriangleCluster> clustersByDefinition(const MeshData& m) {
    const size_t triangles = m.indices.size() / 3;
    std::vector<TriangleCluster> out((triangles + kClusterTriangles - 1) / kClusterTriangles);
    auto at = [&](size_t t, int i) { return glm::dvec3(m.positions[m.indices[t * 3 + i]]); };
    for (size_t k = 0; k < out.size(); ++k) {
        const size_t first = k * kClusterTriangles,
                     last = std::min(triangles, first + kClusterTriangles);
        bool finite = true;
        for (size_t i = first * 3; i < last * 3; ++i)
            finite = finite && m.indices[i] < m.positions.size() &&
                     std::isfinite(m.positions[m.indices[i]].x) &&
                     std::isfinite(m.positions[m.indices[i]].y) &&
                     std::isfinite(m.positions[m.indices[i]].z);
        if (!finite) continue;
        glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        glm::dvec3 normalSum(0);
        double minArea = std::numeric_limits<double>::max(), maxEdge = 0, radius = 0;
        for (size_t t = first; t < last; ++t) {
            for (int i = 0; i < 3; ++i) {
                lo = glm::min(lo, at(t, i));
                hi = glm::max(hi, at(t, i));
                maxEdge = std::max(maxEdge, glm::length(at(t, (i + 1) % 3) - at(t, i)));
            }
            const glm::dvec3 n = glm::cross(at(t, 1) - at(t, 0), at(t, 2) - at(t, 0));
            minArea = std::min(minArea, glm::length(n));
            if (glm::length(n) > 0) normalSum += n / glm::length(n);
        }
        const glm::dvec3 center = (lo + hi) * 0.5;
        for (size_t t = first; t < last; ++t)
            for (int i = 0; i < 3; ++i) radius = std::max(radius, glm::length(at(t, i) - center));
        TriangleCluster& c = out[k];
        c.center = glm::vec3(center);
        c.boxMin = glm::vec3(lo - glm::abs(lo) * 1e-6 - 1e-30);
        c.boxMax = glm::vec3(hi + glm::abs(hi) * 1e-6 + 1e-30);
        c.radius = static_cast<float>(
            (radius + glm::length(glm::dvec3(c.center) - center)) * (1 + 1e-5) + 1e-30);
        c.maxEdge = static_cast<float>(maxEdge * (1 + 1e-5));
        c.minDoubleArea = static_cast<float>(minArea * (1 - 1e-5));
        if (!(minArea > 0) || !(glm::length(normalSum) > 0)) continue;
        const glm::dvec3 axis = normalSum / glm::length(normalSum);
        double cosSpread = 1;
        for (size_t t = first; t < last; ++t) {
            const glm::dvec3 n = glm::cross(at(t, 1) - at(t, 0), at(t, 2) - at(t, 0));
            cosSpread = std::min(cosSpread, glm::dot(n, axis) / glm::length(n));
        }
        cosSpread -= 1e-6;
        if (cosSpread <= 0) continue;
        c.axis = glm::vec3(axis);
        c.cosSpread = static_cast<float>(cosSpread * (1 - 1e-5));
        c.sinSpread = static_cast<float>(
            std::min(1.0, std::sqrt(1 - cosSpread * cosSpread) * (1 + 1e-5) + 1e-6));
    }
    return out;
}

TEST(Topology, ClustersAreTheirDefinitionBitForBit) {
    std::vector<MeshData> meshes = {makeUvSphereSeamed(1.0f, 160, 90), makeGrid(40, 3.0f)};
    // A triangle soup: random corners, some triangles degenerate (a repeated corner).
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-2, 2);
    MeshData soup;
    for (int i = 0; i < 900; ++i) soup.positions.push_back({u(rng), u(rng), u(rng)});
    std::uniform_int_distribution<uint32_t> pick(0, 899);
    for (int t = 0; t < 3000; ++t) {
        const uint32_t a = pick(rng), b = pick(rng);
        soup.indices.insert(soup.indices.end(), {a, b, t % 7 == 0 ? a : pick(rng)});
    }
    meshes.push_back(soup);
    // Runs with a vertex that is not finite, and with an index out of range.
    MeshData broken = soup;
    broken.positions[broken.indices[5]].y = std::numeric_limits<float>::quiet_NaN();
    broken.indices[3 * 200 + 1] = static_cast<uint32_t>(broken.positions.size());
    meshes.push_back(broken);
    ThreadPool pool(2);
    for (size_t i = 0; i < meshes.size(); ++i) {
        const auto expected = clustersByDefinition(meshes[i]);
        const auto built = buildTriangleClusters(meshes[i].positions, meshes[i].indices, &pool);
        ASSERT_EQ(built.size(), expected.size()) << "mesh " << i;
        size_t cones = 0;
        for (size_t k = 0; k < built.size(); ++k) {
            EXPECT_EQ(std::memcmp(&built[k], &expected[k], sizeof(TriangleCluster)), 0)
                << "mesh " << i << " cluster " << k;
            cones += built[k].cosSpread > 0;
        }
        // The sphere and the grid have cones; the soup has none, and mesh 3 has runs with
        // none of the bounds.
        if (i < 2) EXPECT_EQ(cones, built.size()) << "mesh " << i;
    }
    EXPECT_EQ(buildTriangleClusters(meshes[3].positions, meshes[3].indices)[0].radius, 0.0f);
}

TEST(Topology, LoadTimeTopologyOnThreadsIsTheSame) {
    // Large enough for several blocks of each: 400 × 200 × 2 = 160,000 triangles.
    MeshData sphere = makeUvSphere(1.0f, 400, 200);
    ThreadPool pool(3);
    EXPECT_TRUE(isClosedSurface(sphere.positions, sphere.indices, &pool));
    const auto serial = buildTriangleClusters(sphere.positions, sphere.indices);
    const auto threaded = buildTriangleClusters(sphere.positions, sphere.indices, &pool);
    ASSERT_EQ(serial.size(), threaded.size());
    EXPECT_EQ(std::memcmp(serial.data(), threaded.data(), serial.size() * sizeof(TriangleCluster)),
              0);
    // An open surface, and an index out of range in the last block, on threads as alone.
    MeshData open = sphere;
    open.indices.resize(open.indices.size() - 3);
    EXPECT_FALSE(isClosedSurface(open.positions, open.indices, &pool));
    MeshData broken = sphere;
    broken.indices.back() = static_cast<uint32_t>(broken.positions.size());
    EXPECT_FALSE(isClosedSurface(broken.positions, broken.indices, &pool));
    EXPECT_FALSE(isClosedSurface(broken.positions, broken.indices));
    // The seam search and the welded indices, in blocks on threads as alone: the same edges in
    // the same order, the same indices, and the same refusals (an index out of range, more
    // open edges than the limit).
    const MeshData seamed = makeUvSphereSeamed(1.0f, 400, 200);
    const auto edges = seamEdges(seamed.positions, seamed.indices, 1u << 20);
    ASSERT_FALSE(edges.empty());
    EXPECT_EQ(seamEdges(seamed.positions, seamed.indices, 1u << 20, &pool), edges);
    EXPECT_TRUE(seamEdges(seamed.positions, seamed.indices, edges.size() / 2 - 1, &pool).empty());
    EXPECT_EQ(seamEdges(seamed.positions, seamed.indices, edges.size() / 2, &pool), edges);
    const auto welded = shadowIndices(seamed.positions, seamed.indices);
    ASSERT_EQ(welded.size(), seamed.indices.size());
    EXPECT_EQ(shadowIndices(seamed.positions, seamed.indices, &pool), welded);
    MeshData seamedBroken = seamed;
    seamedBroken.indices.back() = static_cast<uint32_t>(seamedBroken.positions.size());
    EXPECT_TRUE(seamEdges(seamedBroken.positions, seamedBroken.indices, 1u << 20, &pool).empty());
}

TEST(Raster, ClusterCullingNeverChangesAPixel) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    std::mt19937 rng(20261215);
    std::uniform_real_distribution<float> u(0, 1);
    uint64_t culled = 0, triangles = 0;
    int cases = 0;
    for (int i = 0; i < 60; ++i) {
        // Spheres of every density, grids seen at grazing angles (faces a hair from edge-on),
        // near, far and partly behind the camera; perspective and orthographic; both culls;
        // mirrored transforms.
        const bool grid = i % 3 == 2;
        const MeshData mesh =
            grid ? makeGrid(20 + int(u(rng) * 60), 2.0f)
                 : makeUvSphere(1.0f, 8 + int(u(rng) * 600), 4 + int(u(rng) * 300));
        const int W = 64 + int(u(rng) * 400), H = 48 + int(u(rng) * 300);
        const float distance = grid ? 1.5f + u(rng) * 6 : 1.2f + std::pow(u(rng), 2.0f) * 300;
        const glm::vec3 eye =
            distance *
            glm::normalize(glm::vec3(u(rng) - 0.5f, grid ? 0.002f * (u(rng) - 0.5f) : u(rng) - 0.5f,
                                     u(rng) - 0.5f));
        const glm::mat4 viewFromWorld =
            glm::lookAt(eye, glm::vec3(u(rng) - 0.5f, 0, u(rng) - 0.5f) * 0.8f, glm::vec3(0, 1, 0));
        const bool ortho = i % 4 == 3;
        const glm::mat4 clipFromView =
            ortho ? glm::ortho(-1.5f, 1.5f, -1.2f, 1.2f, 0.1f, distance + 3)
                  : glm::perspective(0.3f + u(rng) * 1.5f, float(W) / H, 0.05f + u(rng),
                                     distance * 3);
        glm::mat4 worldFromObject =
            glm::rotate(glm::mat4(1), u(rng) * 6.28f, glm::normalize(glm::vec3(u(rng), 1, u(rng))));
        const bool mirrored = i % 5 == 4;
        if (mirrored) worldFromObject = glm::scale(worldFromObject, glm::vec3(-1, 1, 1));
        const Cull cull = i % 2 ? Cull::Front : Cull::Back;
        const Outcome o = drawBothWays(raster, mesh, clipFromView * viewFromWorld * worldFromObject,
                                       cull, mirrored, W, H);
        EXPECT_TRUE(o.same) << "case " << i << ": " << (grid ? "grid" : "sphere") << " " << W << "x"
                            << H << (ortho ? " orthographic" : " perspective") << " distance "
                            << distance;
        culled += o.clusterCulled;
        triangles += o.triangles;
        ++cases;
    }
    // It must also do something (though far, sub-pixel spheres and grazing grids give it
    // nothing to prove).
    EXPECT_GT(culled, triangles / 20)
        << culled << " of " << triangles << " triangles in " << cases << " cases";
}

TEST(Raster, VerticesThatOnlyCulledRunsReadAreNotProjected) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    // Rings of 601 vertices: their far halves hold whole blocks of kNeedBlock.
    const MeshData sphere = makeUvSphere(1.0f, 600, 100);
    const auto clusters = buildTriangleClusters(sphere.positions, sphere.indices);
    const int W = 200, H = 150;
    const glm::mat4 clipFromPosition =
        glm::perspective(0.8f, float(W) / H, 0.1f, 10.0f) *
        glm::lookAt(glm::vec3(0.3f, 0.4f, 3.0f), glm::vec3(0.0f), glm::vec3(0, 1, 0));
    std::vector<int> visits(sphere.positions.size(), 0);
    const VertexBlockFn work = [&](size_t first, size_t count) {
        for (size_t i = first; i < first + count; ++i) ++visits[i];
    };
    const auto runVertices = runVertexStretches(sphere.indices);
    DrawCall d{sphere.positions, clipFromPosition, {}, sphere.indices, Cull::Back, false, 0,
               clusters};
    d.beforeProject = &work;
    d.runVertices = runVertices;
    DepthTarget target;
    target.reset(W, H, true);
    raster.draw(std::span<const DrawCall>(&d, 1), target);
    EXPECT_LE(*std::max_element(visits.begin(), visits.end()), 1);
    size_t missed = 0, runsDrawn = 0;
    for (size_t k = 0; k < clusters.size(); ++k) {
        if (Rasterizer::clusterCulled(d, k, W, H)) continue;
        ++runsDrawn;
        for (size_t i = k * kClusterTriangles * 3;
             i < std::min(sphere.indices.size(), (k + 1) * kClusterTriangles * 3); ++i)
            missed += visits[sphere.indices[i]] != 1;
    }
    EXPECT_EQ(missed, 0u);
    EXPECT_GT(runsDrawn, clusters.size() / 4);
    const size_t visited = std::count(visits.begin(), visits.end(), 1);
    EXPECT_LT(visited, visits.size() * 3 / 4) << visited << " of " << visits.size();
}

// A draw's clusters and runVertices are one per run of kClusterTriangles: binning reads a run's
// decision by its index, so a mismatch is a caller's bug, refused before anything is read.
TEST(Raster, ClustersAndRunVerticesMustMatchTheRuns) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    const MeshData sphere = makeUvSphere(1.0f, 64, 32);
    const auto clusters = buildTriangleClusters(sphere.positions, sphere.indices);
    const auto runVertices = runVertexStretches(sphere.indices);
    ASSERT_GT(clusters.size(), 2u);
    const glm::mat4 clip = glm::perspective(0.8f, 1.0f, 0.1f, 20.0f) *
                           glm::lookAt(glm::vec3(0, 0.5f, 4), glm::vec3(0), glm::vec3(0, 1, 0));
    DepthTarget target;
    target.reset(64, 64, true);
    auto drawWith = [&](std::span<const TriangleCluster> c, std::span<const RunVertices> r) {
        DrawCall d{sphere.positions, clip, {}, sphere.indices, Cull::Back, false, 0, c};
        d.runVertices = r;
        raster.draw(std::span<const DrawCall>(&d, 1), target);
    };
    EXPECT_NO_THROW(drawWith(clusters, runVertices));
    EXPECT_NO_THROW(drawWith(clusters, {}));
    EXPECT_NO_THROW(drawWith({}, {}));
    const std::span<const TriangleCluster> all(clusters);
    EXPECT_THROW(drawWith(all.first(all.size() - 1), {}), std::logic_error);
    const std::span<const RunVertices> runs(runVertices);
    EXPECT_THROW(drawWith(clusters, runs.first(runs.size() - 1)), std::logic_error);
    EXPECT_THROW(drawWith({}, runVertices), std::logic_error);
}

TEST(Raster, ClusterCullingKeepsCullingModesApart) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    // Runs are consecutive triangles: dense enough that a run is a small patch, not a ring.
    const MeshData sphere = makeUvSphere(1.0f, 512, 256);
    const glm::mat4 clip = glm::perspective(0.8f, 1.0f, 0.1f, 20.0f) *
                           glm::lookAt(glm::vec3(0, 0.5f, 4), glm::vec3(0), glm::vec3(0, 1, 0));
    // Cull::None culls nothing; Back and Front each skip runs, and the same image results.
    // From 4 radii away 37.5% of the sphere faces the camera and 62.5% faces away; runs
    // near the silhouette stay, so each side skips less than that.
    EXPECT_EQ(drawBothWays(raster, sphere, clip, Cull::None, false, 256, 256).clusterCulled, 0u);
    for (Cull cull : {Cull::Back, Cull::Front})
        for (bool mirrored : {false, true}) {
            const Outcome o = drawBothWays(raster, sphere, clip, cull, mirrored, 256, 256);
            EXPECT_TRUE(o.same);
            EXPECT_GT(o.clusterCulled, o.triangles / 8)
                << "cull " << int(cull) << " mirrored " << mirrored;
        }
}

// The proof itself, where it is tightest: runs of triangles, slivers among them (edges up
// to 10^5 times longer than they are wide), in one plane that faces away by as little as half a
// degree, near and far, on image sizes up to 1920×1080. Whenever a run is skipped, the per-triangle
// test must cull every one of its faces. (With the rounding margin taken out of the proof this test
// finds faces that rounding turns around.)
TEST(Raster, SkippedClustersHoldOnlyCulledFaces) {
    std::mt19937 rng(15122026);
    std::uniform_real_distribution<float> u(0, 1);
    int skipped = 0, tried = 0;
    for (int i = 0; i < 4000; ++i) {
        const int W = 32 + int(u(rng) * 1888), H = 32 + int(u(rng) * 1048);
        const float distance = 1.5f * std::pow(40.0f, u(rng));
        const glm::mat4 clipFromWorld =
            glm::perspective(0.2f + u(rng) * 1.6f, float(W) / H, 0.01f, distance * 4) *
            glm::lookAt(glm::vec3(0, 0, distance), glm::vec3(0), glm::vec3(0, 1, 0));
        const glm::vec3 center =
            glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f) * (0.3f * distance);
        const glm::vec3 toEye = glm::normalize(glm::vec3(0, 0, distance) - center);
        // A unit normal facing away from the eye by `tilt` (0.5° to 60°).
        const float tilt = glm::radians(0.5f * std::pow(120.0f, u(rng)));
        glm::vec3 side = glm::normalize(
            glm::cross(toEye, glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f)));
        const glm::vec3 normal = glm::normalize(-std::sin(tilt) * toEye + std::cos(tilt) * side);
        const glm::vec3 t0 = glm::normalize(glm::cross(normal, side)), t1 = glm::cross(normal, t0);
        const float patch = distance * 1e-4f * std::pow(1000.0f, u(rng));
        const float sliver = 5 * u(rng) * u(rng);  // widths down to 10^-sliver of the length
        MeshData m;
        for (size_t k = 0; k < kClusterTriangles; ++k) {
            const float a = u(rng) * 6.2832f, length = patch * (0.2f + 2.8f * u(rng));
            const float width = length * std::pow(10.0f, -sliver * u(rng));
            const glm::vec3 along = std::cos(a) * t0 + std::sin(a) * t1,
                            across = glm::cross(normal, along);
            const glm::vec3 c = center + patch * ((u(rng) - 0.5f) * t0 + (u(rng) - 0.5f) * t1);
            const uint32_t base = static_cast<uint32_t>(m.positions.size());
            // Counter-clockwise about `normal`: (along, across, normal) is right-handed.
            m.positions.insert(m.positions.end(),
                               {c - 0.5f * length * along, c + 0.5f * length * along,
                                c + (u(rng) - 0.5f) * length * along + width * across});
            m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
        }
        const auto clusters = buildTriangleClusters(m.positions, m.indices);
        const Cull cull = u(rng) < 0.5f ? Cull::Back : Cull::Front;
        const bool mirrored = u(rng) < 0.5f;
        const DrawCall d{m.positions, clipFromWorld, {}, m.indices, cull, mirrored, 0, clusters};
        ++tried;
        if (!Rasterizer::clusterCulled(d, 0, W, H)) continue;
        ++skipped;
        for (size_t t = 0; t < kClusterTriangles; ++t)
            ASSERT_TRUE(Rasterizer::triangleCulled(d, t, W, H))
                << "case " << i << ", face " << t << ": " << W << "x" << H << ", tilt "
                << glm::degrees(tilt) << "°, patch " << patch << " at " << distance;
    }
    // Half the cases cull the side the runs face (never skipped), and runs of sub-pixel or
    // sliver faces cannot be proven; some dozens remain (29 of 4000 with this seed).
    EXPECT_GT(skipped, 10) << skipped << " of " << tried;
}

// Clip positions given per block by a function (outline hulls) draw what the same positions
// stored do, clipped triangles included (they ask for their vertices again).
TEST(Raster, ClipPositionsOnDemandDrawTheSame) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    const MeshData sphere = makeUvSphere(1.0f, 300, 150);
    // The camera inside the sphere's far half: many triangles cross the near plane.
    const glm::mat4 clipFromObject =
        glm::perspective(1.2f, 4.0f / 3, 0.5f, 10.0f) *
        glm::lookAt(glm::vec3(0.2f, 0.1f, 0.9f), glm::vec3(0, 0, -1), glm::vec3(0, 1, 0));
    std::vector<glm::vec4> clip;
    for (const glm::vec3& p : sphere.positions) clip.push_back(clipFromObject * glm::vec4(p, 1));
    const ClipPositionsFn of = [&](size_t first, size_t count, glm::vec4* out) {
        for (size_t i = 0; i < count; ++i) out[i] = clip[first + i];
    };
    for (Cull cull : {Cull::Back, Cull::Front}) {
        DrawCall stored{{}, glm::mat4(1.0f), clip, sphere.indices, cull, false, 0, {}, nullptr, 0};
        DrawCall computed{{},  glm::mat4(1.0f), {}, sphere.indices, cull, false, 0, {},
                          &of, clip.size()};
        DepthTarget a, b;
        a.reset(320, 240, true);
        b.reset(320, 240, true);
        const RasterStats sa = raster.draw(std::span<const DrawCall>(&stored, 1), a);
        const RasterStats sb = raster.draw(std::span<const DrawCall>(&computed, 1), b);
        EXPECT_EQ(sa.trianglesSetUp, sb.trianglesSetUp);
        EXPECT_TRUE(std::equal(a.id.begin(), a.id.end(), b.id.begin()));
        EXPECT_EQ(std::memcmp(a.depth.data(), b.depth.data(), a.depth.size() * sizeof(float)), 0);
        size_t drawn = 0;
        for (uint32_t id : a.id) drawn += id != 0;
        // From inside, the sphere's back faces fill most of the view.
        if (cull == Cull::Front) EXPECT_GT(drawn, 320u * 240u / 2);
    }
}

namespace {

// An object and its outline hull as the renderer draws them: the hull first (front faces
// culled, clip positions on demand: p + size · n, clip z + offset), the object after it.
struct HullScene {
    MeshData mesh = makeUvSphere(1.0f, 240, 120);
    std::vector<TriangleCluster> clusters = buildTriangleClusters(mesh.positions, mesh.indices);
    glm::mat4 clipFromObject =
        glm::perspective(0.7f, 4.0f / 3, 0.5f, 20.0f) *
        glm::lookAt(glm::vec3(0.5f, 1.0f, 4.0f), glm::vec3(0, -0.2f, 0), glm::vec3(0, 1, 0));
    float size = 0.05f, offset = 0.02f;
    Cull hullCull = Cull::Front;
    ClipPositionsFn hullClip = [this](size_t first, size_t count, glm::vec4* out) {
        for (size_t i = 0; i < count; ++i) {
            const glm::vec3 p = mesh.positions[first + i] + size * mesh.normals[first + i];
            out[i] = clipFromObject * glm::vec4(p, 1);
            out[i].z += offset;
        }
    };

    std::vector<DrawCall> draws(bool occluded, bool spheres) const {
        const uint32_t n = static_cast<uint32_t>(mesh.indices.size() / 3);
        DrawCall hull{{},        glm::mat4(1.0f),
                      {},        mesh.indices,
                      hullCull,  false,
                      0,         {},
                      &hullClip, mesh.positions.size(),
                      occluded,  {}};
        if (spheres) hull.clusterSpheres = {clusters, clipFromObject, size, offset};
        DrawCall object{mesh.positions, clipFromObject, {}, mesh.indices, Cull::Back, false, n,
                        clusters,       nullptr,        0,  false,        {}};
        return {hull, object};
    }
};

struct Drawn {
    std::vector<float> depth;
    std::vector<uint32_t> ids;
    RasterStats stats;
};

Drawn drawBoth(Rasterizer& raster, std::span<const DrawCall> draws, int W, int H, bool bands) {
    Drawn d;
    if (!bands) {
        DepthTarget t;
        t.reset(W, H, true);
        d.stats = raster.draw(draws, t);
        d.depth.assign(t.depth.begin(), t.depth.end());
        d.ids.assign(t.id.begin(), t.id.end());
        return d;
    }
    // A frame before it, whose first stage was nearer everywhere: depth the rasterizer
    // keeps between frames, which a draw occludedByOthers must not read where it lands.
    {
        const std::vector<glm::vec4> nearQuad = {
            {-1, -1, -0.8f, 1}, {1, -1, -0.8f, 1}, {1, 1, -0.8f, 1}, {-1, 1, -0.8f, 1}};
        const std::vector<glm::vec4> farQuad = {
            {-1, -1, 0.5f, 1}, {1, -1, 0.5f, 1}, {1, 1, 0.5f, 1}, {-1, 1, 0.5f, 1}};
        const std::vector<uint32_t> quad = {0, 1, 2, 0, 2, 3};
        DrawCall first{{}, glm::mat4(1), nearQuad, quad, Cull::None, false, 1};
        DrawCall over{{}, glm::mat4(1), farQuad, quad, Cull::None, false, 10};
        over.occludedByOthers = true;
        const DrawCall before[2] = {over, first};
        const Rasterizer::BandSink none = [](const BandView&, unsigned) {};
        raster.drawBands(before, W, H, none, &none);
    }
    // Each band as the first stage leaves it, then the pixels the hull wins over it.
    d.depth.assign(static_cast<size_t>(W) * H, -1.0f);
    d.ids.assign(static_cast<size_t>(W) * H, ~0u);
    size_t overBands = 0;
    const Rasterizer::BandSink over = [&](const BandView& v, unsigned) {
        ++overBands;
        for (size_t i = 0; i < static_cast<size_t>(v.rows) * W; ++i) {
            if (v.ids[i] == BandView::kUnchanged) continue;
            EXPECT_NE(v.ids[i], 0u);
            d.ids[size_t(v.y0) * W + i] = v.ids[i];
            d.depth[size_t(v.y0) * W + i] = v.depth[i];
        }
    };
    d.stats = raster.drawBands(
        draws, W, H,
        [&](const BandView& v, unsigned) {
            std::copy_n(v.depth, static_cast<size_t>(v.rows) * W, &d.depth[size_t(v.y0) * W]);
            std::copy_n(v.ids, static_cast<size_t>(v.rows) * W, &d.ids[size_t(v.y0) * W]);
        },
        &over);
    const bool staged = std::any_of(draws.begin(), draws.end(),
                                    [](const DrawCall& c) { return c.occludedByOthers; });
    if (!staged) EXPECT_EQ(overBands, 0u);
    return d;
}

void expectSame(const Drawn& a, const Drawn& b) {
    EXPECT_TRUE(a.ids == b.ids);
    ASSERT_EQ(a.depth.size(), b.depth.size());
    EXPECT_EQ(std::memcmp(a.depth.data(), b.depth.data(), a.depth.size() * sizeof(float)), 0);
}

}  // namespace

// occludedByOthers draws the hull after the object, against its tiles, and drops most of the
// hull unread: the result must be that of submission order, bit for bit, through both entry
// points, with and without whole runs dropped.
TEST(Raster, OccludedDrawsGiveWhatSubmissionOrderGives) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    HullScene s;
    const int W = 320, H = 240;
    for (bool bands : {false, true}) {
        const Drawn inOrder = drawBoth(raster, s.draws(false, false), W, H, bands);
        EXPECT_EQ(inOrder.stats.trianglesOccluded, 0u);
        size_t hullPixels = 0;
        for (uint32_t id : inOrder.ids) hullPixels += id != 0 && id <= s.mesh.indices.size() / 3;
        EXPECT_GT(hullPixels, 500u) << "the outline shows";
        for (bool spheres : {false, true}) {
            SCOPED_TRACE(std::string(bands ? "drawBands" : "draw") +
                         (spheres ? ", runs dropped whole" : ", triangle by triangle"));
            const Drawn occluded = drawBoth(raster, s.draws(true, spheres), W, H, bands);
            expectSame(inOrder, occluded);
            // Most of the hull's back half lies behind the sphere.
            EXPECT_GT(occluded.stats.trianglesOccluded, s.mesh.indices.size() / 3 / 4);
            EXPECT_LT(occluded.stats.trianglesSetUp, inOrder.stats.trianglesSetUp);
        }
    }
}

// Where the hull's depth ties the object's (a hull of size 0 drawn over the same faces), the
// hull, submitted first, must keep every pixel, as the LESS test in submission order gives.
TEST(Raster, OccludedDrawsWinTiesAsIfSubmittedFirst) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    HullScene s;
    s.size = 0;
    s.offset = 0;
    s.hullCull = Cull::Back;
    const uint32_t n = static_cast<uint32_t>(s.mesh.indices.size() / 3);
    for (bool bands : {false, true}) {
        const Drawn inOrder = drawBoth(raster, s.draws(false, false), 200, 150, bands);
        const Drawn occluded = drawBoth(raster, s.draws(true, true), 200, 150, bands);
        expectSame(inOrder, occluded);
        size_t objectPixels = 0, hullPixels = 0;
        for (uint32_t id : occluded.ids) {
            objectPixels += id > n;
            hullPixels += id != 0 && id <= n;
        }
        EXPECT_EQ(objectPixels, 0u) << "every tie goes to the hull";
        EXPECT_GT(hullPixels, 5000u);
    }
}

// A run along a thin strip (as a UV sphere's runs lie along its rings) is dropped whole behind
// a wall nearer than the strip but not nearer than the strip's bounding sphere: the run's box
// bounds it, not the sphere alone. In front of the wall it is drawn.
TEST(Raster, ThinRunsBehindAWallAreDroppedWhole) {
    ThreadPool pool(2);
    Rasterizer raster(pool);
    const glm::mat4 clipFromWorld = glm::perspective(0.9f, 4.0f / 3, 0.5f, 20.0f);
    MeshData wall;
    wall.positions = {{-9, -9, -2}, {9, -9, -2}, {9, 9, -2}, {-9, 9, -2}};
    wall.indices = {0, 1, 2, 0, 2, 3};
    for (const float stripZ : {-2.6f, -1.6f}) {
        SCOPED_TRACE(stripZ < -2 ? "behind the wall" : "in front of it");
        MeshData strip;  // 64 triangles, 2 long and 0.02 high, facing the camera
        for (int i = 0; i <= 32; ++i) {
            const float x = -1 + i / 16.0f;
            strip.positions.insert(strip.positions.end(), {{x, 0, stripZ}, {x, 0.02f, stripZ}});
        }
        for (uint32_t i = 0; i < 32; ++i)
            strip.indices.insert(strip.indices.end(),
                                 {2 * i, 2 * i + 2, 2 * i + 3, 2 * i, 2 * i + 3, 2 * i + 1});
        const auto clusters = buildTriangleClusters(strip.positions, strip.indices);
        ASSERT_EQ(clusters.size(), 1u);
        ASSERT_GT(clusters[0].radius, 0.9f) << "the sphere reaches past the wall";
        const ClipPositionsFn of = [&](size_t first, size_t count, glm::vec4* out) {
            for (size_t k = 0; k < count; ++k)
                out[k] = clipFromWorld * glm::vec4(strip.positions[first + k], 1);
        };
        const DrawCall stripDraw{{},         glm::mat4(1.0f),
                                 {},         strip.indices,
                                 Cull::Back, false,
                                 0,          {},
                                 &of,        strip.positions.size(),
                                 true,       {clusters, clipFromWorld, 0.0f, 0.0f}};
        const DrawCall wallDraw{wall.positions, clipFromWorld, {}, wall.indices,
                                Cull::Back,     false,         64};
        const std::vector<DrawCall> draws{stripDraw, wallDraw};
        DepthTarget t;
        t.reset(320, 240, true);
        const RasterStats stats = raster.draw(draws, t);
        size_t stripPixels = 0;
        for (uint32_t id : t.id) stripPixels += id != 0 && id <= 64;
        if (stripZ < -2) {
            EXPECT_EQ(stats.trianglesOccludedWhole, 64u);
            EXPECT_EQ(stripPixels, 0u);
        } else {
            EXPECT_EQ(stats.trianglesOccluded, 0u);
            EXPECT_GT(stripPixels, 500u);
        }
    }
}

// hidesRun()'s corner bounds, eight corners at once (AVX-512 builds), give what one corner at a
// time gives: the same verdict and the same bits, for boxes in front of the eye, across it,
// behind it, at the least w it accepts, and with non-finite corners or offsets.
TEST(Raster, CornerBoundsAtOnceAreThoseOfOneByOne) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    const glm::dmat4 clipFromWorld(glm::perspective(0.9f, 16.0f / 9, 0.1f, 50.0f));
    int accepted = 0, refused = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        const double scale = trial % 3 == 0 ? 0.01 : trial % 3 == 1 ? 1.0 : 20.0;
        const glm::dvec3 lo(u(rng) * 4, u(rng) * 4, -1 - 4 * (u(rng) + 0.9));
        const glm::dvec3 size(std::abs(u(rng)) * scale, std::abs(u(rng)) * scale,
                              std::abs(u(rng)) * scale);
        glm::dvec4 base = clipFromWorld * glm::dvec4(lo, 1);
        glm::dvec4 edge[3] = {clipFromWorld[0] * size.x, clipFromWorld[1] * size.y,
                              clipFromWorld[2] * size.z};
        if (trial % 4 == 3) {
            // At the eye plane: the corners' w on either side of the least w accepted.
            base = {u(rng), u(rng), u(rng) * 1e3, 0};
            base.w = 1e-9 * (std::abs(base.x) + std::abs(base.y) + std::abs(base.z) * (1 + u(rng)));
            for (glm::dvec4& e : edge) e = {u(rng) * 1e-3, u(rng) * 1e-3, u(rng) * 1e-3, 0};
        }
        if (trial % 37 == 0) edge[trial % 3][(trial / 37) % 4] = trial % 2 ? INFINITY : NAN;
        const double offset = trial % 211 == 0 ? NAN : trial % 5 == 0 ? -0.01 : 0.0;
        double lo1[2] = {7, 7}, hi1[2] = {7, 7}, near1 = 7, lo8[2] = {7, 7}, hi8[2] = {7, 7},
               near8 = 7;
        const bool one =
            binning::cornerBoundsOneByOne(base, edge, offset, 1920, 1080, lo1, hi1, near1);
        const bool eight = binning::cornerBounds(base, edge, offset, 1920, 1080, lo8, hi8, near8);
        ASSERT_EQ(one, eight) << trial;
        (one ? accepted : refused) += 1;
        if (!one) continue;
        for (int k = 0; k < 2; ++k) {
            ASSERT_EQ(std::memcmp(&lo1[k], &lo8[k], sizeof(double)), 0) << trial;
            ASSERT_EQ(std::memcmp(&hi1[k], &hi8[k], sizeof(double)), 0) << trial;
        }
        ASSERT_EQ(std::memcmp(&near1, &near8, sizeof(double)), 0) << trial;
    }
    EXPECT_GT(accepted, 5000);
    EXPECT_GT(refused, 1000);
}
