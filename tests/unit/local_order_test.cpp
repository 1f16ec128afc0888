// A mesh whose triangle order is scattered (Blender's glTF exporter writes even its own UV
// sphere so: each run of 64 triangles spread from pole to pole) is put in a local order at load
// (runsAreScattered(), localOrder(), deriveTopology()): the same triangles, each with its
// corners in their order, the same vertices renumbered, and the same image.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <glm/gtc/matrix_transform.hpp>
#include <map>

#include "gltf_doc.h"
#include "test_paths.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/threadpool.h"

using namespace toonkit;
using toonkit::testing::Doc;

namespace {

// `m` with its triangles in a random order (each keeps its corners).
MeshData shuffled(MeshData m, unsigned seed) {
    m.indices = shuffledTriangles(m.indices, seed);
    return m;
}

// The median of the runs' bounding radii (a Morton order's runs that straddle one of its
// jumps are wide; most are not).
float medianRunRadius(std::span<const glm::vec3> positions, std::span<const uint32_t> indices) {
    std::vector<float> radii;
    for (const TriangleCluster& c : buildTriangleClusters(positions, indices))
        radii.push_back(c.radius);
    std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
    return radii[radii.size() / 2];
}

MeshInstance instance(const MeshData& d, const char* name, int slot, const glm::mat4& world) {
    MeshInstance m;
    m.name = name;
    m.materialSlot = slot;
    m.objectPositions = d.positions;
    m.objectNormals = d.normals;
    m.texcoords = d.texcoords;
    m.indices = d.indices;
    m.worldFromObject = world;
    return m;
}

// What deriveTopology() derives, but the order: the mesh drawn in the order it has.
void deriveKeepingTheOrder(MeshInstance& m) {
    m.closed = isClosedSurface(m.objectPositions, m.indices);
    m.shadowIndices =
        m.closed ? std::vector<uint32_t>{} : shadowIndices(m.objectPositions, m.indices);
    m.clusters = buildTriangleClusters(m.objectPositions, m.indices);
    m.runVertices = runVertexStretches(m.indices);
    m.shadowRunVertices = runVertexStretches(m.shadowIndices);
}

// The headline's ball material: outline, specular and rim on.
Material outlinedBall() {
    Material ball;
    ball.shadowThreshold = 0.1f;
    ball.enableSpecular = true;
    ball.enableRim = true;
    ball.enableOutline = true;
    ball.outlineSize = 0.03f;
    return ball;
}

// Scenes `local` (its mesh `ball` in a local order) and `asItWas` (the same mesh in another
// order) draw the same bytes, and only the local order culls runs of `ball` whole: more than a
// third of its triangles, against under a twentieth. Returns the local frame's stats.
RenderStats expectSameImageOnlyLocalOrderCulls(const Scene& local, const Scene& asItWas,
                                               size_t ball, const std::vector<Material>& materials,
                                               int width, int height, ThreadPool& pool) {
    RenderOptions o;
    o.width = width;
    o.height = height;
    o.shadowMapSize = 1024;
    Renderer r(pool);
    RenderStats localStats, otherStats;
    const Image8 image = r.render8(local, materials, o, &localStats);
    const Image8 other = r.render8(asItWas, materials, o, &otherStats);
    EXPECT_EQ(image.rgba, other.rgba);
    const uint64_t triangles = local.meshes[ball].triangleCount();
    EXPECT_GT(localStats.mainPass.trianglesClusterCulled, triangles / 3);
    EXPECT_LT(otherStats.mainPass.trianglesClusterCulled, triangles / 20);
    return localStats;
}

}  // namespace

TEST(Topology, ScatteredRunsAreFound) {
    const MeshData sphere = makeUvSphereSeamed(1, 512, 256);  // rings of 512: runs along them
    EXPECT_FALSE(runsAreScattered(sphere.positions, sphere.indices));
    const MeshData scattered = shuffled(sphere, 1);
    EXPECT_TRUE(runsAreScattered(scattered.positions, scattered.indices));
    ThreadPool pool(2);
    EXPECT_TRUE(runsAreScattered(scattered.positions, scattered.indices, &pool));
    // Too small to matter; and a mesh without extent.
    const MeshData small = shuffled(makeUvSphereSeamed(1, 48, 24), 2);
    ASSERT_LT(small.indices.size() / 3 / kClusterTriangles, kScatterMinRuns);
    EXPECT_FALSE(runsAreScattered(small.positions, small.indices));
    const std::vector<glm::vec3> point(scattered.positions.size(), glm::vec3(0.5f));
    EXPECT_FALSE(runsAreScattered(point, scattered.indices));
}

TEST(Topology, LocalOrderKeepsEveryTriangleWithItsCorners) {
    MeshData m = shuffled(makeUvSphereSeamed(1, 256, 128), 3);  // the ring order, shuffled
    m.positions.push_back(glm::vec3(0.1f, 0.2f, 0.3f));         // a vertex no triangle reads
    ThreadPool pool(2);
    const LocalOrder order = localOrder(m.positions, m.indices, &pool);
    const LocalOrder alone = localOrder(m.positions, m.indices);
    EXPECT_EQ(order.indices, alone.indices);  // the same on any number of threads
    EXPECT_EQ(order.newVertexOf, alone.newVertexOf);
    ASSERT_EQ(order.indices.size(), m.indices.size());
    ASSERT_EQ(order.vertexCount, m.positions.size() - 1);
    EXPECT_EQ(order.newVertexOf.back(), LocalOrder::kUnused);
    // Every other vertex has a number of its own, and they are numbered by first use.
    std::vector<uint32_t> oldOf(order.vertexCount, LocalOrder::kUnused);
    for (uint32_t v = 0; v + 1 < m.positions.size(); ++v) {
        ASSERT_LT(order.newVertexOf[v], order.vertexCount) << v;
        ASSERT_EQ(oldOf[order.newVertexOf[v]], LocalOrder::kUnused) << v;
        oldOf[order.newVertexOf[v]] = v;
    }
    uint32_t firstUnseen = 0;
    for (uint32_t v : order.indices) {
        ASSERT_LE(v, firstUnseen);
        if (v == firstUnseen) ++firstUnseen;
    }
    // The same triangles, corners in their order (the winding, and the corner the
    // interpolation starts from).
    using Corners = std::array<uint32_t, 3>;
    std::vector<Corners> before, after;
    for (size_t i = 0; i < m.indices.size(); i += 3) {
        before.push_back({m.indices[i], m.indices[i + 1], m.indices[i + 2]});
        after.push_back(
            {oldOf[order.indices[i]], oldOf[order.indices[i + 1]], oldOf[order.indices[i + 2]]});
    }
    std::sort(before.begin(), before.end());
    std::sort(after.begin(), after.end());
    EXPECT_EQ(before, after);
    // Compact runs: no longer scattered, and no wider than those of the order the sphere was
    // made in (along its rings).
    std::vector<glm::vec3> positions(order.vertexCount);
    for (uint32_t k = 0; k < order.vertexCount; ++k) positions[k] = m.positions[oldOf[k]];
    EXPECT_FALSE(runsAreScattered(positions, order.indices));
    const MeshData made = makeUvSphereSeamed(1, 256, 128);
    EXPECT_LT(medianRunRadius(positions, order.indices),
              medianRunRadius(made.positions, made.indices));
    // Nothing to order without extent, or with an index out of range.
    EXPECT_TRUE(localOrder(std::vector<glm::vec3>(m.positions.size(), glm::vec3(1)), m.indices)
                    .indices.empty());
    std::vector<uint32_t> bad = m.indices;
    bad[7] = static_cast<uint32_t>(m.positions.size());
    EXPECT_TRUE(localOrder(m.positions, bad).indices.empty());
}

// The renderer's image of a scattered mesh is the one its local order gives, pixel for pixel (a
// sphere has no two of its triangles at the same depth), and only the local order lets runs be
// culled whole.
TEST(Renderer, ScatteredMeshDrawsTheImageOfItsLocalOrder) {
    const MeshData sphere = shuffled(makeUvSphereSeamed(1, 256, 128), 4);
    const glm::mat4 lifted = glm::translate(glm::mat4(1), glm::vec3(0, 1.1f, 0));
    Scene s;
    s.meshes = {instance(sphere, "ball", 0, lifted),
                instance(makePlane(6), "ground", 1, glm::mat4(1))};
    MeshInstance asInFile = s.meshes[0];
    ThreadPool pool(2);
    for (MeshInstance& m : s.meshes) deriveTopology(m, &pool);
    ASSERT_TRUE(s.meshes[0].reordered);
    ASSERT_FALSE(s.meshes[1].reordered);
    ASSERT_EQ(s.meshes[0].indices.size(), asInFile.indices.size());
    EXPECT_NE(s.meshes[0].indices, asInFile.indices);
    deriveKeepingTheOrder(asInFile);  // the file's order
    ASSERT_FALSE(asInFile.shadowIndices.empty());
    Scene file = s;
    file.meshes[0] = asInFile;
    for (Scene* scene : {&s, &file}) {
        scene->materialSlots = {{"ball", glm::vec4(1)}, {"ground", glm::vec4(1)}};
        scene->camera.fromFile = true;
        scene->camera.worldFromCamera = glm::inverse(
            glm::lookAt(glm::vec3(3, 2.5f, 4), glm::vec3(0, 0.8f, 0), glm::vec3(0, 1, 0)));
        scene->camera.yfov = 0.8f;
        scene->camera.znear = 0.1f;
        scene->camera.zfar = 30;
        scene->light.towardsLight = glm::normalize(glm::vec3(0.5f, 0.8f, 0.2f));
    }
    const RenderStats local = expectSameImageOnlyLocalOrderCulls(
        s, file, 0, {outlinedBall(), Material{}}, 320, 240, pool);
    EXPECT_GT(local.shadowPass.trianglesClusterCulled, sphere.indices.size() / 3 / 4);
}

// Through the loader: said in a note, and every vertex keeps its normal and uv.
TEST(Gltf, ScatteredMeshIsPutInALocalOrderKeepingEachVertexWhole) {
    const MeshData sphere = shuffled(makeUvSphereSeamed(1, 256, 128), 5);
    Doc d;
    std::vector<float> uv;
    for (const glm::vec2& t : sphere.texcoords[0]) uv.insert(uv.end(), {t.x, t.y});
    d.node({{"name", "Ball"},
            {"mesh", d.mesh({{"POSITION", d.vec3(sphere.positions)},
                             {"NORMAL", d.vec3(sphere.normals, false)},
                             {"TEXCOORD_0", d.accessor(uv, 5126, "VEC2", sphere.positions.size())}},
                            d.indices(sphere.indices))}});
    TempDir dir;
    Diagnostics diag;
    ThreadPool pool(2);
    SceneLoadOptions o;
    o.pool = &pool;
    const Scene s = loadGltfScene(d.write(dir / "scattered.gltf"), o, diag);
    ASSERT_EQ(s.meshes.size(), 1u);
    const MeshInstance& m = s.meshes[0];
    EXPECT_TRUE(m.reordered);
    EXPECT_TRUE(
        diag.contains("scattered.gltf: mesh 0 'Mesh0' primitive 0: triangles and vertices put in a "
                      "local order at load (the file's "
                      "order spreads each run of 64 triangles over the mesh)"));
    EXPECT_FALSE(runsAreScattered(m.objectPositions, m.indices));
    // The same corners, each its position and uv together, triangle by triangle; and each
    // vertex its normal (unit length once loaded).
    using Corner = std::array<float, 5>;
    using Triangle = std::array<Corner, 3>;
    auto corner = [](const glm::vec3& p, const glm::vec2& t) {
        return Corner{p.x, p.y, p.z, t.x, t.y};
    };
    auto triangles = [&](const std::vector<uint32_t>& indices, const std::vector<glm::vec3>& p,
                         const std::vector<glm::vec2>& t) {
        std::vector<Triangle> out;
        for (size_t i = 0; i < indices.size(); i += 3)
            out.push_back({corner(p[indices[i]], t[indices[i]]),
                           corner(p[indices[i + 1]], t[indices[i + 1]]),
                           corner(p[indices[i + 2]], t[indices[i + 2]])});
        std::sort(out.begin(), out.end());
        return out;
    };
    ASSERT_EQ(m.texcoords.size(), 1u);
    EXPECT_EQ(triangles(m.indices, m.objectPositions, m.texcoords[0]),
              triangles(sphere.indices, sphere.positions, sphere.texcoords[0]));
    std::map<Corner, glm::vec3> normalOf;
    for (size_t v = 0; v < sphere.positions.size(); ++v)
        normalOf[corner(sphere.positions[v], sphere.texcoords[0][v])] =
            glm::normalize(sphere.normals[v]);
    ASSERT_EQ(normalOf.size(), sphere.positions.size());  // each vertex known by both
    for (size_t v = 0; v < m.objectPositions.size(); ++v)
        EXPECT_LT(glm::length(m.objectNormals[v] -
                              normalOf.at(corner(m.objectPositions[v], m.texcoords[0][v]))),
                  1e-6f)
            << v;
}

// Blender's own UV sphere, written by its own glTF exporter (tests/data/exporters/README.md):
// its runs spread from pole to pole. Loaded, they are compact, so runs are culled whole, and
// the image is the one any order of its triangles gives.
TEST(Gltf, BlenderWrittenSphereIsPutInALocalOrder) {
    Diagnostics diag;
    ThreadPool pool(2);
    SceneLoadOptions o;
    o.pool = &pool;
    Scene s = loadGltfScene(testData("exporters/blender_uv_sphere_128x64.glb"), o, diag);
    ASSERT_EQ(s.meshes.size(), 2u);
    const MeshInstance& sphere = s.meshes[0];
    ASSERT_EQ(sphere.name, "Sphere");
    EXPECT_TRUE(sphere.reordered);
    EXPECT_FALSE(s.meshes[1].reordered);  // the ground's two triangles
    EXPECT_TRUE(
        diag.contains("mesh 0 'Sphere' primitive 0: triangles and vertices put in a "
                      "local order at load"));
    EXPECT_TRUE(sphere.closed || !sphere.shadowIndices.empty());
    EXPECT_FALSE(diag.contains("'Sphere' (material 'Ball')"));  // not named open for doubleSided

    // The same triangles shuffled, with what deriveTopology() derives but the order.
    Scene shuffledScene = s;
    MeshInstance& m = shuffledScene.meshes[0];
    MeshData d{m.objectPositions, m.objectNormals, m.indices, m.texcoords};
    m.indices = shuffled(d, 6).indices;
    deriveKeepingTheOrder(m);
    std::vector<Material> materials = bindMaterials(s, {}, diag);
    materials[sphere.materialSlot] = outlinedBall();
    expectSameImageOnlyLocalOrderCulls(s, shuffledScene, 0, materials, 480, 270, pool);
}

// A mesh put in a local order numbers each run's new vertices together, after those of the
// runs before it, which it shares vertices with too: a run reads several stretches far apart,
// and the rasterizer projects only the blocks of vertices that runs it cannot cull read
// (DrawCall::runVertices). The stretches must not hold many more blocks than the runs read.
TEST(Topology, RunVertexStretchesOfALocalOrderHoldLittleMoreThanTheyRead) {
    const MeshData m = shuffled(makeUvSphereSeamed(1, 512, 256), 5);
    ThreadPool pool(2);
    const LocalOrder order = localOrder(m.positions, m.indices, &pool);
    const auto runs = runVertexStretches(order.indices, &pool);
    constexpr uint32_t kBlock = 64;  // Rasterizer::kNeedBlock
    size_t read = 0, held = 0;
    for (size_t k = 0; k < runs.size(); ++k) {
        std::vector<uint32_t> blocks;
        for (size_t i = k * kClusterTriangles * 3;
             i < std::min(order.indices.size(), (k + 1) * kClusterTriangles * 3); ++i)
            blocks.push_back(order.indices[i] / kBlock);
        std::sort(blocks.begin(), blocks.end());
        read += static_cast<size_t>(std::unique(blocks.begin(), blocks.end()) - blocks.begin());
        std::vector<uint32_t> covered;
        for (int s = 0; s < runs[k].count; ++s)
            for (uint32_t b = runs[k].first[s] / kBlock; b <= runs[k].last[s] / kBlock; ++b)
                covered.push_back(b);
        std::sort(covered.begin(), covered.end());
        held += static_cast<size_t>(std::unique(covered.begin(), covered.end()) - covered.begin());
    }
    // 1.06 here; two stretches, either side of each run's middle, held 1.85 times as many.
    EXPECT_LE(4 * held, 5 * read) << held << " blocks held for " << read << " read";
}
