// The POV-Ray exporter's text, read from the stream it writes to.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <regex>
#include <sstream>

#include "test_paths.h"
#include "toonkit/export/pov_exporter.h"
#include "toonkit/export/templates.h"
#include "toonkit/model/outline.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;

namespace {

struct Exported {
    Scene scene;
    std::vector<Material> materials;
    std::string text;
};

Exported exportScene(GltfDoc doc, const std::function<void(Material&)>& edit = {}) {
    TempDir dir;
    writeGltf(dir / "s.gltf", doc, GltfContainer::Embedded);
    Exported e;
    Diagnostics diag;
    e.scene = loadGltfScene(dir / "s.gltf", {}, diag);
    e.materials = bindMaterials(e.scene, {}, diag);
    if (edit)
        for (auto& m : e.materials) edit(m);
    std::ostringstream out;
    PovExportOptions o;
    o.width = 320;
    o.height = 240;
    writePovScene(out, nullptr, e.scene, e.materials, o);
    e.text = out.str();
    return e;
}

GltfDoc sphereDoc() {
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 12, 8)};
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}, {0, 1, 0}}};
    d.camera = GltfDoc::CameraNode{{0, 1, 5}, {0, 1, 0}, 0.6f, 0.1f, 20.0f};
    d.light = GltfDoc::LightNode{glm::vec3(0, 1, 0)};
    return d;
}

size_t count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}

}  // namespace

TEST(PovExport, LegacyGammaModeAndTheMacrosInclude) {
    auto e = exportScene(sphereDoc());
    EXPECT_NE(e.text.find("#version 3.6;"), std::string::npos);
    EXPECT_FALSE(std::regex_search(e.text, std::regex("global_settings[^}]*assumed_gamma")))
        << "assumed_gamma would turn gamma correction back on";
    EXPECT_NE(e.text.find("ambient_light 1"), std::string::npos);
    EXPECT_NE(e.text.find("#include \"hbtoon.inc\""), std::string::npos);
}

TEST(PovExport, CameraHasToonkitsFieldOfViewAndAspect) {
    auto e = exportScene(sphereDoc());
    // up is unit length, right is aspect long, direction is 0.5 / tan(yfov / 2).
    std::smatch m;
    ASSERT_TRUE(
        std::regex_search(e.text, m, std::regex(R"(right <([-\d.e]+), ([-\d.e]+), ([-\d.e]+)>)")));
    EXPECT_NEAR(std::stod(m[1]), 320.0 / 240.0, 1e-5);
    ASSERT_TRUE(std::regex_search(e.text, m,
                                  std::regex(R"(direction <([-\d.e]+), ([-\d.e]+), ([-\d.e]+)>)")));
    EXPECT_NEAR(std::stod(m[3]), -0.5 / std::tan(0.3), 1e-4);
    EXPECT_NE(e.text.find("location <0, 1, 5>"), std::string::npos);
}

TEST(PovExport, ParallelWhiteLightAndLightColourInTheTexture) {
    auto e = exportScene(sphereDoc());
    EXPECT_NE(e.text.find("#declare TK_LightDir = <0, 1, 0>;"), std::string::npos);
    EXPECT_NE(e.text.find("color rgb 1 parallel point_at"), std::string::npos);
    EXPECT_EQ(count(e.text, "light_source"), 1u);
}

TEST(PovExport, MeshWithItsNormalsAndOneTexturePerObject) {
    auto e = exportScene(sphereDoc());
    const auto& mesh = e.scene.meshes[0];
    EXPECT_NE(e.text.find("vertex_vectors { " + std::to_string(mesh.objectPositions.size())),
              std::string::npos);
    EXPECT_NE(e.text.find("normal_vectors { " + std::to_string(mesh.objectPositions.size())),
              std::string::npos);
    EXPECT_NE(e.text.find("face_indices { " + std::to_string(mesh.triangleCount())),
              std::string::npos);
    EXPECT_EQ(count(e.text, "texture { HBToon_TextureAt"), 1u);
}

TEST(PovExport, MaterialParametersReachTheMacroInOrder) {
    auto e = exportScene(sphereDoc(), [](Material& m) {
        m.shadowThreshold = 0.25f;
        m.shadowSmoothness = 0.125f;
        m.enableSpecular = true;
        m.specularIntensity = 7.5f;
        m.enableRim = true;
        m.rimAmount = 0.375f;
        m.receiveShadows = false;
    });
    std::smatch m;
    ASSERT_TRUE(std::regex_search(
        e.text, m,
        std::regex(
            R"(HBToon_TextureAt(Mesh)?\(<0.8, 0.4, 0.2>, <0.5, 0.5, 0.5>, 1, 0.25, 0.125,\s+1, <1, 1, 1>, 0.001, 7.5,\s+1, <1, 1, 1>, 0.01, 0.375, 1,\s+0, TK_LightDir)")))
        << e.text.substr(e.text.find("HBToon_TextureAt"), 300);
}

// Issue #17: one half vector per object put the highlight in the wrong place from near.
TEST(PovExport, SmoothMeshGetsThePerPointHighlightSeenFromTheCamera) {
    auto e = exportScene(sphereDoc());
    EXPECT_NE(e.text.find("TK_LightDir, TK_LightColor, <0, 1, 5>) }"), std::string::npos)
        << "the camera, no half vector";
    EXPECT_EQ(count(e.text, "HBToon_TextureFlat("), 0u);
}

// Issue #17: HBToon does not renormalise interpolated normals; a coarse mesh tells POV-Ray |N|
// through uv coordinates (hbtoon.inc's HBToon__NormalLength), a dense one needs none.
TEST(PovExport, CoarseSmoothMeshCarriesItsNormalSpreadAsUV) {
    auto e = exportScene(sphereDoc());
    const auto& mesh = e.scene.meshes[0];
    ASSERT_EQ(count(e.text, "HBToon_TextureAtMesh("), 1u);
    EXPECT_NE(e.text.find("uv_vectors { " + std::to_string(3 * mesh.triangleCount())),
              std::string::npos);
    EXPECT_NE(e.text.find("uv_indices { " + std::to_string(mesh.triangleCount())),
              std::string::npos);
    EXPECT_LT(e.text.find("uv_vectors"), e.text.find("face_indices")) << "mesh2's order";
    EXPECT_GT(e.text.find("uv_indices"), e.text.find("face_indices"));
    // The first triangle's cell: U = n01 + 2^15 (n12 div 128), V = n02 + 2^15 (n12 mod 128),
    // k_ij = 1 - n_i.n_j in 1e-4 steps; corners a quarter cell inside it.
    std::smatch m;
    std::string uv = e.text.substr(e.text.find("uv_vectors"));
    ASSERT_TRUE(std::regex_search(
        uv, m,
        std::regex(R"(<(\d+)\.25, (\d+)\.25>, <(\d+)\.75, (\d+)\.25>, <(\d+)\.25, (\d+)\.75>)")));
    EXPECT_EQ(m[1], m[3]);
    EXPECT_EQ(m[1], m[5]);
    EXPECT_EQ(m[2], m[4]);
    EXPECT_EQ(m[2], m[6]);
    long long U = std::stoll(m[1]), V = std::stoll(m[2]);
    EXPECT_LT(U, 1LL << 23) << "cells stay small enough for POV-Ray's uv interpolation";
    EXPECT_LT(V, 1LL << 23);
    glm::mat3 nf = glm::inverseTranspose(glm::mat3(mesh.worldFromObject));
    auto n = [&](int c) { return glm::normalize(nf * mesh.objectNormals[mesh.indices[c]]); };
    EXPECT_NEAR((U % 32768) * 1e-4, 1 - glm::dot(n(0), n(1)), 0.5e-4);
    EXPECT_NEAR(((U / 32768) * 128 + V / 32768) * 1e-4, 1 - glm::dot(n(1), n(2)), 0.5e-4);
    EXPECT_NEAR((V % 32768) * 1e-4, 1 - glm::dot(n(0), n(2)), 0.5e-4);
    EXPECT_GT(U + V, 0);

    GltfDoc dense = sphereDoc();
    dense.meshes = {makeUvSphere(1, 800, 400)};  // neighbouring normals 0.6 degrees apart
    auto d = exportScene(dense);
    EXPECT_EQ(count(d.text, "HBToon_TextureAt("), 1u);
    EXPECT_EQ(d.text.find("uv_vectors"), std::string::npos);
}

// Vertex normals up to opposite on one triangle (FlightHelmet has them): each k_ij is read
// back within a step, and the cell stays under 2^23, where POV-Ray's uv interpolation (its
// three weights need not sum to 1) still lands in the right cell.
TEST(PovExport, NormalSpreadCellsStaySmallForOppositeNormals) {
    GltfDoc doc = sphereDoc();
    MeshData tri;
    tri.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    tri.normals = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}};  // k01 = 2, k02 = 1, k12 = 1
    tri.indices = {0, 1, 2};
    doc.meshes = {tri};
    auto e = exportScene(doc);
    ASSERT_EQ(count(e.text, "HBToon_TextureAtMesh("), 1u);
    std::smatch m;
    std::string uv = e.text.substr(e.text.find("uv_vectors"));
    ASSERT_TRUE(std::regex_search(uv, m, std::regex(R"(<(\d+)\.25, (\d+)\.25>)")));
    const long long U = std::stoll(m[1]), V = std::stoll(m[2]);
    EXPECT_LT(U, 1LL << 23);
    EXPECT_LT(V, 1LL << 23);
    EXPECT_EQ(U % 32768, 20000) << "k01 = 2";
    EXPECT_EQ(V % 32768, 10000) << "k02 = 1";
    EXPECT_EQ((U / 32768) * 128 + V / 32768, 10000) << "k12 = 1";
}

TEST(PovExport, OutlineHullOnlyWhenEnabledAndCastsNoShadow) {
    EXPECT_EQ(exportScene(sphereDoc()).text.find("_hull"), std::string::npos);
    auto e = exportScene(sphereDoc(), [](Material& m) {
        m.enableOutline = true;
        m.outlineSize = 0.05f;
        m.outlineColor = {0.1f, 0.2f, 0.3f, 1};
    });
    EXPECT_NE(e.text.find("HBToon_OutlineTexture(<0.1, 0.2, 0.3>) no_shadow"), std::string::npos);
    EXPECT_NE(e.text.find("_OutlineSpace object"), std::string::npos);
}

TEST(PovExport, HullVerticesAreInflatedAndPushedBackAlongTheCameraRay) {
    auto e = exportScene(sphereDoc(), [](Material& m) {
        m.enableOutline = true;
        m.outlineSize = 0.1f;
        m.depthOffset = 0.0f;
    });
    const MeshInstance& mesh = e.scene.meshes[0];
    glm::mat4 clip = glm::perspective(0.6f, 4.0f / 3.0f, 0.1f, 20.0f) *
                     glm::lookAt(glm::vec3(0, 1, 5), glm::vec3(0, 1, 0), glm::vec3(0, 1, 0));
    auto hull = outlineHullWorldPositions(mesh, e.materials[0], clip, 4.0f / 3.0f);
    for (size_t v = 0; v < hull.size(); ++v)
        EXPECT_NEAR(glm::distance(hull[v], glm::vec3(0, 1, 0)), 1.1f, 1e-4f) << v;
    Material pushed = e.materials[0];
    pushed.depthOffset = 0.1f;
    auto back = outlineHullWorldPositions(mesh, pushed, clip, 4.0f / 3.0f);
    glm::vec3 cam(0, 1, 5);
    for (size_t v = 0; v < hull.size(); ++v) {
        // Same pixel (same direction from the camera), farther away.
        EXPECT_GT(glm::distance(back[v], cam), glm::distance(hull[v], cam));
        EXPECT_NEAR(glm::dot(glm::normalize(back[v] - cam), glm::normalize(hull[v] - cam)), 1.0f,
                    1e-5f);
    }
}

TEST(PovExport, HullKeepsOnlyTheFacesToonkitsFrontFaceCullingDraws) {
    auto e = exportScene(sphereDoc(), [](Material& m) {
        m.enableOutline = true;
        m.outlineSize = 0.1f;
    });
    const MeshInstance& mesh = e.scene.meshes[0];
    glm::mat4 clip = glm::perspective(0.6f, 4.0f / 3.0f, 0.1f, 20.0f) *
                     glm::lookAt(glm::vec3(0, 1, 5), glm::vec3(0, 1, 0), glm::vec3(0, 1, 0));
    auto hull = outlineHullWorldPositions(mesh, e.materials[0], clip, 4.0f / 3.0f);
    size_t at = e.text.find("_hull = mesh2 {");
    ASSERT_NE(at, std::string::npos);
    size_t faces = e.text.find("face_indices { ", at);
    ASSERT_NE(faces, std::string::npos);
    std::string block = e.text.substr(faces, e.text.find('}', faces) - faces);
    std::smatch v;
    ASSERT_TRUE(std::regex_search(block, v, std::regex("face_indices \\{ ([0-9]+),")));
    const size_t n = std::stoul(v[1]);
    EXPECT_GT(n, 0u);
    EXPECT_LT(n, mesh.indices.size() / 3);  // the camera-facing half is gone
    const glm::vec3 cam(0, 1, 5);
    size_t seen = 0;
    const std::regex triple("<([0-9]+), ([0-9]+), ([0-9]+)>");
    for (auto it = std::sregex_iterator(block.begin(), block.end(), triple);
         it != std::sregex_iterator(); ++it, ++seen) {
        // Written clockwise (POV-Ray's convention): reversed, a face turned away from the camera.
        const glm::vec3 &a = hull[std::stoul((*it)[1])], &b = hull[std::stoul((*it)[3])],
                        &c = hull[std::stoul((*it)[2])];
        EXPECT_LE(glm::dot(glm::cross(b - a, c - a), cam - a), 0.0f) << seen;
    }
    EXPECT_EQ(seen, n);
}

TEST(PovExport, HardEdgedMeshIsSplitIntoFlatPartsWithTheirNormals) {
    GltfDoc d = sphereDoc();
    d.meshes = {makeBox({0.5f, 0.5f, 0.5f})};
    auto e = exportScene(d);
    EXPECT_EQ(count(e.text, "HBToon_TextureFlat("), 6u);
    EXPECT_NE(e.text.find("hard-edged: 6 flat parts"), std::string::npos);
    EXPECT_NE(e.text.find("<0, 1, 0>, <0, 1, 5>) }"), std::string::npos)
        << "the top face's normal and the camera";
}

TEST(PovExport, IncludeFollowsPovRayConventions) {
    const std::string& inc = exportTemplate("pov_templates/hbtoon.inc");
    EXPECT_NE(inc.find("#ifndef (HBToon_Inc_Temp)"), std::string::npos) << "include guard";
    EXPECT_NE(inc.find("#version HBToon_Inc_Temp;"), std::string::npos)
        << "restores the caller's version";
    EXPECT_NE(inc.find("#macro HBToon_Texture("), std::string::npos);
    EXPECT_NE(inc.find("#macro HBToon_TextureAt("), std::string::npos);
    EXPECT_NE(inc.find("#macro HBToon_TextureAtMesh("), std::string::npos);
    EXPECT_NE(inc.find("#macro HBToon()"), std::string::npos) << "named parameters";
    EXPECT_NE(inc.find("#macro HBToon_OutlineHull("), std::string::npos);
    EXPECT_EQ(inc.rfind("// hbtoon.inc", 0), 0u) << "documentation at the top";
}

// Issue 13: names from the scene land only in comments, as one line of printable ASCII, and
// identifiers keep ASCII letters and digits only.
TEST(PovExport, HostileNamesStayInComments) {
    const std::string hostile =
        "Box\n#fopen F \"pwned\" write #fclose F\r#declare X=1;\xe2\x80\xa8*/ \"\\";
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6), makeBox({0.5f, 0.5f, 0.5f})};
    d.nodes = {{hostile, 0, hostile + "m", {0.8f, 0.4f, 0.2f, 1}},
               {hostile + "2", 1, "m2", {1, 1, 1, 1}}};
    // A .mat's m_Name may be any bytes (glTF's JSON is valid UTF-8 by the time it is parsed).
    Exported e = exportScene(d, [](Material& m) {
        m.enableOutline = true;
        if (m.name == "m2") m.name = "\xff\xfe bad utf-8\n#fopen";
    });
    std::istringstream lines(e.text);
    int comments = 0;
    for (std::string line; std::getline(lines, line);) {
        for (char c : line)
            ASSERT_TRUE(c >= 0x20 && c < 0x7F) << "byte " << int(c) << " in: " << line;
        const bool payload = line.find("#fopen") != std::string::npos ||
                             line.find("#declare X") != std::string::npos;
        if (payload) EXPECT_EQ(line.rfind("//", 0), 0u) << line;
        if (payload) ++comments;
    }
    EXPECT_GE(comments, 2);  // both objects are still named in a comment
}

TEST(PovExport, MeshIncludeNameIsAPlainFileName) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 400, 200)};  // over the inline vertex limit
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}}};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(s, {}, diag);
    const std::string out = dir / "my \"scene\"\n#x.pov";
    auto written = writePovFiles(out, s, mats, {});
    ASSERT_EQ(written.size(), 3u);
    std::string scene = readTextFile(out);
    EXPECT_NE(scene.find("#include \"my__scene___x_meshes.inc\"\n"), std::string::npos)
        << scene.substr(0, 600);
}

// --- issue #16: albedo textures ------------------------------------------------------------
namespace {

// The sphere with a uv set and a _MainTex of the given wraps and transform.
Exported texturedSphere(TextureWrap s, TextureWrap t, const std::string& path = "/in/checker.png") {
    Exported e = exportScene(sphereDoc());
    for (auto& mesh : e.scene.meshes) {
        mesh.texcoords.assign(2, {});
        for (size_t v = 0; v < mesh.objectPositions.size(); ++v) {
            mesh.texcoords[0].push_back({0.25f * v, 0.5f});
            mesh.texcoords[1].push_back({0.125f, 0.75f + v});
        }
    }
    TextureRef tex;
    tex.path = path;
    tex.texCoord = 1;
    tex.wrapS = s;
    tex.wrapT = t;
    tex.scale = {2, 4};
    tex.offset = {0.5f, 0.25f};
    tex.referencedBy = "ball.json: _MainTex";
    e.materials[0].mainTex = tex;
    std::ostringstream out;
    PovExportOptions o;
    o.width = 320;
    o.height = 240;
    o.textureStem = "my scene";
    writePovScene(out, nullptr, e.scene, e.materials, o);
    e.text = out.str();
    return e;
}

}  // namespace

TEST(PovExport, TexturedMeshCarriesItsUvSetAndTheAlbedo) {
    auto e = texturedSphere(TextureWrap::ClampToEdge, TextureWrap::MirroredRepeat);
    const auto& mesh = e.scene.meshes[0];
    // TEXCOORD_1 as it is (glTF's convention; hbtoon.inc flips V), one per vertex, and mesh2
    // takes the face indices for it (no uv_indices).
    ASSERT_NE(e.text.find("uv_vectors { " + std::to_string(mesh.objectPositions.size()) +
                          ",\n    <0.125, 0.75>, <0.125, 1.75>, <0.125, 2.75>"),
              std::string::npos)
        << e.text.substr(e.text.find("uv_vectors"), 200);
    EXPECT_EQ(e.text.find("uv_indices"), std::string::npos);
    EXPECT_LT(e.text.find("uv_vectors"), e.text.find("face_indices"));
    // The copy beside the scene, a plain name, bilinear; alpha is not transparency because
    // hbtoon.inc reads the colour channels through a function.
    EXPECT_NE(e.text.find("#declare TK_Tex0 = pigment { image_map { png \"my_scene_tex0.png\" "
                          "interpolate 2 } }  // \"ball.json: _MainTex\""),
              std::string::npos);
    // textureFromMeshUv's columns: Unity's scale and offset seen from glTF's V-down uv:
    // s = 2u + 0.5, t = 4v + (1 - 4 - 0.25); clamp (1) along s, mirror (2) along t.
    EXPECT_NE(e.text.find("HBToon_SetAlbedo(TK_Tex0, <2, 0, 0>, <0, 4, 0>, <0.5, -3.25, 0>, 1, 2)\n"
                          "object { TK_Ball_0\n  texture { HBToon_TextureAt("),
              std::string::npos)
        << e.text.substr(e.text.find("HBToon_SetAlbedo"), 200);
    EXPECT_EQ(count(e.text, "HBToon_SetAlbedo("), 1u);
}

TEST(PovExport, WrapModesAreNumberedAsTheIncludeReadsThem) {
    for (auto [w, n] : {std::pair{TextureWrap::Repeat, 0},
                        {TextureWrap::ClampToEdge, 1},
                        {TextureWrap::MirroredRepeat, 2}}) {
        auto e = texturedSphere(w, TextureWrap::Repeat);
        EXPECT_NE(e.text.find(", " + std::to_string(n) + ", 0)\nobject"), std::string::npos)
            << toString(w);
    }
    const std::string& inc = exportTemplate("pov_templates/hbtoon.inc");
    EXPECT_NE(inc.find("#if (Wrap = 1)\n    function(X) { min(max(X, HBT_lo), HBT_hi) }"),
              std::string::npos)
        << "clamp to edge: to the outermost texel centres";
    EXPECT_NE(inc.find("#elseif (Wrap = 2)\n    function(X) { min(max(1 - abs(1 - (X - 2 * "
                       "floor(X / 2))), HBT_lo), HBT_hi) }"),
              std::string::npos)
        << "mirrored repeat: a triangle wave of period 2, then clamped the same way";
    EXPECT_NE(inc.find("1 - HBToon__WrapT("), std::string::npos) << "POV-Ray's V runs upward";
}

TEST(PovExport, UntexturedMeshesKeepTheirOwnUv) {
    auto e = texturedSphere(TextureWrap::Repeat, TextureWrap::Repeat);
    EXPECT_EQ(e.text.find("HBToon_TextureAtMesh"), std::string::npos)
        << "a textured mesh's uv_vectors are the texture's";
    auto plain = exportScene(sphereDoc());
    EXPECT_EQ(plain.text.find("HBToon_SetAlbedo"), std::string::npos);
    EXPECT_EQ(plain.text.find("image_map"), std::string::npos);
}

TEST(PovExport, MissingTexcoordSetSamplesUvZero) {
    Exported e = exportScene(sphereDoc());
    TextureRef tex;
    tex.path = "/in/a.png";
    tex.texCoord = 3;
    e.materials[0].mainTex = tex;
    std::ostringstream out;
    writePovScene(out, nullptr, e.scene, e.materials, {});
    const std::string text = out.str();
    const auto& mesh = e.scene.meshes[0];
    EXPECT_NE(text.find("uv_vectors { " + std::to_string(mesh.objectPositions.size()) +
                        ",\n    <0, 0>, <0, 0>"),
              std::string::npos);
}

TEST(PovExport, TextureFilesAreCopiedBesideTheSceneUnderPlainNames) {
    TempDir dir;
    Exported e = exportScene(sphereDoc());
    const std::string src = dir / "weird \"name\"\n.PNG";
    { std::ofstream(src, std::ios::binary) << "\x89PNG fake bytes"; }
    TextureRef tex;
    tex.path = src;
    e.materials[0].mainTex = tex;
    // An embedded glTF image (bytes and a mime type) for a second material.
    e.scene.images.push_back({"embedded", "", "image/jpeg", "JPEG bytes"});
    Material second = e.materials[0];
    second.mainTex->path.clear();
    second.mainTex->gltfImage = 0;
    e.materials.push_back(second);
    e.scene.meshes.push_back(e.scene.meshes[0]);
    e.scene.meshes.back().materialSlot = 1;
    auto written = writePovFiles(dir / "out.pov", e.scene, e.materials, {});
    ASSERT_EQ(written.size(), 4u);
    EXPECT_EQ(written[2], dir / "out_tex0.png");
    EXPECT_EQ(written[3], dir / "out_tex1.jpg");
    EXPECT_EQ(readTextFile(dir / "out_tex0.png"), "\x89PNG fake bytes");
    EXPECT_EQ(readTextFile(dir / "out_tex1.jpg"), "JPEG bytes");
    const std::string scene = readTextFile(dir / "out.pov");
    EXPECT_NE(scene.find("png \"out_tex0.png\""), std::string::npos);
    EXPECT_NE(scene.find("jpeg \"out_tex1.jpg\""), std::string::npos);
}

TEST(PovExport, MissingTextureFileIsAnErrorNamingItAndTheReferrer) {
    TempDir dir;
    Exported e = exportScene(sphereDoc());
    TextureRef tex;
    tex.path = dir / "gone.png";
    tex.referencedBy = "ball.mat: _MainTex";
    e.materials[0].mainTex = tex;
    try {
        writePovFiles(dir / "out.pov", e.scene, e.materials, {});
        FAIL() << "no error";
    } catch (const Error& err) {
        EXPECT_NE(std::string(err.what()).find("gone.png"), std::string::npos) << err.what();
        EXPECT_NE(std::string(err.what()).find("ball.mat: _MainTex"), std::string::npos);
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "out.pov")) << "no partial output";
}
