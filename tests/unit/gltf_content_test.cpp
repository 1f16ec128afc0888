// Issue 15: real glTF content. Each test writes a small file with a packed, posed or
// compressed feature and holds what toonkit makes of it against an equivalent plain file (or
// values) computed here independently: skins, morph targets, animation, quantized and sparse
// accessors, Draco and meshopt compression, flat normals, orthographic cameras,
// far-from-origin and tiny scenes.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "blender_script_data.h"
#include "gltf_doc.h"
#include "test_paths.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/export/pov_exporter.h"
#include "toonkit/image/compare.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"
#include "toonkit/scene/scene_checks.h"
#include "toonkit/util/threadpool.h"
#include "toonkit/validate/validate.h"

#if defined(TOONKIT_HAVE_MESHOPT)
#include <meshoptimizer.h>
#endif

using namespace toonkit;
using nlohmann::json;
using namespace toonkit::testing;

namespace {

Scene load(const std::string& path, Diagnostics& diag, SceneLoadOptions o = {}) {
    return loadGltfScene(path, o, diag);
}

std::string loadError(const std::string& path, SceneLoadOptions o = {}) {
    Diagnostics diag;
    try {
        load(path, diag, o);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

std::vector<glm::vec3> worldPositions(const MeshInstance& m) {
    std::vector<glm::vec3> out;
    for (const auto& p : m.objectPositions)
        out.push_back(glm::vec3(m.worldFromObject * glm::vec4(p, 1)));
    return out;
}

std::vector<glm::vec3> worldNormals(const MeshInstance& m) {
    std::vector<glm::vec3> out;
    glm::mat3 n = glm::transpose(glm::inverse(glm::mat3(m.worldFromObject)));
    for (const auto& v : m.objectNormals) out.push_back(glm::normalize(n * v));
    return out;
}

Image renderScene(const Scene& s, int w = 160, int h = 120) {
    ThreadPool pool(2);
    Renderer r(pool);
    std::vector<Material> mats;
    for (const auto& slot : s.materialSlots) {
        Material m = defaultMaterialWithColor(slot.name, slot.baseColor);
        mats.push_back(m);
    }
    RenderOptions o;
    o.width = w;
    o.height = h;
    return r.render(s, mats, o);
}

// The acceptance measure: pixels off by more than 10/255 after a ±1 px position tolerance.
double differingPercent(const Image& a, const Image& b) {
    CompareThresholds t;
    t.pixelThreshold = 10;
    t.shiftRadius = 1;
    return compareImages(a, b, t).differingPercent;
}

size_t coveredPixels(const Image& img) {
    size_t n = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) n += img.at(x, y)[3] > 0;
    return n;
}

void expectNear(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b, float tol) {
    ASSERT_EQ(a.size(), b.size());
    float worst = 0;
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, glm::distance(a[i], b[i]));
    EXPECT_LE(worst, tol);
}

}  // namespace

// --- accessors ---------------------------------------------------------------------------

TEST(GltfContent, QuantizedPositionsNormalsAndIndicesDequantizeAsTheSpecSays) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    // KHR_mesh_quantization: SHORT normalized positions (x 0.5 by the node), BYTE normalized
    // normals, UNSIGNED_BYTE indices; VEC3 of 2-byte components padded to a stride of 8.
    std::vector<int16_t> pos;
    for (const auto& p : box.positions)
        pos.insert(pos.end(), {int16_t(p.x * 2 * 32767), int16_t(p.y * 2 * 32767),
                               int16_t(p.z * 2 * 32767), 0});
    std::vector<int8_t> nrm;
    for (const auto& n : box.normals)
        nrm.insert(nrm.end(), {int8_t(n.x * 127), int8_t(n.y * 127), int8_t(n.z * 127), 0});
    std::vector<uint8_t> idx(box.indices.begin(), box.indices.end());
    int pa = d.accessor(pos, 5122, "VEC3", box.positions.size(), true, 8);
    d.j["accessors"][pa]["min"] = {-32767, -32767, -32767};
    d.j["accessors"][pa]["max"] = {32767, 32767, 32767};
    int na = d.accessor(nrm, 5120, "VEC3", box.normals.size(), true, 4);
    int ia = d.accessor(idx, 5121, "SCALAR", idx.size());
    d.node({{"name", "Box"},
            {"mesh", d.mesh({{"POSITION", pa}, {"NORMAL", na}}, ia)},
            {"scale", {0.5, 0.5, 0.5}}});
    d.j["extensionsUsed"] = {"KHR_mesh_quantization"};
    d.j["extensionsRequired"] = {"KHR_mesh_quantization"};
    Diagnostics diag;
    Scene s = load(d.write(dir / "q.gltf"), diag);
    ASSERT_EQ(s.meshes.size(), 1u);
    expectNear(worldPositions(s.meshes[0]), box.positions, 1e-6f);
    expectNear(worldNormals(s.meshes[0]), box.normals, 1e-6f);
    EXPECT_EQ(s.meshes[0].indices, box.indices);
}

TEST(GltfContent, UnnormalizedIntegerPositionsAreTheirValues) {
    TempDir dir;
    Doc d;
    std::vector<uint16_t> pos = {0, 0, 0, 0, 4, 0, 0, 0, 0, 4, 0, 0};
    int pa = d.accessor(pos, 5123, "VEC3", 3, false, 8);
    d.j["accessors"][pa]["min"] = {0, 0, 0};
    d.j["accessors"][pa]["max"] = {4, 4, 0};
    d.j["extensionsUsed"] = {"KHR_mesh_quantization"};
    d.j["extensionsRequired"] = {"KHR_mesh_quantization"};
    d.node(
        {{"name", "Tri"}, {"mesh", d.mesh({{"POSITION", pa}}, -1)}, {"scale", {0.25, 0.25, 0.25}}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "u.gltf"), diag);
    expectNear(worldPositions(s.meshes[0]), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, 0);
}

TEST(GltfContent, SparseAccessorsSubstituteTheirValues) {
    TempDir dir;
    MeshData plane = makePlane(1);
    Doc d;
    int pa = d.vec3(plane.positions, true);
    // Vertex 2 moved up by sparse substitution.
    std::vector<uint16_t> which = {2};
    std::vector<float> value = {plane.positions[2].x, 0.5f, plane.positions[2].z};
    int iv = d.view(which.data(), 2), vv = d.view(value.data(), 12);
    d.j["accessors"][pa]["sparse"] = {{"count", 1},
                                      {"indices", {{"bufferView", iv}, {"componentType", 5123}}},
                                      {"values", {{"bufferView", vv}}}};
    d.j["accessors"][pa]["max"][1] = 0.5;  // the bounds after substitution
    d.node({{"name", "Plane"},
            {"mesh", d.mesh({{"POSITION", pa}, {"NORMAL", d.vec3(plane.normals)}},
                            d.indices(plane.indices))}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "s.gltf"), diag);
    std::vector<glm::vec3> want = plane.positions;
    want[2].y = 0.5f;
    expectNear(worldPositions(s.meshes[0]), want, 0);
}

TEST(GltfContent, SparseAccessorWithoutBufferViewStartsFromZeros) {
    TempDir dir;
    Doc d;
    std::vector<uint8_t> which = {1, 2};
    std::vector<float> value = {0, 0, 1, 1, 0, 0};
    int iv = d.view(which.data(), 2), vv = d.view(value.data(), 24);
    d.j["accessors"].push_back({{"componentType", 5126},
                                {"count", 3},
                                {"type", "VEC3"},
                                {"min", {0, 0, 0}},
                                {"max", {1, 0, 1}},
                                {"sparse",
                                 {{"count", 2},
                                  {"indices", {{"bufferView", iv}, {"componentType", 5121}}},
                                  {"values", {{"bufferView", vv}}}}}});
    d.node({{"name", "Tri"}, {"mesh", d.mesh({{"POSITION", 0}}, -1)}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "z.gltf"), diag);
    expectNear(worldPositions(s.meshes[0]), {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}}, 0);
}

TEST(GltfContent, DisallowedComponentTypeIsRefusedNamingTheAttribute) {
    TempDir dir;
    Doc d;
    std::vector<float> w = {0, 0, 0, 1, 0, 0, 0, 0, 1};
    std::vector<uint32_t> bad = {0, 0, 0};
    int pa = d.accessor(w, 5126, "VEC3", 3);
    int na = d.accessor(bad, 5125, "SCALAR", 3);
    d.j["accessors"][na]["type"] = "VEC3";
    d.j["accessors"][na]["count"] = 1;
    d.node({{"name", "Tri"}, {"mesh", d.mesh({{"POSITION", pa}, {"NORMAL", na}}, -1)}});
    std::string e = loadError(d.write(dir / "bad.gltf"));
    EXPECT_NE(e.find("bad.gltf: mesh 0 'Mesh0' primitive 0 NORMAL (accessor 1) has component type "
                     "UNSIGNED_INT"),
              std::string::npos)
        << e;
}

TEST(GltfContent, UnimplementedRequiredExtensionIsRefusedByName) {
    TempDir dir;
    Doc d;
    d.node({{"name", "Tri"},
            {"mesh", d.mesh({{"POSITION", d.vec3({{0, 0, 0}, {0, 0, 1}, {1, 0, 0}})}}, -1)}});
    std::vector<std::string> unimplemented = {"KHR_texture_basisu"};
#if !defined(TOONKIT_HAVE_MESHOPT)
    unimplemented.push_back("EXT_meshopt_compression");  // a build without libmeshoptimizer
#endif
    for (const auto& ext : unimplemented) {
        d.j["extensionsUsed"] = {ext};
        d.j["extensionsRequired"] = {ext};
        std::string e = loadError(d.write(dir / "m.gltf"));
        EXPECT_NE(e.find("m.gltf: the file requires the extension " + ext +
                         ", which toonkit does not implement"),
                  std::string::npos)
            << e;
    }
}

// --- normals ------------------------------------------------------------------------------

TEST(GltfContent, MissingNormalsAreFlatWithSplitVertices) {
    TempDir dir;
    MeshData ico = makeUvSphere(1, 12, 6);
    Doc d;
    d.node({{"name", "Ball"},
            {"mesh", d.mesh({{"POSITION", d.vec3(ico.positions, true)}}, d.indices(ico.indices))}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "f.gltf"), diag);
    const auto& m = s.meshes[0];
    ASSERT_EQ(m.objectPositions.size(), ico.indices.size());
    for (size_t t = 0; t < m.indices.size(); t += 3) {
        const glm::vec3 a = m.objectPositions[m.indices[t]],
                        b = m.objectPositions[m.indices[t + 1]],
                        c = m.objectPositions[m.indices[t + 2]];
        glm::vec3 face = glm::cross(b - a, c - a);
        if (glm::length(face) == 0) continue;
        face = glm::normalize(face);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(glm::distance(m.objectNormals[m.indices[t + k]], face), 0, 1e-5f);
    }
    EXPECT_TRUE(diag.contains("flat normals"));
}

// --- skins --------------------------------------------------------------------------------

TEST(GltfContent, SkinBlendsEveryJointSetAndIgnoresTheSkinnedNodesTransform) {
    TempDir dir;
    BentColumn bc;
    Diagnostics diag;
    Scene s = load(bc.doc().write(dir / "skin.gltf"), diag);
    ASSERT_EQ(s.meshes.size(), 1u);
    MeshData want = bc.posed();
    expectNear(worldPositions(s.meshes[0]), want.positions, 1e-5f);
    expectNear(worldNormals(s.meshes[0]), want.normals, 1e-5f);
    // Normalised per vertex after skinning (the blended ring's normals are shorter otherwise).
    for (const auto& n : s.meshes[0].objectNormals) EXPECT_NEAR(glm::length(n), 1, 1e-5f);
}

TEST(GltfContent, SkinnedColumnRendersAsThePlainPosedOne) {
    TempDir dir;
    BentColumn bc;
    Doc skinned = bc.doc(), plain = plainDoc(bc.posed(), "Column");
    for (Doc* d : {&skinned, &plain}) {
        d->perspective({3, 1.5f, 4}, {0.5f, 0.3f, 0});
        d->light({1, 2, 3});
    }
    Diagnostics diag;
    Image a = renderScene(load(skinned.write(dir / "skin.gltf"), diag));
    Image b = renderScene(load(plain.write(dir / "plain.gltf"), diag));
    EXPECT_GT(coveredPixels(b), 1000u);
    EXPECT_LE(differingPercent(b, a), 0.2);
    // And the bend is visible: the straight column is another image.
    BentColumn straight;
    straight.angle = 0;
    Doc s0 = straight.doc();
    s0.perspective({3, 1.5f, 4}, {0.5f, 0.3f, 0});
    s0.light({1, 2, 3});
    EXPECT_GT(differingPercent(b, renderScene(load(s0.write(dir / "straight.gltf"), diag))), 2.0);
}

// --- morph targets ------------------------------------------------------------------------

namespace {
Doc morphedBox(const MeshData& box, json meshWeights, json nodeWeights) {
    Doc d;
    std::vector<glm::vec3> up(box.positions.size()), grow(box.positions.size()),
        nUp(box.normals.size(), glm::vec3(0));
    for (size_t i = 0; i < up.size(); ++i) {
        up[i] = glm::vec3(0, box.positions[i].y > 0 ? 0.5f : 0, 0);
        grow[i] = box.positions[i] * 0.5f;
    }
    int mesh = d.mesh({{"POSITION", d.vec3(box.positions, true)}, {"NORMAL", d.vec3(box.normals)}},
                      d.indices(box.indices),
                      {{"targets", json::array({{{"POSITION", d.vec3(up)}, {"NORMAL", d.vec3(nUp)}},
                                                {{"POSITION", d.vec3(grow)}}})}});
    if (!meshWeights.is_null()) d.j["meshes"][mesh]["weights"] = meshWeights;
    json n = {{"name", "Box"}, {"mesh", mesh}};
    if (!nodeWeights.is_null()) n["weights"] = nodeWeights;
    d.node(n);
    return d;
}
}  // namespace

TEST(GltfContent, MorphTargetsUseNodeWeightsElseMeshWeights) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    auto expected = [&](float w0, float w1) {
        std::vector<glm::vec3> out;
        for (const auto& p : box.positions)
            out.push_back(p + w0 * glm::vec3(0, p.y > 0 ? 0.5f : 0, 0) + w1 * p * 0.5f);
        return out;
    };
    Diagnostics diag;
    Scene meshW = load(morphedBox(box, {1.0, 0.5}, nullptr).write(dir / "m1.gltf"), diag);
    expectNear(worldPositions(meshW.meshes[0]), expected(1, 0.5f), 1e-6f);
    Scene nodeW = load(morphedBox(box, {1.0, 0.5}, {0.0, 1.0}).write(dir / "m2.gltf"), diag);
    expectNear(worldPositions(nodeW.meshes[0]), expected(0, 1), 1e-6f);
    Scene none = load(morphedBox(box, nullptr, nullptr).write(dir / "m3.gltf"), diag);
    expectNear(worldPositions(none.meshes[0]), box.positions, 0);
}

// --- animation ----------------------------------------------------------------------------

namespace {
// A box animated over [0, 2] s: translation x 0 → 2 (LINEAR), rotation about y 0 → 90°
// (LINEAR: slerp), scale 1 → 3 (STEP), on node 0.
Doc animatedBox(const std::string& interpolation = "LINEAR") {
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d = plainDoc(box, "Box");
    std::vector<float> times = {0, 2};
    std::vector<float> tr = {0, 0, 0, 2, 0, 0};
    glm::quat q1 = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
    std::vector<float> rot = {0, 0, 0, 1, q1.x, q1.y, q1.z, q1.w};
    std::vector<float> sc = {1, 1, 1, 3, 3, 3};
    int t = d.accessor(times, 5126, "SCALAR", 2);
    d.j["accessors"][t]["min"] = {0};
    d.j["accessors"][t]["max"] = {2};
    int a = d.accessor(tr, 5126, "VEC3", 2), b = d.accessor(rot, 5126, "VEC4", 2),
        c = d.accessor(sc, 5126, "VEC3", 2);
    d.j["animations"] = json::array(
        {{{"name", "Move"},
          {"samplers", json::array({{{"input", t}, {"output", a}, {"interpolation", interpolation}},
                                    {{"input", t}, {"output", b}, {"interpolation", interpolation}},
                                    {{"input", t}, {"output", c}, {"interpolation", "STEP"}}})},
          {"channels",
           json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "translation"}}}},
                        {{"sampler", 1}, {"target", {{"node", 0}, {"path", "rotation"}}}},
                        {{"sampler", 2}, {"target", {{"node", 0}, {"path", "scale"}}}}})}}});
    return d;
}
}  // namespace

TEST(GltfContent, AnimationSamplesLinearSlerpAndStep) {
    TempDir dir;
    std::string path = animatedBox().write(dir / "a.gltf");
    Diagnostics diag;
    SceneLoadOptions o;
    o.time = 0.5;
    Scene s = load(path, diag, o);
    glm::mat4 want = glm::translate(glm::mat4(1), glm::vec3(0.5f, 0, 0)) *
                     glm::mat4_cast(glm::angleAxis(glm::radians(22.5f), glm::vec3(0, 1, 0)));
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            EXPECT_NEAR(s.meshes[0].worldFromObject[c][r], want[c][r], 1e-6f) << c << r;
    // Past the end: the last key, scale included (STEP).
    o.time = 5;
    o.animation = "Move";
    Scene e = load(path, diag, o);
    EXPECT_NEAR(glm::length(glm::vec3(e.meshes[0].worldFromObject[0])), 3, 1e-6f);
    EXPECT_NEAR(e.meshes[0].worldFromObject[3].x, 2, 1e-6f);
    // No --time: the stored pose.
    Scene still = load(path, diag);
    EXPECT_EQ(still.meshes[0].worldFromObject, glm::mat4(1));
    EXPECT_TRUE(diag.contains("animation"));
    // Unknown animation names the ones there are.
    o.animation = "Jump";
    EXPECT_NE(
        loadError(path, o).find("--animation Jump: no such animation (the file has: 0 'Move')"),
        std::string::npos);
}

TEST(GltfContent, CubicSplineFollowsTheHermiteFormula) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d = plainDoc(box, "Box");
    std::vector<float> times = {0, 2};
    // (in-tangent, value, out-tangent) per key; x goes 0 → 1 with out-tangent 1, in-tangent 2.
    std::vector<float> out = {0, 0, 0, 0, 0, 0, 1, 0, 0, /**/ 2, 0, 0, 1, 0, 0, 0, 0, 0};
    int t = d.accessor(times, 5126, "SCALAR", 2);
    d.j["accessors"][t]["min"] = {0};
    d.j["accessors"][t]["max"] = {2};
    int a = d.accessor(out, 5126, "VEC3", 6);
    d.j["animations"] = json::array(
        {{{"samplers",
           json::array({{{"input", t}, {"output", a}, {"interpolation", "CUBICSPLINE"}}})},
          {"channels",
           json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "translation"}}}}})}}});
    Diagnostics diag;
    SceneLoadOptions o;
    o.time = 0.5;
    Scene s = load(d.write(dir / "c.gltf"), diag, o);
    const double u = 0.25, td = 2;
    const double want = (u * u * u - 2 * u * u + u) * td * 1 + (-2 * u * u * u + 3 * u * u) * 1 +
                        (u * u * u - u * u) * td * 2;
    EXPECT_NEAR(s.meshes[0].worldFromObject[3].x, want, 1e-6);
}

TEST(GltfContent, AnimatedMorphWeightsAndSkinTogether) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d = morphedBox(box, {0.0, 0.0}, nullptr);
    std::vector<float> times = {0, 1}, w = {0, 0, 1, 1};
    int t = d.accessor(times, 5126, "SCALAR", 2);
    d.j["accessors"][t]["min"] = {0};
    d.j["accessors"][t]["max"] = {1};
    int a = d.accessor(w, 5126, "SCALAR", 4);
    d.j["animations"] = json::array(
        {{{"samplers", json::array({{{"input", t}, {"output", a}}})},
          {"channels",
           json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}})}}});
    Diagnostics diag;
    SceneLoadOptions o;
    o.time = 0.5;
    Scene s = load(d.write(dir / "w.gltf"), diag, o);
    std::vector<glm::vec3> want;
    for (const auto& p : box.positions)
        want.push_back(p + 0.5f * glm::vec3(0, p.y > 0 ? 0.5f : 0, 0) + 0.5f * p * 0.5f);
    expectNear(worldPositions(s.meshes[0]), want, 1e-6f);
}

// --- cameras ------------------------------------------------------------------------------

TEST(GltfContent, OrthographicCameraRendersAsAFarNarrowPerspectiveStandIn) {
    TempDir dir;
    MeshData ball = makeUvSphere(0.6f, 48, 24), ground = makePlane(2);
    auto scene = [&](bool ortho) {
        Doc d;
        d.node({{"name", "Ball"},
                {"mesh", d.mesh({{"POSITION", d.vec3(ball.positions, true)},
                                 {"NORMAL", d.vec3(ball.normals)}},
                                d.indices(ball.indices))},
                {"translation", {0, 0.6, 0}}});
        d.node({{"name", "Ground"},
                {"mesh", d.mesh({{"POSITION", d.vec3(ground.positions, true)},
                                 {"NORMAL", d.vec3(ground.normals)}},
                                d.indices(ground.indices))}});
        const glm::vec3 target(0, 0.4f, 0), dirToEye = glm::normalize(glm::vec3(1, 0.8f, 1.5f));
        const float ymag = 1.5f;
        if (ortho) {
            d.camera(glm::dvec3(target + dirToEye * 5.0f), glm::dvec3(target),
                     {{"name", "Ortho"},
                      {"type", "orthographic"},
                      {"orthographic",
                       {{"xmag", ymag * 4 / 3}, {"ymag", ymag}, {"znear", 0.1}, {"zfar", 20}}}});
        } else {
            // 4000 units away, with the field of view that spans 2 × ymag at the target.
            const float dist = 4000;
            d.perspective(glm::dvec3(target) + glm::dvec3(dirToEye) * double(dist),
                          glm::dvec3(target), 2 * std::atan(ymag / dist), dist - 10);
        }
        d.light({1, 2, 1.5f});
        return d;
    };
    Diagnostics diag;
    Scene o = load(scene(true).write(dir / "o.gltf"), diag);
    EXPECT_TRUE(o.camera.orthographic);
    EXPECT_NE(o.camera.rule.find("camera 0 'Ortho'"), std::string::npos) << o.camera.rule;
    Image a = renderScene(o), b = renderScene(load(scene(false).write(dir / "p.gltf"), diag));
    EXPECT_GT(coveredPixels(b), 5000u);
    EXPECT_LE(differingPercent(b, a), 0.2);
}

TEST(GltfContent, CameraOptionChoosesByNameOrIndexAndNamesTheOnesThereAre) {
    TempDir dir;
    Doc d = plainDoc(makeBox({0.5f, 0.5f, 0.5f}), "Box");
    d.perspective({0, 0, 5}, {0, 0, 0});
    d.j["cameras"][0]["name"] = "Front";
    d.perspective({5, 0, 0}, {0, 0, 0});
    d.j["cameras"][1]["name"] = "Side";
    std::string path = d.write(dir / "c.gltf");
    Diagnostics diag;
    SceneLoadOptions o;
    EXPECT_NEAR(load(path, diag, o).camera.position().z, 5, 1e-5f);
    o.camera = "Side";
    EXPECT_NEAR(load(path, diag, o).camera.position().x, 5, 1e-5f);
    o.camera = "1";
    EXPECT_NEAR(load(path, diag, o).camera.position().x, 5, 1e-5f);
    o.camera = "Top";
    EXPECT_NE(loadError(path, o).find(
                  "--camera Top: no camera of that name or index is used by a node of the scene "
                  "(it has: 0 'Front', 1 'Side')"),
              std::string::npos);
}

// --- precision and scale ------------------------------------------------------------------

namespace {
// A ball over a ground plane, everything scaled by `scale` and moved by `offset` in the
// vertex data itself, and by `nodeOffset` in the nodes' translations.
Doc ballScene(double scale, glm::dvec3 offset, bool withCamera,
              glm::dvec3 nodeOffset = glm::dvec3(0)) {
    MeshData ball = makeUvSphere(0.6f, 48, 24), ground = makePlane(2);
    auto moved = [&](const MeshData& m, glm::dvec3 at) {
        std::vector<glm::vec3> p;
        for (const auto& v : m.positions)
            p.push_back(glm::vec3(glm::dvec3(v) * scale + at * scale + offset));
        return p;
    };
    Doc d;
    d.node({{"name", "Ball"},
            {"mesh", d.mesh({{"POSITION", d.vec3(moved(ball, {0, 0.6, 0}), true)},
                             {"NORMAL", d.vec3(ball.normals)}},
                            d.indices(ball.indices))},
            {"translation", {nodeOffset.x, nodeOffset.y, nodeOffset.z}}});
    d.node({{"name", "Ground"},
            {"mesh", d.mesh({{"POSITION", d.vec3(moved(ground, {0, 0, 0}), true)},
                             {"NORMAL", d.vec3(ground.normals)}},
                            d.indices(ground.indices))},
            {"translation", {nodeOffset.x, nodeOffset.y, nodeOffset.z}}});
    if (withCamera) {
        glm::dvec3 eye = glm::dvec3(2.5, 2, 3.5) * scale + offset + nodeOffset,
                   target = glm::dvec3(0, 0.4, 0) * scale + offset + nodeOffset;
        d.perspective(eye, target, 0.7f, float(0.1 * scale));
    }
    d.light({1, 2, 1.5f});
    return d;
}
}  // namespace

TEST(GltfContent, SceneFarFromTheOriginRendersAsAtTheOrigin) {
    TempDir dir;
    Diagnostics diag;
    Image ref = renderScene(load(ballScene(1, {0, 0, 0}, true).write(dir / "o.gltf"), diag));
    EXPECT_GT(coveredPixels(ref), 5000u);
    // Vertex data itself at 1e5 (float spacing 0.008 there: the file's own precision), and
    // nodes at 1e5 and 1e6 (doubles in the file).
    Scene inData = load(ballScene(1, {1e5, 0.5e5, -1e5}, true).write(dir / "far.gltf"), diag);
    EXPECT_LE(differingPercent(ref, renderScene(inData)), 0.2);
    for (double far : {1e5, 1e6}) {
        Scene s = load(
            ballScene(1, {0, 0, 0}, true, {far, far * 0.5, -far}).write(dir / "far.gltf"), diag);
        EXPECT_LE(differingPercent(ref, renderScene(s)), 0.2) << far;
    }
    EXPECT_TRUE(diag.contains("rebased"));
}

TEST(GltfContent, DefaultFramingAtAnyScale) {
    TempDir dir;
    Diagnostics diag;
    Image ref = renderScene(load(ballScene(1, {0, 0, 0}, false).write(dir / "one.gltf"), diag));
    EXPECT_GT(coveredPixels(ref), 2000u);
    for (double scale : {1e-4, 1e4}) {
        Scene s = load(ballScene(scale, {0, 0, 0}, false).write(dir / "scaled.gltf"), diag);
        EXPECT_LE(differingPercent(ref, renderScene(s)), 0.2) << scale;
    }
}

// --- no silent drops ----------------------------------------------------------------------

TEST(GltfContent, UnusedFeaturesGetOneWarningEachNamingTheObjects) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    std::vector<glm::vec3> colours(box.positions.size(), glm::vec3(1, 0, 0));
    int m = d.mesh({{"POSITION", d.vec3(box.positions, true)},
                    {"NORMAL", d.vec3(box.normals)},
                    {"COLOR_0", d.vec3(colours)}},
                   d.indices(box.indices));
    d.node({{"name", "Painted"}, {"mesh", m}});
    d.node({{"name", "Wire"},
            {"mesh", d.mesh({{"POSITION", d.vec3(box.positions)}}, -1, {{"mode", 1}})}});
    d.j["materials"][0]["normalTexture"] = {{"index", 0}};
    d.j["materials"][0]["extensions"] = {{"KHR_materials_clearcoat", {{"clearcoatFactor", 1}}}};
    d.j["textures"] = json::array({{{"source", 0}}});
    d.j["images"] = json::array({{{"uri", "missing.png"}}});
    d.light({0, 1, 0});
    d.j["extensions"]["KHR_lights_punctual"]["lights"].push_back(
        {{"type", "point"}, {"name", "Bulb"}});
    d.node({{"name", "BulbNode"}, {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
    d.j["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_clearcoat"};
    Diagnostics diag;
    load(d.write(dir / "u.gltf"), diag);
    std::string all;
    for (const auto& e : diag.entries) all += e.message + "\n";
    EXPECT_TRUE(diag.contains("textures are not used")) << all;
    EXPECT_TRUE(diag.contains("material 'Toon'")) << all;
    EXPECT_TRUE(
        diag.contains("vertex colours are not used (HBToon has no vertex colour input): 'Painted'"))
        << all;
    EXPECT_TRUE(diag.contains("KHR_materials_clearcoat is not used: material 'Toon'")) << all;
    EXPECT_TRUE(diag.contains("points and lines are not drawn (toonkit draws triangles): 'Wire'"))
        << all;
    EXPECT_TRUE(diag.contains("lights not used")) << all;
    EXPECT_TRUE(diag.contains("light 1 'Bulb' (point)")) << all;
}

// --- Draco --------------------------------------------------------------------------------

namespace {
// A Draco file made with Debian's draco_encoder from an OBJ (positions only, lossless), in
// a glTF that requires KHR_draco_mesh_compression: the primitive's accessors have no data of
// their own.
std::string dracoBox(const TempDir& dir, const MeshData& box, bool glb) {
    {
        std::ofstream obj(dir / "box.obj");
        for (const auto& p : box.positions) obj << "v " << p.x << " " << p.y << " " << p.z << "\n";
        for (size_t t = 0; t < box.indices.size(); t += 3)
            obj << "f " << box.indices[t] + 1 << " " << box.indices[t + 1] + 1 << " "
                << box.indices[t + 2] + 1 << "\n";
    }
    const std::string cmd = "draco_encoder -qp 0 -cl 7 -i '" + (dir / "box.obj") + "' -o '" +
                            (dir / "box.drc") + "' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) return "";
    std::ifstream in(dir / "box.drc", std::ios::binary);
    std::string drc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Doc d;
    int view = d.view(drc.data(), drc.size());
    d.j["accessors"].push_back({{"componentType", 5126},
                                {"count", box.positions.size()},
                                {"type", "VEC3"},
                                {"min", {-0.5, -0.5, -0.5}},
                                {"max", {0.5, 0.5, 0.5}}});
    d.j["accessors"].push_back(
        {{"componentType", 5125}, {"count", box.indices.size()}, {"type", "SCALAR"}});
    d.mesh({{"POSITION", 0}}, 1,
           {{"extensions",
             {{"KHR_draco_mesh_compression",
               {{"bufferView", view}, {"attributes", {{"POSITION", 0}}}}}}}});
    d.node({{"name", "Box"}, {"mesh", 0}});
    d.j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    d.j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    if (!glb) return d.write(dir / "draco.gltf");
    // The same as a .glb: JSON chunk and BIN chunk.
    json j = d.j;
    j["buffers"] = json::array({{{"byteLength", d.bin.size()}}});
    std::ofstream(dir / "draco.glb", std::ios::binary) << glbBytes(j.dump(), d.bin);
    return dir / "draco.glb";
}
}  // namespace

TEST(GltfContent, DracoCompressedMeshDecodesToTheSameTriangles) {
#if !defined(TOONKIT_HAVE_DRACO)
    GTEST_SKIP() << "built without libdraco";
#else
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    for (bool glb : {false, true}) {
        std::string path = dracoBox(dir, box, glb);
        if (path.empty()) GTEST_SKIP() << "draco_encoder is not installed";
        Diagnostics diag;
        Scene s = load(path, diag);
        ASSERT_EQ(s.meshes.size(), 1u);
        const auto& m = s.meshes[0];
        ASSERT_EQ(m.indices.size(), box.indices.size());
        // Draco may reorder triangles and vertices: compare the triangles as a sorted set.
        auto triangles = [](const std::vector<glm::vec3>& p, const std::vector<uint32_t>& idx,
                            const glm::mat4& w) {
            std::vector<std::array<float, 9> > out;
            for (size_t t = 0; t < idx.size(); t += 3) {
                std::array<glm::vec3, 3> v;
                for (int k = 0; k < 3; ++k) v[k] = glm::vec3(w * glm::vec4(p[idx[t + k]], 1));
                // Rotate so the smallest vertex leads (winding kept).
                int lead = 0;
                for (int k = 1; k < 3; ++k)
                    if (std::tie(v[k].x, v[k].y, v[k].z) <
                        std::tie(v[lead].x, v[lead].y, v[lead].z))
                        lead = k;
                std::array<float, 9> a;
                for (int k = 0; k < 3; ++k)
                    for (int c = 0; c < 3; ++c) a[k * 3 + c] = v[(lead + k) % 3][c];
                out.push_back(a);
            }
            std::sort(out.begin(), out.end());
            return out;
        };
        EXPECT_EQ(triangles(m.objectPositions, m.indices, m.worldFromObject),
                  triangles(box.positions, box.indices, glm::mat4(1)))
            << path;
    }
#endif
}

TEST(GltfContent, CorruptDracoDataIsRefusedNamingTheExtension) {
#if !defined(TOONKIT_HAVE_DRACO)
    GTEST_SKIP() << "built without libdraco";
#else
    TempDir dir;
    Doc d;
    std::string junk = "not draco at all";
    int view = d.view(junk.data(), junk.size());
    d.j["accessors"].push_back({{"componentType", 5126}, {"count", 3}, {"type", "VEC3"}});
    d.j["accessors"].push_back({{"componentType", 5125}, {"count", 3}, {"type", "SCALAR"}});
    d.mesh({{"POSITION", 0}}, 1,
           {{"extensions",
             {{"KHR_draco_mesh_compression",
               {{"bufferView", view}, {"attributes", {{"POSITION", 0}}}}}}}});
    d.node({{"name", "Box"}, {"mesh", 0}});
    d.j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    d.j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    std::string e = loadError(d.write(dir / "bad.gltf"));
    EXPECT_NE(
        e.find("bad.gltf: mesh 0 primitive 0 (KHR_draco_mesh_compression): Draco cannot decode it"),
        std::string::npos)
        << e;
#endif
}

// --- EXT_meshopt_compression ---------------------------------------------------------------

namespace {
#if defined(TOONKIT_HAVE_MESHOPT)
// A column compressed with meshoptimizer's own encoders as glTF-Transform writes it: float
// positions (ATTRIBUTES), 16-bit octahedral normals (ATTRIBUTES, OCTAHEDRAL filter, SHORT
// normalized), UNSIGNED_SHORT indices (TRIANGLES, or INDICES when `sequence`). The compressed
// bytes are in buffer 0; the bufferViews' own buffer 1 is a fallback without data.
struct MeshoptColumn {
    MeshData column = makeColumn(0.5f, 1.5f, 4);
    Doc d;
    size_t fallbackBytes = 0;

    // Appends `bytes` to buffer 0 and a compressed view of `count` × `stride` to the file.
    int view(const std::vector<unsigned char>& bytes, size_t count, size_t stride,
             const std::string& mode, const std::string& filter = "NONE") {
        while (d.bin.size() % 4) d.bin.push_back(0);
        const size_t at = d.bin.size();
        d.bin.insert(d.bin.end(), bytes.begin(), bytes.end());
        json ext = {{"buffer", 0},          {"byteOffset", at}, {"byteLength", bytes.size()},
                    {"byteStride", stride}, {"count", count},   {"mode", mode}};
        if (filter != "NONE") ext["filter"] = filter;
        json v = {{"buffer", 1},
                  {"byteOffset", fallbackBytes},
                  {"byteLength", count * stride},
                  {"extensions", {{"EXT_meshopt_compression", ext}}}};
        if (mode == "ATTRIBUTES") v["byteStride"] = stride;
        fallbackBytes += (count * stride + 3) / 4 * 4;
        d.j["bufferViews"].push_back(v);
        return static_cast<int>(d.j["bufferViews"].size() - 1);
    }

    explicit MeshoptColumn(bool sequence = false) {
        const size_t n = column.positions.size();
        std::vector<float> pos;
        for (const auto& p : column.positions) pos.insert(pos.end(), {p.x, p.y, p.z});
        std::vector<unsigned char> enc(meshopt_encodeVertexBufferBound(n, 12));
        enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), pos.data(), n, 12));
        const int pv = view(enc, n, 12, "ATTRIBUTES");

        std::vector<float> nrm;
        for (const auto& v : column.normals) nrm.insert(nrm.end(), {v.x, v.y, v.z, 0});
        std::vector<int16_t> oct(n * 4);
        meshopt_encodeFilterOct(oct.data(), n, 8, 16, nrm.data());
        enc.assign(meshopt_encodeVertexBufferBound(n, 8), 0);
        enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), oct.data(), n, 8));
        const int nv = view(enc, n, 8, "ATTRIBUTES", "OCTAHEDRAL");

        const auto& idx = column.indices;
        if (sequence) {
            enc.assign(meshopt_encodeIndexSequenceBound(idx.size(), n), 0);
            enc.resize(meshopt_encodeIndexSequence(enc.data(), enc.size(), idx.data(), idx.size()));
        } else {
            enc.assign(meshopt_encodeIndexBufferBound(idx.size(), n), 0);
            enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), idx.data(), idx.size()));
        }
        const int iv = view(enc, idx.size(), 2, sequence ? "INDICES" : "TRIANGLES");

        glm::vec3 lo(1e30f), hi(-1e30f);
        for (const auto& p : column.positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
        d.j["accessors"].push_back({{"bufferView", pv},
                                    {"componentType", 5126},
                                    {"count", n},
                                    {"type", "VEC3"},
                                    {"min", {lo.x, lo.y, lo.z}},
                                    {"max", {hi.x, hi.y, hi.z}}});
        d.j["accessors"].push_back({{"bufferView", nv},
                                    {"componentType", 5122},
                                    {"normalized", true},
                                    {"count", n},
                                    {"type", "VEC3"}});
        d.j["accessors"].push_back({{"bufferView", iv},
                                    {"componentType", 5123},
                                    {"count", idx.size()},
                                    {"type", "SCALAR"}});
        d.node({{"name", "Column"}, {"mesh", d.mesh({{"POSITION", 0}, {"NORMAL", 1}}, 2)}});
        d.j["extensionsUsed"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
        d.j["extensionsRequired"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
    }

    json fallbackBuffer() const {
        return {{"byteLength", fallbackBytes},
                {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}};
    }
    // A .gltf: buffer 0 as a data URI, buffer 1 the fallback.
    std::string writeGltf(const std::string& path) {
        d.write(path);
        json j;
        std::ifstream(path) >> j;
        j["buffers"].push_back(fallbackBuffer());
        std::ofstream(path) << j.dump(1);
        return path;
    }
    // A .glb: buffer 0 the BIN chunk, buffer 1 the fallback.
    std::string writeGlb(const std::string& path) const {
        json j = d.j;
        j["buffers"] = json::array({{{"byteLength", d.bin.size()}}, fallbackBuffer()});
        std::ofstream(path, std::ios::binary) << glbBytes(j.dump(), d.bin);
        return path;
    }
};

// Each triangle's corners rotated so that the smallest index comes first (winding kept).
std::vector<uint32_t> rotatedToSmallestFirst(std::vector<uint32_t> idx) {
    for (size_t t = 0; t + 2 < idx.size(); t += 3)
        std::rotate(idx.begin() + t, std::min_element(idx.begin() + t, idx.begin() + t + 3),
                    idx.begin() + t + 3);
    return idx;
}

std::string meshoptWarnings(const Diagnostics& diag) {
    std::string out;
    for (const auto& e : diag.entries)
        if (e.message.find("meshopt") != std::string::npos) out += e.message + "\n";
    return out;
}
#endif
}  // namespace

TEST(GltfContent, MeshoptCompressedMeshDecodesToTheSamePositionsNormalsAndIndices) {
#if !defined(TOONKIT_HAVE_MESHOPT)
    GTEST_SKIP() << "built without libmeshoptimizer";
#else
    TempDir dir;
    Doc plainDoc;
    MeshData column = MeshoptColumn().column;
    plainDoc.node({{"name", "Column"},
                   {"mesh", plainDoc.mesh({{"POSITION", plainDoc.vec3(column.positions)},
                                           {"NORMAL", plainDoc.vec3(column.normals, false)}},
                                          plainDoc.indices(column.indices))}});
    Diagnostics plainDiag;
    Scene plain = load(plainDoc.write(dir / "plain.gltf"), plainDiag);
    ASSERT_EQ(plain.meshes.size(), 1u);
    const Image plainImage = renderScene(plain);
    for (int variant = 0; variant < 3; ++variant) {
        // .gltf with TRIANGLES, .glb with TRIANGLES, .glb with INDICES.
        MeshoptColumn mc(variant == 2);
        const std::string path =
            variant == 0 ? mc.writeGltf(dir / "meshopt.gltf")
                         : mc.writeGlb(dir / ("meshopt" + std::to_string(variant) + ".glb"));
        Diagnostics diag;
        Scene s = load(path, diag);
        ASSERT_EQ(s.meshes.size(), 1u) << path;
        expectNear(worldPositions(s.meshes[0]), worldPositions(plain.meshes[0]), 0);
        // 16-bit octahedral normals: within 1e-4 of the unit vectors.
        expectNear(worldNormals(s.meshes[0]), worldNormals(plain.meshes[0]), 1e-4f);
        // The index codec keeps the triangles' order and winding but may rotate a triangle's
        // corners; an index sequence (INDICES) is kept as it is.
        if (variant == 2)
            EXPECT_EQ(s.meshes[0].indices, plain.meshes[0].indices) << path;
        else
            EXPECT_EQ(rotatedToSmallestFirst(s.meshes[0].indices),
                      rotatedToSmallestFirst(plain.meshes[0].indices))
                << path;
        EXPECT_EQ(meshoptWarnings(diag), "") << path;
        const Image image = renderScene(s);
        EXPECT_GT(coveredPixels(image), 500u);
        EXPECT_LE(differingPercent(image, plainImage), 0.2) << path;
    }
#endif
}

TEST(GltfContent, BrokenMeshoptDataIsAOneLineErrorNamingTheBufferView) {
#if !defined(TOONKIT_HAVE_MESHOPT)
    GTEST_SKIP() << "built without libmeshoptimizer";
#else
    TempDir dir;
    // Views: 0 positions (stride 12), 1 normals (stride 8, OCTAHEDRAL), 2 indices.
    auto error = [&](const std::function<void(json&)>& edit, const std::string& name,
                     int view = 1) {
        MeshoptColumn mc;
        edit(mc.d.j["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]);
        return loadError(mc.writeGltf(dir / name));
    };
    auto expectOneLine = [](const std::string& e, const std::string& want) {
        EXPECT_NE(e.find(want), std::string::npos) << "wanted: " << want << "\ngot: " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    };
    // The normals' stream cut short: it no longer holds 'count' vertices.
    std::string e = error(
        [](json& ext) { ext["byteLength"] = ext["byteLength"].get<size_t>() / 2; }, "cut.gltf");
    expectOneLine(e,
                  "cut.gltf: bufferView 1 (EXT_meshopt_compression): meshoptimizer cannot "
                  "decode its ATTRIBUTES data");
    e = error([](json& ext) { ext["byteLength"] = 100000; }, "long.gltf");
    expectOneLine(e, "long.gltf: bufferView 1 (EXT_meshopt_compression): its compressed bytes");
    expectOneLine(e, "reach past the end of buffer 0");
    e = error([](json& ext) { ext["buffer"] = 7; }, "nobuffer.gltf");
    expectOneLine(e, "nobuffer.gltf: bufferView 1 (EXT_meshopt_compression) refers to buffer 7");
    e = error([](json& ext) { ext["mode"] = "STRIPS"; }, "mode.gltf");
    expectOneLine(e,
                  "mode.gltf: bufferView 1 (EXT_meshopt_compression): mode \"STRIPS\" is not "
                  "ATTRIBUTES, TRIANGLES or INDICES");
    e = error([](json& ext) { ext["filter"] = "SPHERICAL"; }, "filter.gltf");
    expectOneLine(e,
                  "filter.gltf: bufferView 1 (EXT_meshopt_compression): filter \"SPHERICAL\" "
                  "is not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL");
    e = error([](json& ext) { ext["filter"] = "QUATERNION"; }, "quat.gltf", 0);
    expectOneLine(e,
                  "quat.gltf: bufferView 0 (EXT_meshopt_compression): byteStride 12 for "
                  "QUATERNION");
    e = error([](json& ext) { ext["filter"] = "OCTAHEDRAL"; }, "indexfilter.gltf", 2);
    expectOneLine(e,
                  "indexfilter.gltf: bufferView 2 (EXT_meshopt_compression): filter "
                  "OCTAHEDRAL on TRIANGLES data");
    e = error([](json& ext) { ext["count"] = ext["count"].get<size_t>() - 1; }, "count.gltf", 2);
    expectOneLine(e, "count.gltf: bufferView 2 (EXT_meshopt_compression): count");
    expectOneLine(e, "for TRIANGLES is not a multiple of 3");
    // A corrupt count that would decode to far more than the stream holds is refused before
    // the output is allocated.
    e = error([](json& ext) { ext["count"] = size_t(1) << 40; }, "huge.gltf");
    expectOneLine(e, "huge.gltf: bufferView 1 (EXT_meshopt_compression): count 1099511627776");
    expectOneLine(e, "compressed bytes can hold");
    e = error([](json& ext) { ext["byteStride"] = 6; }, "stride.gltf");
    expectOneLine(e,
                  "stride.gltf: bufferView 1 (EXT_meshopt_compression): byteStride 6 for "
                  "ATTRIBUTES");
    // A buffer without uri that is not a meshopt fallback is still refused as before.
    MeshoptColumn mc;
    std::string path = mc.writeGltf(dir / "nouri.gltf");
    json j;
    std::ifstream(path) >> j;
    j["buffers"][1].erase("extensions");
    std::ofstream(path) << j.dump();
    expectOneLine(loadError(path), "nouri.gltf: buffer 1 has no uri");
#endif
}

// glTF-Transform's own meshopt test file (tests/data/third_party/README.md): a box with
// TRIANGLES indices, OCTAHEDRAL BYTE normals and quantized SHORT positions, as .gltf with a
// fallback buffer and as .glb. It renders as the same box written plainly here.
TEST(GltfContent, GltfTransformMeshoptBoxRendersAsThePlainBox) {
#if !defined(TOONKIT_HAVE_MESHOPT)
    GTEST_SKIP() << "built without libmeshoptimizer";
#else
    TempDir dir;
    Doc plainDoc;
    plainDoc.j["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = {0.8, 0, 0, 1};
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    plainDoc.node({{"name", "Box"},
                   {"mesh", plainDoc.mesh({{"POSITION", plainDoc.vec3(box.positions)},
                                           {"NORMAL", plainDoc.vec3(box.normals, false)}},
                                          plainDoc.indices(box.indices))}});
    Diagnostics plainDiag;
    const Image plainImage = renderScene(load(plainDoc.write(dir / "plain.gltf"), plainDiag));
    for (const char* file : {"BoxMeshopt.gltf", "BoxMeshopt.glb"}) {
        const std::string path = testData(std::string("third_party/BoxMeshopt/") + file);
        Diagnostics diag;
        Scene s = load(path, diag);
        ASSERT_EQ(s.meshes.size(), 1u) << path;
        EXPECT_EQ(s.meshes[0].indices.size(), 36u) << path;
        glm::vec3 lo(1e30f), hi(-1e30f);
        for (const auto& p : worldPositions(s.meshes[0])) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
        EXPECT_LE(glm::distance(lo, glm::vec3(-0.5f)), 1e-4f) << path;
        EXPECT_LE(glm::distance(hi, glm::vec3(0.5f)), 1e-4f) << path;
        EXPECT_EQ(meshoptWarnings(diag), "") << path;
        const Image image = renderScene(s);
        EXPECT_GT(coveredPixels(image), 500u) << path;
        EXPECT_LE(differingPercent(image, plainImage), 0.2) << path;
    }
#endif
}

// --- the validation report ----------------------------------------------------------------

TEST(GltfContent, ReportMaterialTableNamesTheGltfMaterialsNotTheBoundFile) {
    TempDir dir;
    Doc d = plainDoc(makeBox({0.5f, 0.5f, 0.5f}), "Box");
    d.j["materials"].push_back({{"name", "Second"}});
    d.node({{"name", "Box2"},
            {"mesh", d.mesh({{"POSITION", d.vec3(makeBox({0.2f, 0.2f, 0.2f}).positions)}}, -1,
                            {{"material", 1}})}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "two.gltf"), diag);
    // One file bound to both slots: both materials carry the file's name.
    std::vector<Material> mats(2, defaultMaterialWithColor("FromTheFile", glm::vec4(1)));
    ValidateConfig c;
    c.renderers = {"toonkit"};
    c.reportDir = dir / "report";
    c.width = 32;
    c.height = 24;
    ValidateReport rep = runValidation(c, s, mats, [](const std::string&) {});
    EXPECT_EQ(rep.materialNames, (std::vector<std::string>{"Toon", "Second"}));
}

// --- exporters: orthographic cameras and posed meshes -------------------------------------

TEST(GltfContent, ExportersWriteTheOrthographicCameraAndSayTheMeshIsPosed) {
    TempDir dir;
    BentColumn bc;
    Doc d = bc.doc();
    d.camera({0, 1, 6}, {0, 1, 0},
             {{"type", "orthographic"},
              {"orthographic", {{"xmag", 2.0}, {"ymag", 1.5}, {"znear", 0.1}, {"zfar", 20}}}});
    Diagnostics diag;
    Scene s = load(d.write(dir / "o.gltf"), diag);
    std::vector<Material> mats(s.materialSlots.size(), defaultMaterialWithColor("M", glm::vec4(1)));
    EXPECT_EQ(s.pose, "'Column' skinned");
    std::ostringstream pov, blender;
    PovExportOptions po;
    po.width = 400;
    po.height = 300;
    writePovScene(pov, nullptr, s, mats, po);
    // View 2 × ymag high and 2 × ymag × aspect wide: right <4, 0, 0>, up <0, 3, 0>.
    const std::string text = pov.str();
    const size_t cam = text.find(
        "camera {\n  orthographic\n  location <0, 1, 6>\n  right <4, -0, 0>\n  up <-0, 3, -0>\n");
    EXPECT_NE(cam, std::string::npos) << text.substr(0, 1200);
    EXPECT_NE(pov.str().find("// The meshes are baked in their posed state: \"'Column' skinned\"."),
              std::string::npos);
    BlenderExportOptions bo;
    bo.width = 400;
    bo.height = 300;
    writeBlenderScene(blender, s, mats, bo);
    const nlohmann::json data = blenderScriptData(blender.str());
    EXPECT_EQ(data["camera"]["orthographic"], true);
    EXPECT_EQ(data["camera"]["ortho_scale"], 3.0);
    EXPECT_NE(
        blender.str().find("# The meshes are baked in their posed state: \"'Column' skinned\"."),
        std::string::npos);
}

// --- outline size --------------------------------------------------------------------------

TEST(GltfContent, ObjectSpaceOutlineTooLargeForTheModelIsWarnedAbout) {
    TempDir dir;
    Doc d = plainDoc(makeUvSphere(0.05f, 16, 8), "Pebble");
    Diagnostics diag;
    Scene s = load(d.write(dir / "p.gltf"), diag);
    Material m = defaultMaterialWithColor("Seed", glm::vec4(1));
    m.enableOutline = true;
    m.outlineSize = 0.1f;  // the seed's: made for a model of radius ~1
    m.outlineSpace = OutlineSpace::Object;
    Diagnostics out;
    warnOversizedObjectOutlines(s, {m}, out);
    EXPECT_TRUE(
        out.contains("material 'Toon': _OutlineSize 0.1 in object space is more than 10% of the "
                     "bounding radius"));
    EXPECT_TRUE(out.contains("'Pebble'"));
    EXPECT_TRUE(out.contains("_OutlineSpace world or screen"));
    Diagnostics none;
    m.outlineSize = 0.004f;
    warnOversizedObjectOutlines(s, {m}, none);
    m.outlineSize = 0.1f;
    m.outlineSpace = OutlineSpace::Screen;
    warnOversizedObjectOutlines(s, {m}, none);
    EXPECT_EQ(none.warningCount(), 0u);
}

TEST(GltfContent, QuantizedRotationKeyframesAreDequantized) {
    TempDir dir;
    Doc d = plainDoc(makeBox({0.5f, 0.5f, 0.5f}), "Box");
    std::vector<float> times = {0, 1};
    // 0 and 90 degrees about y as normalized SHORT quaternions (KHR_mesh_quantization).
    const int16_t h = static_cast<int16_t>(std::lround(std::sqrt(0.5) * 32767));
    std::vector<int16_t> rot = {0, 0, 0, 32767, 0, h, 0, h};
    int t = d.accessor(times, 5126, "SCALAR", 2);
    d.j["accessors"][t]["min"] = {0};
    d.j["accessors"][t]["max"] = {1};
    int r = d.accessor(rot, 5122, "VEC4", 2, true);
    d.j["animations"] = json::array(
        {{{"samplers", json::array({{{"input", t}, {"output", r}}})},
          {"channels",
           json::array({{{"sampler", 0}, {"target", {{"node", 0}, {"path", "rotation"}}}}})}}});
    d.j["extensionsUsed"] = {"KHR_mesh_quantization"};
    d.j["extensionsRequired"] = {"KHR_mesh_quantization"};
    Diagnostics diag;
    SceneLoadOptions o;
    o.time = 1;
    Scene s = load(d.write(dir / "r.gltf"), diag, o);
    glm::mat4 want = glm::mat4_cast(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0)));
    for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(s.meshes[0].worldFromObject[c][k], want[c][k], 1e-4f);
}

// --- found on third-party files (a sweep of ~580 public glTF files) -----------------------

namespace {
std::string allMessages(const Diagnostics& diag) {
    std::string all;
    for (const auto& e : diag.entries) all += e.message + "\n";
    return all;
}
}  // namespace

// Blender-IO's 01_single_vs_double_sided: a ball with holes whose inside shows only when the
// material is doubleSided. HBToon culls back faces, so an open doubleSided surface is named.
TEST(GltfContent, DoubleSidedOpenSurfaceIsNamedClosedOneIsNot) {
    TempDir dir;
    MeshData plane = makePlane(1), box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    d.node(
        {{"name", "Sheet"},
         {"mesh", d.mesh({{"POSITION", d.vec3(plane.positions)}, {"NORMAL", d.vec3(plane.normals)}},
                         d.indices(plane.indices))}});
    d.node({{"name", "Crate"},
            {"translation", {3, 0, 0}},
            {"mesh", d.mesh({{"POSITION", d.vec3(box.positions)}, {"NORMAL", d.vec3(box.normals)}},
                            d.indices(box.indices))}});
    // A UV sphere as exporters write it: open only along its seam, closed once that is welded.
    MeshData ball = makeUvSphereSeamed(1, 32, 16);
    d.node(
        {{"name", "Ball"},
         {"translation", {-3, 0, 0}},
         {"mesh", d.mesh({{"POSITION", d.vec3(ball.positions)}, {"NORMAL", d.vec3(ball.normals)}},
                         d.indices(ball.indices))}});
    d.j["materials"][0]["doubleSided"] = true;
    Diagnostics diag;
    load(d.write(dir / "ds.gltf"), diag);
    const std::string all = allMessages(diag);
    EXPECT_TRUE(
        diag.contains("doubleSided is not honoured (HBToon culls back faces): the back of "
                      "these open surfaces is not drawn: 'Sheet' (material 'Toon')"))
        << all;
    EXPECT_EQ(all.find("'Crate'"), std::string::npos) << all;
    EXPECT_EQ(all.find("'Ball'"), std::string::npos) << all;

    d.j["materials"][0]["doubleSided"] = false;
    Diagnostics single;
    load(d.write(dir / "ss.gltf"), single);
    EXPECT_FALSE(single.contains("doubleSided")) << allMessages(single);
}

// glTF-Transform's feature-ID test files and Blender-IO's 09_texture_transform sample their
// base colour with magFilter NEAREST; toonkit is bilinear.
TEST(GltfContent, NearestMagFilterOfTheBaseColourTextureIsNamed) {
    TempDir dir;
    MeshData quad = makeQuad(1, {0, 1}, {1, 0});
    Doc d;
    d.node({{"name", "Pixels"},
            {"mesh", d.mesh({{"POSITION", d.vec3(quad.positions)},
                             {"NORMAL", d.vec3(quad.normals)},
                             {"TEXCOORD_0", d.accessor(std::vector<glm::vec2>(quad.texcoords[0]),
                                                       5126, "VEC2", quad.positions.size())}},
                            d.indices(quad.indices))}});
    // A 1x1 PNG, so that the texture loads.
    d.j["images"] = json::array(
        {{{"uri",
           "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8"
           "DwHwAFBQIAX8jx0gAAAABJRU5ErkJggg=="}}});
    d.j["samplers"] = json::array({{{"magFilter", 9728}, {"minFilter", 9728}}});
    d.j["textures"] = json::array({{{"source", 0}, {"sampler", 0}}});
    d.j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
    Diagnostics diag;
    load(d.write(dir / "n.gltf"), diag);
    EXPECT_TRUE(
        diag.contains("the sampler's magFilter NEAREST is not used (toonkit samples "
                      "textures bilinearly): material 'Toon' (texture 0)"))
        << allMessages(diag);

    d.j["samplers"][0]["magFilter"] = 9729;
    Diagnostics linear;
    load(d.write(dir / "l.gltf"), linear);
    EXPECT_FALSE(linear.contains("NEAREST")) << allMessages(linear);
    EXPECT_FALSE(linear.contains("minFilter")) << allMessages(linear);

    // Blender's exporter and the Khronos Fox ask for mipmaps (LINEAR_MIPMAP_LINEAR, 9987).
    d.j["samplers"][0]["minFilter"] = 9987;
    Diagnostics mipmapped;
    load(d.write(dir / "m.gltf"), mipmapped);
    EXPECT_TRUE(
        mipmapped.contains("the sampler's mipmapped minFilter is not used (toonkit "
                           "samples the full-size texture bilinearly): material 'Toon' "
                           "(texture 0)"))
        << allMessages(mipmapped);
}

// Blender-IO's 24_gpu_instancing said "EXT_mesh_gpu_instancing is not used: the whole file";
// KHR_materials_variants (on primitives, not materials) and KHR_texture_basisu (on textures)
// were not named at all, taken for material and texture extensions by their prefix.
TEST(GltfContent, ExtensionsOnNodesPrimitivesAndTexturesNameTheirObjects) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    d.node({{"name", "Forest"},
            {"extensions", {{"EXT_mesh_gpu_instancing", {{"attributes", {{"TRANSLATION", 0}}}}}}},
            {"mesh",
             d.mesh({{"POSITION", d.vec3(box.positions)}, {"NORMAL", d.vec3(box.normals)}},
                    d.indices(box.indices),
                    {{"extensions",
                      {{"KHR_materials_variants",
                        {{"mappings", json::array({{{"material", 0}, {"variants", {0}}}})}}}}}})}});
    d.j["extensions"]["KHR_materials_variants"] = {{"variants", json::array({{{"name", "Red"}}})}};
    d.j["textures"] = json::array({{{"extensions", {{"KHR_texture_basisu", {{"source", 0}}}}}}});
    d.j["images"] = json::array({{{"uri", "unused.ktx2"}}});
    d.j["extensionsUsed"] = {"EXT_mesh_gpu_instancing", "KHR_materials_variants",
                             "KHR_texture_basisu", "EXT_unheard_of"};
    Diagnostics diag;
    load(d.write(dir / "x.gltf"), diag);
    const std::string all = allMessages(diag);
    EXPECT_TRUE(diag.contains("the extension EXT_mesh_gpu_instancing is not used: node 0 'Forest'"))
        << all;
    EXPECT_TRUE(diag.contains(
        "the extension KHR_materials_variants is not used: mesh 0 'Mesh0' primitive 0"))
        << all;
    EXPECT_TRUE(diag.contains("the extension KHR_texture_basisu is not used: texture 0")) << all;
    EXPECT_TRUE(diag.contains("the extension EXT_unheard_of is not used: the whole file")) << all;
}

// glTF-Validator's mesh/valid.gltf: an indices accessor without a bufferView (zeros, or
// sparse values), which the spec allows; tinygltf refused it ("accessor[0] invalid
// bufferView").
TEST(GltfContent, IndicesAccessorWithoutBufferViewIsReadWithItsSparseValues) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    std::vector<uint32_t> which(box.indices.size());
    for (uint32_t i = 0; i < which.size(); ++i) which[i] = i;
    int iv = d.view(which.data(), which.size() * 4),
        vv = d.view(box.indices.data(), which.size() * 4);
    d.j["accessors"].push_back({{"componentType", 5125},
                                {"count", box.indices.size()},
                                {"type", "SCALAR"},
                                {"sparse",
                                 {{"count", which.size()},
                                  {"indices", {{"bufferView", iv}, {"componentType", 5125}}},
                                  {"values", {{"bufferView", vv}}}}}});
    const int indices = static_cast<int>(d.j["accessors"].size() - 1);
    d.node({{"name", "Box"},
            {"mesh", d.mesh({{"POSITION", d.vec3(box.positions)}, {"NORMAL", d.vec3(box.normals)}},
                            indices)}});
    for (const bool glb : {false, true}) {
        Diagnostics diag;
        std::string path = d.write(dir / "i.gltf");
        if (glb) {
            // The same document as a .glb, the buffer in its BIN chunk.
            json j = d.j;
            j["buffers"] = json::array({{{"byteLength", d.bin.size()}}});
            path = dir / "i.glb";
            std::ofstream(path, std::ios::binary) << glbBytes(j.dump(), d.bin);
        }
        Scene s = load(path, diag);
        ASSERT_EQ(s.meshes.size(), 1u) << path;
        EXPECT_EQ(s.meshes[0].indices, box.indices) << path;
    }
}

// assimp's test/models/glTF/ (glTF 1.0: asset.version "1.0", CesiumMilkTruck's the number 1,
// a GLB of container version 1) loaded as "the scene has no triangle meshes to draw" or
// "Invalid glTF binary", never saying why.
TEST(GltfContent, GltfOneIsRefusedNamingTheVersion) {
    TempDir dir;
    for (const json& version : {json("1.0"), json(1)}) {
        std::ofstream(dir / "old.gltf")
            << json({{"asset", {{"version", version}}}, {"scene", "defaultScene"}}).dump();
        const std::string e = loadError(dir / "old.gltf");
        EXPECT_NE(
            e.find("old.gltf: asset.version is " + version.dump() + ": toonkit reads glTF 2.0"),
            std::string::npos)
            << e;
    }
    std::string glb = "glTF";
    const std::string text = R"({"asset":{"version":"1.0"}} )";
    auto u32 = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    u32(1);
    u32(static_cast<uint32_t>(20 + text.size()));
    u32(static_cast<uint32_t>(text.size()));
    u32(0);  // glTF 1.0's binary glTF: content format 0, JSON
    glb += text;
    std::ofstream(dir / "old.glb", std::ios::binary) << glb;
    const std::string e = loadError(dir / "old.glb");
    EXPECT_NE(e.find("old.glb: a GLB container of version 1 (glTF 1.0's binary format); toonkit "
                     "reads glTF 2.0"),
              std::string::npos)
        << e;
    // glTF 2.1 is read (a minor version is backwards compatible).
    Doc d;
    d.j["asset"]["version"] = "2.1";
    d.node({{"name", "Tri"},
            {"mesh", d.mesh({{"POSITION", d.vec3({{0, 0, 0}, {0, 0, 1}, {1, 0, 0}})}}, -1)}});
    EXPECT_EQ(loadError(d.write(dir / "new.gltf")), "");
}

// glTF-Validator's buffer/custom_property.gltf and skin/empty_object.gltf: tinygltf's own
// messages were "'uri' is missing from non binary glTF file buffer.;File not found :" and
// "unknown error", naming neither the buffer nor the skin.
TEST(GltfContent, BufferWithoutUriAndSkinWithoutJointsAreNamed) {
    TempDir dir;
    Doc d;
    d.node({{"name", "Tri"},
            {"mesh", d.mesh({{"POSITION", d.vec3({{0, 0, 0}, {0, 0, 1}, {1, 0, 0}})}}, -1)}});
    d.write(dir / "b.gltf");
    json j = json::parse(std::ifstream(dir / "b.gltf"));
    j["buffers"].push_back({{"byteLength", 16}});
    std::ofstream(dir / "b.gltf") << j.dump();
    std::string e = loadError(dir / "b.gltf");
    EXPECT_NE(e.find("b.gltf: buffer 1 has no uri, and a .gltf file has no BIN chunk to hold its "
                     "data"),
              std::string::npos)
        << e;
    d.j["skins"] = json::array({json::object()});
    e = loadError(d.write(dir / "s.gltf"));
    EXPECT_NE(e.find("s.gltf: skin 0 has no joints (a required property)"), std::string::npos) << e;
}

// A Blender Emission material with strength 1 is exported as emissiveFactor alone (no
// texture, no KHR_materials_emissive_strength): it was dropped without a word.
TEST(GltfContent, EmissiveFactorIsNamed) {
    TempDir dir;
    MeshData box = makeBox({0.5f, 0.5f, 0.5f});
    Doc d;
    d.node({{"name", "Lamp"},
            {"mesh", d.mesh({{"POSITION", d.vec3(box.positions)}, {"NORMAL", d.vec3(box.normals)}},
                            d.indices(box.indices))}});
    d.j["materials"][0]["emissiveFactor"] = {1, 0.5, 0};
    Diagnostics diag;
    load(d.write(dir / "e.gltf"), diag);
    EXPECT_TRUE(diag.contains(
        "emissiveFactor is not used (HBToon has no emission term): material 'Toon' (1, 0.5, 0)"))
        << allMessages(diag);
    d.j["materials"][0]["emissiveFactor"] = {0, 0, 0};
    Diagnostics dark;
    load(d.write(dir / "d.gltf"), dark);
    EXPECT_FALSE(dark.contains("emissiveFactor")) << allMessages(dark);
    // With an emissive texture the factor is its multiplier: one line, the texture's.
    d.j["materials"][0]["emissiveFactor"] = {1, 1, 1};
    d.j["materials"][0]["emissiveTexture"] = {{"index", 0}};
    d.j["textures"] = json::array({{{"source", 0}}});
    d.j["images"] = json::array({{{"uri", "glow.png"}}});
    Diagnostics textured;
    load(d.write(dir / "t.gltf"), textured);
    EXPECT_TRUE(textured.contains("material 'Toon' (emissive)")) << allMessages(textured);
    EXPECT_FALSE(textured.contains("emissiveFactor")) << allMessages(textured);
}
