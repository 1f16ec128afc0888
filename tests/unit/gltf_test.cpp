#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <nlohmann/json.hpp>

#include "test_paths.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/threadpool.h"

using namespace toonkit;

namespace {

GltfDoc oneBox() {
    GltfDoc d;
    d.meshes = {makeBox({0.5f, 0.5f, 0.5f})};
    d.nodes = {{"Box", 0, "Toon", {0.2f, 0.4f, 0.6f, 1}, {1, 2, 3}}};
    d.camera = GltfDoc::CameraNode{{0, 0, 5}, {0, 0, 0}, 0.8f, 0.2f, 30.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(1, 2, 3)), {1, 0.5f, 0.25f}, 2.0f};
    return d;
}

Scene load(const std::string& path, Diagnostics& diag, SceneLoadOptions o = {}) {
    return loadGltfScene(path, o, diag);
}

std::string loadError(const std::string& path) {
    Diagnostics diag;
    try {
        load(path, diag);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

void writeText(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

}  // namespace

TEST(Gltf, EmbeddedExternalAndBinaryLoadTheSame) {
    TempDir dir;
    GltfDoc d = oneBox();
    writeGltf(dir / "e.gltf", d, GltfContainer::Embedded);
    writeGltf(dir / "x.gltf", d, GltfContainer::ExternalBin);
    writeGltf(dir / "b.glb", d, GltfContainer::Glb);
    Diagnostics diag;
    Scene e = load(dir / "e.gltf", diag), x = load(dir / "x.gltf", diag),
          b = load(dir / "b.glb", diag);
    for (const Scene* s : {&e, &x, &b}) {
        ASSERT_EQ(s->meshes.size(), 1u);
        EXPECT_EQ(s->meshes[0].objectPositions, e.meshes[0].objectPositions);
        EXPECT_EQ(s->meshes[0].indices.size(), 36u);
        EXPECT_EQ(s->materialSlots[0].name, "Toon");
        EXPECT_EQ(s->materialSlots[0].baseColor, glm::vec4(0.2f, 0.4f, 0.6f, 1));
    }
}

TEST(Gltf, NodeTranslationIsApplied) {
    TempDir dir;
    writeGltf(dir / "s.gltf", oneBox(), GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    Bounds b = s.worldBounds();
    EXPECT_NEAR(b.center().x, 1, 1e-6f);
    EXPECT_NEAR(b.center().y, 2, 1e-6f);
    EXPECT_NEAR(b.center().z, 3, 1e-6f);
}

TEST(Gltf, NodeHierarchyComposesTransforms) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.nodes[0].translation = {0, 0, 0};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    // Wrap the box node in a parent that scales by 2 and moves by (10, 0, 0).
    std::string text = readTextFile(dir / "s.gltf");
    auto j = nlohmann::json::parse(text);
    j["nodes"].push_back(
        {{"name", "Parent"}, {"children", {0}}, {"translation", {10, 0, 0}}, {"scale", {2, 2, 2}}});
    j["scenes"][0]["nodes"][0] = j["nodes"].size() - 1;
    writeText(dir / "h.gltf", j.dump());
    Diagnostics diag;
    Scene s = load(dir / "h.gltf", diag);
    Bounds b = s.worldBounds();
    EXPECT_NEAR(b.lo.x, 9, 1e-5f);
    EXPECT_NEAR(b.hi.x, 11, 1e-5f);
}

TEST(Gltf, CameraAndLightAreRead) {
    TempDir dir;
    writeGltf(dir / "s.gltf", oneBox(), GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    EXPECT_TRUE(s.camera.fromFile);
    EXPECT_FLOAT_EQ(s.camera.yfov, 0.8f);
    EXPECT_FLOAT_EQ(s.camera.znear, 0.2f);
    EXPECT_FLOAT_EQ(s.camera.zfar, 30.0f);
    EXPECT_NEAR(glm::distance(s.camera.position(), glm::vec3(0, 0, 5)), 0, 1e-5f);
    glm::vec3 want = glm::normalize(glm::vec3(1, 2, 3));
    EXPECT_NEAR(glm::distance(s.light.towardsLight, want), 0, 1e-5f);
    EXPECT_NEAR(glm::distance(s.light.radiance(), glm::vec3(2, 1, 0.5f)), 0, 1e-5f);
}

TEST(Gltf, BlenderExportedIntensityIsDividedBy683) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.generator = "Khronos glTF Blender I/O v3.4.50";
    d.light->intensity = 683.0f * 3;
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    EXPECT_NEAR(s.light.intensity, 3.0f, 1e-5f);
    EXPECT_NE(s.light.rule.find("683"), std::string::npos);
    SceneLoadOptions o;
    o.lightIntensity = 0.5f;
    EXPECT_FLOAT_EQ(load(dir / "s.gltf", diag, o).light.intensity, 0.5f);
}

TEST(Gltf, NoLightGivesUnityDefaultAndNoCameraFramesTheScene) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.light.reset();
    d.camera.reset();
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    EXPECT_FALSE(s.camera.fromFile);
    EXPECT_EQ(s.light.color, glm::vec3(1.0f, 0.957f, 0.839f));
    // Unity's (50, -30, 0): the light comes from above (y > 0), at 50° elevation.
    EXPECT_NEAR(s.light.towardsLight.y, std::sin(glm::radians(50.0f)), 1e-5f);
    Camera c = defaultCameraFraming(s.worldBounds(), 1.0f);
    glm::vec3 toCenter = glm::normalize(s.worldBounds().center() - c.position());
    glm::vec3 forward = -glm::vec3(c.worldFromCamera[2]);
    EXPECT_GT(glm::dot(toCenter, forward), 0.999f);
}

TEST(Gltf, MissingNormalsAreComputed) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.meshes = {makePlane(1)};
    d.withNormals = false;
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    for (const auto& n : s.meshes[0].objectNormals)
        EXPECT_NEAR(glm::distance(n, glm::vec3(0, 1, 0)), 0, 1e-6f);
    EXPECT_TRUE(diag.contains("no NORMAL"));
}

TEST(Gltf, NonIndexedMeshesLoad) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.indexed = false;
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    EXPECT_EQ(s.meshes[0].indices.size(), 36u);
    EXPECT_EQ(s.meshes[0].objectPositions.size(), 36u);
}

TEST(Gltf, ZeroLengthNormalsAreRepairedWithAWarning) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.meshes = {makePlane(1)};
    d.meshes[0].normals[2] = glm::vec3(0);
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    EXPECT_NEAR(glm::distance(s.meshes[0].objectNormals[2], glm::vec3(0, 1, 0)), 0, 1e-6f);
    EXPECT_TRUE(diag.contains("zero-length"));
}

// The loader's per-vertex work in blocks on a pool gives what one thread gives: a mesh of two
// blocks' worth of vertices with normals of length 3 (normalized) and, in the second block,
// one zero-length normal (repaired, with the warning).
TEST(Gltf, LoadingOnAPoolGivesTheSameMesh) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.meshes = {makeUvSphere(1.0f, 300, 250)};
    ASSERT_GT(d.meshes[0].positions.size(), 70001u);
    for (auto& n : d.meshes[0].normals) n *= 3.0f;
    d.meshes[0].normals[70000] = glm::vec3(0);
    writeGltf(dir / "s.glb", d, GltfContainer::Glb);
    ThreadPool pool(2);
    Diagnostics alone, onPool;
    const Scene a = load(dir / "s.glb", alone);
    SceneLoadOptions o;
    o.pool = &pool;
    const Scene b = load(dir / "s.glb", onPool, o);
    ASSERT_EQ(a.meshes.size(), 1u);
    ASSERT_EQ(b.meshes.size(), 1u);
    const MeshInstance &ma = a.meshes[0], &mb = b.meshes[0];
    ASSERT_EQ(ma.objectNormals.size(), mb.objectNormals.size());
    EXPECT_EQ(std::memcmp(ma.objectNormals.data(), mb.objectNormals.data(),
                          ma.objectNormals.size() * sizeof(glm::vec3)),
              0);
    EXPECT_EQ(std::memcmp(ma.objectPositions.data(), mb.objectPositions.data(),
                          ma.objectPositions.size() * sizeof(glm::vec3)),
              0);
    EXPECT_EQ(ma.indices, mb.indices);
    EXPECT_NEAR(glm::length(mb.objectNormals[5]), 1.0f, 1e-6f);
    EXPECT_NEAR(glm::length(mb.objectNormals[70000]), 1.0f, 1e-6f);
    EXPECT_TRUE(alone.contains("1 zero-length normal"));
    EXPECT_TRUE(onPool.contains("1 zero-length normal"));
    // Without a zero normal, every one is normalized on the pool.
    d.meshes[0].normals[70000] = glm::vec3(0, 3, 0);
    writeGltf(dir / "t.glb", d, GltfContainer::Glb);
    Diagnostics quiet;
    const Scene c = load(dir / "t.glb", quiet, o);
    EXPECT_FALSE(quiet.contains("zero-length"));
    EXPECT_EQ(c.meshes[0].objectNormals[70000], glm::vec3(0, 1, 0));
    EXPECT_EQ(c.meshes[0].objectNormals[5], ma.objectNormals[5]);
}

TEST(GltfErrors, NonFinitePositionIsRefusedNamingTheElement) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.meshes[0].positions[7].y = std::numeric_limits<float>::infinity();
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    const std::string e = loadError(dir / "s.gltf");
    EXPECT_NE(e.find("s.gltf"), std::string::npos) << e;
    EXPECT_NE(e.find("POSITION (accessor"), std::string::npos) << e;
    EXPECT_NE(e.find("element 7 is not finite"), std::string::npos) << e;
}

TEST(GltfErrors, MissingEmptyTruncatedAndGarbageFilesNameTheFile) {
    TempDir dir;
    EXPECT_NE(loadError(dir / "none.gltf").find("none.gltf: no such file"), std::string::npos);
    writeText(dir / "empty.gltf", "");
    EXPECT_NE(loadError(dir / "empty.gltf").find("empty.gltf: empty file"), std::string::npos);
    writeGltf(dir / "ok.glb", oneBox(), GltfContainer::Glb);
    std::string bytes = readTextFile(dir / "ok.glb");
    writeText(dir / "cut.glb", bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(loadError(dir / "cut.glb").find("cut.glb"), std::string::npos);
    writeText(dir / "junk.gltf", "\x01\x02not json at all");
    EXPECT_NE(loadError(dir / "junk.gltf").find("junk.gltf"), std::string::npos);
}

TEST(GltfErrors, AccessorPastBufferAndBadIndicesAreRefused) {
    TempDir dir;
    writeGltf(dir / "s.gltf", oneBox(), GltfContainer::Embedded);
    auto j = nlohmann::json::parse(readTextFile(dir / "s.gltf"));
    auto past = j;
    past["accessors"][0]["count"] = 100000;
    writeText(dir / "past.gltf", past.dump());
    std::string e = loadError(dir / "past.gltf");
    EXPECT_NE(e.find("past.gltf"), std::string::npos) << e;
    auto unknown = j;
    unknown["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99;
    writeText(dir / "unknown.gltf", unknown.dump());
    e = loadError(dir / "unknown.gltf");
    EXPECT_NE(e.find("unknown.gltf"), std::string::npos) << e;
}

TEST(GltfErrors, IndexOutOfRangeIsRefused) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.meshes[0].indices[5] = 1000;
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    std::string e = loadError(dir / "s.gltf");
    EXPECT_NE(e.find("index 5 is 1000"), std::string::npos) << e;
}

TEST(GltfErrors, MissingExternalBufferIsRefused) {
    TempDir dir;
    writeGltf(dir / "x.gltf", oneBox(), GltfContainer::ExternalBin);
    std::filesystem::remove(dir / "x.bin");
    std::string e = loadError(dir / "x.gltf");
    EXPECT_NE(e.find("x.gltf"), std::string::npos) << e;
}

TEST(Materials, BindingByNameAndToAll) {
    TempDir dir;
    GltfDoc d = oneBox();
    d.nodes.push_back({"Other", 0, "Second", {1, 0, 0, 1}});
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = load(dir / "s.gltf", diag);
    auto unbound = bindMaterials(s, {}, diag);
    ASSERT_EQ(unbound.size(), 2u);
    EXPECT_EQ(unbound[1].color, glm::vec4(1, 0, 0, 1));  // from baseColorFactor
    std::string flat = testData("materials/flat.json"), nested = testData("materials/nested.json");
    auto both = bindMaterials(s, parseMaterialBindings({"Second=" + nested, flat}), diag);
    EXPECT_EQ(both[0].name, "FlatToon");
    EXPECT_EQ(both[1].name, "NestedToon");
    EXPECT_THROW(bindMaterials(s, parseMaterialBindings({"Nope=" + flat}), diag), Error);
}
