// The generated primitives, above all the seamed benchmark sphere (issue 18): it must look like
// what exporters write (split seam, one pole vertex per pole triangle, TEXCOORD_0), since the
// welded sphere hides the cost a real asset pays.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/gtc/constants.hpp>
#include <nlohmann/json.hpp>
#include <set>

#include "test_paths.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/topology.h"

using namespace toonkit;

namespace {

constexpr int kSegments = 24, kRings = 12;

bool sameBits(glm::vec3 a, glm::vec3 b) { return std::memcmp(&a, &b, sizeof a) == 0; }

nlohmann::json glbJson(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    uint32_t header[5];
    in.read(reinterpret_cast<char*>(header), sizeof header);
    std::string text(header[3], '\0');
    in.read(text.data(), text.size());
    return nlohmann::json::parse(text);
}

}  // namespace

TEST(Primitives, SeamedSphereHasTheWeldedSpheresTrianglesAndOneUvPerVertex) {
    MeshData welded = makeUvSphere(1, kSegments, kRings),
             seamed = makeUvSphereSeamed(1, kSegments, kRings);
    EXPECT_EQ(seamed.indices.size(), welded.indices.size());
    ASSERT_EQ(seamed.texcoords.size(), 1u);
    EXPECT_EQ(seamed.texcoords[0].size(), seamed.positions.size());
    EXPECT_EQ(seamed.normals.size(), seamed.positions.size());
    // Poles: one copy per pole triangle; rings: segments + 1 columns.
    EXPECT_EQ(seamed.positions.size(), size_t(2 * kSegments + (kRings - 1) * (kSegments + 1)));
    for (size_t i = 0; i < seamed.positions.size(); ++i) {
        EXPECT_NEAR(glm::length(seamed.positions[i]), 1, 1e-6f) << i;
        EXPECT_NEAR(glm::distance(seamed.normals[i], seamed.positions[i]), 0, 1e-6f) << i;
    }
}

TEST(Primitives, SeamedSphereFacesOutwardWithUvsThatFollowTheSurface) {
    MeshData m = makeUvSphereSeamed(1, kSegments, kRings);
    const auto& uv = m.texcoords[0];
    for (size_t t = 0; t < m.indices.size(); t += 3) {
        uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
        glm::vec3 face = glm::cross(m.positions[b] - m.positions[a], m.positions[c] - m.positions[a]);
        glm::vec3 centroid = (m.positions[a] + m.positions[b] + m.positions[c]) / 3.0f;
        EXPECT_GT(glm::dot(face, centroid), 0) << "triangle " << t / 3;
        // No triangle wraps around the seam: its uvs span at most one segment, one ring.
        for (uint32_t i : {a, b, c})
            for (uint32_t j : {a, b, c}) {
                EXPECT_LE(std::abs(uv[i].x - uv[j].x), 1.0f / kSegments + 1e-6f) << t / 3;
                EXPECT_LE(std::abs(uv[i].y - uv[j].y), 1.0f / kRings + 1e-6f) << t / 3;
            }
        // glTF's V runs downward: v = 0 at the +Y pole.
        for (uint32_t i : {a, b, c})
            EXPECT_NEAR(uv[i].y, std::acos(std::clamp(m.positions[i].y, -1.0f, 1.0f)) / glm::pi<float>(),
                        1e-5f);
    }
}

TEST(Primitives, SeamedSphereSplitsTheSeamAndThePolesLikeAnExporter) {
    MeshData m = makeUvSphereSeamed(1, kSegments, kRings);
    const auto& uv = m.texcoords[0];
    std::multiset<uint32_t> poleUses;
    int seamPairs = 0, seamBitsDiffer = 0;
    for (size_t i = 0; i < m.positions.size(); ++i) {
        if (uv[i].y == 0 || uv[i].y == 1) {
            EXPECT_EQ(std::abs(m.positions[i].y), 1.0f);
            EXPECT_NEAR(std::fmod(uv[i].x * kSegments, 1.0f), 0.5f, 1e-5f);  // middle u
            continue;
        }
        if (uv[i].x != 1) continue;
        for (size_t j = 0; j < m.positions.size(); ++j)
            if (uv[j].x == 0 && uv[j].y == uv[i].y) {
                ++seamPairs;
                EXPECT_NEAR(glm::distance(m.positions[i], m.positions[j]), 0, 1e-6f);
                seamBitsDiffer += !sameBits(m.positions[i], m.positions[j]);
            }
    }
    EXPECT_EQ(seamPairs, kRings - 1);
    EXPECT_GT(seamBitsDiffer, 0) << "the seam column should be computed, not copied";
    for (uint32_t i : m.indices)
        if (uv[i].y == 0 || uv[i].y == 1) poleUses.insert(i);
    EXPECT_EQ(poleUses.size(), size_t(2 * kSegments));
    for (uint32_t i : poleUses) EXPECT_EQ(poleUses.count(i), 1u) << "pole vertex " << i;
    // By positions the split seam leaves the surface open; the welded sphere is closed.
    EXPECT_FALSE(isClosedSurface(m.positions, m.indices));
    MeshData welded = makeUvSphere(1, kSegments, kRings);
    EXPECT_TRUE(isClosedSurface(welded.positions, welded.indices));
}

TEST(Primitives, WriterStoresTexcoordSetsAsVec2Accessors) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphereSeamed(1, kSegments, kRings), makePlane(2)};
    d.nodes = {{"Ball", 0, "Ball"}, {"Ground", 1, "Ground"}};
    writeGltf(dir / "s.glb", d, GltfContainer::Glb);
    nlohmann::json j = glbJson(dir / "s.glb");
    const auto& ball = j["meshes"][0]["primitives"][0]["attributes"];
    ASSERT_TRUE(ball.contains("TEXCOORD_0"));
    const auto& acc = j["accessors"][ball["TEXCOORD_0"].get<int>()];
    EXPECT_EQ(acc["type"], "VEC2");
    EXPECT_EQ(acc["componentType"], 5126);
    EXPECT_EQ(acc["count"], d.meshes[0].positions.size());
    EXPECT_FALSE(j["meshes"][1]["primitives"][0]["attributes"].contains("TEXCOORD_0"));
}
