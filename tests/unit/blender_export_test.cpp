// The Blender exporter's script, read from the stream it writes to.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "blender_script_data.h"
#include "test_paths.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;
using nlohmann::json;

namespace {

json scriptData(const std::string& text) { return blenderScriptData(text); }

struct Script {
    std::string text;
    json data;
};

Script exportScript(const std::function<void(Material&)>& edit = {}) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6), makePlane(2)};
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}, {0, 1, 0}},
               {"Ground", 1, "Ground", {0.3f, 0.6f, 0.3f, 1}}};
    d.camera = GltfDoc::CameraNode{{0, 1, 5}, {0, 1, 0}, 0.6f, 0.1f, 20.0f};
    d.light = GltfDoc::LightNode{glm::normalize(glm::vec3(1, 2, 1)), {1, 0.9f, 0.8f}, 1.5f};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(s, {}, diag);
    if (edit)
        for (auto& m : mats) edit(m);
    std::ostringstream out;
    BlenderExportOptions o;
    o.width = 200;
    o.height = 100;
    writeBlenderScene(out, s, mats, o);
    Script sc;
    sc.text = out.str();
    sc.data = scriptData(sc.text);
    return sc;
}

}  // namespace

TEST(BlenderExport, ScriptIsDataThenTheTemplate) {
    Script s = exportScript();
    EXPECT_EQ(s.data["kind"], "scene");
    EXPECT_NE(s.text.find("def hbtoon_group():"), std::string::npos);
    EXPECT_NE(s.text.find("GROUP_NAME = \"HBToon\""), std::string::npos);
    EXPECT_NE(s.text.find("if __name__ == \"__main__\":"), std::string::npos);
    EXPECT_LT(s.text.find("TOONKIT_DATA"), s.text.find("import bpy"));
}

TEST(BlenderExport, CameraAndSizeAreToonkits) {
    Script s = exportScript();
    EXPECT_EQ(s.data["width"], 200);
    EXPECT_EQ(s.data["height"], 100);
    EXPECT_NEAR(s.data["camera"]["yfov"].get<double>(), 0.6, 1e-6);
    EXPECT_NEAR(s.data["camera"]["znear"].get<double>(), 0.1, 1e-6);
    EXPECT_NEAR(s.data["camera"]["matrix"][13].get<double>(), 1.0, 1e-5);  // translation y
    EXPECT_NEAR(s.data["camera"]["matrix"][14].get<double>(), 5.0, 1e-5);
}

TEST(BlenderExport, LightDirectionAndColourTimesIntensity) {
    Script s = exportScript();
    glm::vec3 L = glm::normalize(glm::vec3(1, 2, 1));
    for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(s.data["light"]["direction"][i].get<double>(), L[i], 1e-5);
    EXPECT_NEAR(s.data["light"]["color"][1].get<double>(), 0.9 * 1.5, 1e-5);
}

TEST(BlenderExport, MeshesKeepTheirExactNormals) {
    Script s = exportScript();
    ASSERT_EQ(s.data["objects"].size(), 2u);
    const json& ball = s.data["objects"][0];
    EXPECT_EQ(ball["positions"].size(), ball["normals"].size());
    EXPECT_EQ(ball["indices"].size() % 3, 0u);
    for (size_t i = 0; i + 2 < ball["normals"].size(); i += 3) {
        double x = ball["normals"][i], y = ball["normals"][i + 1], z = ball["normals"][i + 2];
        EXPECT_NEAR(x * x + y * y + z * z, 1.0, 1e-5);
    }
}

TEST(BlenderExport, EveryParameterUnderItsUnityName) {
    Script s = exportScript([](Material& m) {
        m.shadowThreshold = 0.3f;
        m.specularIntensity = 9;
        m.enableRim = true;
    });
    const json& props = s.data["materials"][0]["properties"];
    for (const auto& p : hbtoonParams()) EXPECT_TRUE(props.contains(p.unityName)) << p.unityName;
    EXPECT_NEAR(props["_ShadowThreshold"].get<double>(), 0.3, 1e-6);
    EXPECT_NEAR(props["_SpecularIntensity"].get<double>(), 9, 1e-6);
    EXPECT_EQ(props["_EnableRimlight"], 1.0);
    EXPECT_EQ(s.data["materials"][0]["name"], "Ball");
    // The group declares every surface input the data names (its "parameters", from the table).
    std::vector<std::string> inputs;
    for (const auto& row : s.data["parameters"]) inputs.push_back(row[0]);
    for (const auto& p : hbtoonParams())
        if (p.group == ParamInfo::Group::Surface)
            EXPECT_NE(std::find(inputs.begin(), inputs.end(), p.unityName), inputs.end())
                << p.unityName;
}

TEST(BlenderExport, OutlineHullIsLiveForObjectAndWorldWidths) {
    EXPECT_FALSE(exportScript().data["objects"][0].contains("hull"));
    Script s = exportScript([](Material& m) {
        m.enableOutline = true;
        m.outlineSize = 0.05f;
        m.outlineColor = {0.1f, 0.2f, 0.3f, 1};
        m.outlineSpace = OutlineSpace::World;
        m.outlineNormals = OutlineNormals::Smooth;
    });
    const json& hull = s.data["objects"][0]["hull"];
    EXPECT_TRUE(hull["live"].get<bool>());
    EXPECT_FALSE(hull.contains("positions")) << "a live hull is built by the modifier, not baked";
    EXPECT_EQ(hull["space"], "world");
    EXPECT_EQ(hull["normals"], "smooth");
    EXPECT_NEAR(hull["size"].get<double>(), 0.05, 1e-6);
    EXPECT_NEAR(hull["color"][2].get<double>(), 0.3, 1e-6);
    EXPECT_NE(s.text.find("OUTLINE_GROUP_NAME = \"HBToon Outline\""), std::string::npos);
    EXPECT_NE(s.text.find("mat.shadow_method = \"NONE\""), std::string::npos);
    EXPECT_NE(s.text.find("use_backface_culling = True"), std::string::npos);
}

TEST(BlenderExport, ScreenWidthOrDepthOffsetHullIsBakedForTheCamera) {
    for (auto edit : {std::function<void(Material&)>(
                          [](Material& m) { m.outlineSpace = OutlineSpace::Screen; }),
                      std::function<void(Material&)>([](Material& m) { m.depthOffset = 0.05f; })}) {
        Script s = exportScript([&](Material& m) {
            m.enableOutline = true;
            m.outlineSize = 0.02f;
            edit(m);
        });
        const json& hull = s.data["objects"][0]["hull"];
        EXPECT_FALSE(hull["live"].get<bool>());
        EXPECT_EQ(hull["positions"].size(), s.data["objects"][0]["positions"].size());
        EXPECT_NE(hull["description"].get<std::string>().find("baked"), std::string::npos);
    }
}

TEST(BlenderExport, ColourManagementWritesTheModelsNumbers) {
    Script s = exportScript();
    EXPECT_NE(s.text.find("view_transform = \"Raw\""), std::string::npos);
    EXPECT_NE(s.text.find("dither_intensity = 0"), std::string::npos);
    EXPECT_NE(s.text.find("BLENDER_EEVEE"), std::string::npos);
}

// Issue 13: a name that would end a Python string or comment stays data. Everything before the
// template is comment lines and the one data line, in printable ASCII.
TEST(BlenderExport, HostileNamesStayData) {
    const std::string hostile =
        "Box'''+__import__('os').system('touch pwned')+r'''\n__import__('os')\r#\u2028\"\"\"\\";
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6)};
    d.nodes = {{hostile, 0, hostile + "mat", {0.8f, 0.4f, 0.2f, 1}}};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene s = loadGltfScene(dir / "s.gltf", {}, diag);
    s.path = "scene\n__import__('os').system('touch pwned')\n.gltf";
    auto mats = bindMaterials(s, {}, diag);
    std::ostringstream out;
    writeBlenderScene(out, s, mats, {});
    const std::string text = out.str();
    const std::string prologue = text.substr(0, text.find("# hbtoon_blender.py"));
    std::istringstream lines(prologue);
    int dataLines = 0;
    for (std::string line; std::getline(lines, line);) {
        for (char c : line)
            ASSERT_TRUE(c >= 0x20 && c < 0x7F) << "byte " << int(c) << " in: " << line;
        if (line.empty() || line[0] == '#') continue;
        // Checked by hand: std::regex recurses per character and overflows the stack on a
        // long line under AddressSanitizer.
        const std::string open = "TOONKIT_DATA_BASE64 = \"";
        EXPECT_EQ(line.rfind(open, 0), 0u) << line.substr(0, 80);
        EXPECT_EQ(line.back(), '"');
        EXPECT_EQ(line.substr(open.size(), line.size() - open.size() - 1)
                      .find_first_not_of(
                          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/="),
                  std::string::npos);
        ++dataLines;
    }
    EXPECT_EQ(dataLines, 1);
    json data = scriptData(text);
    EXPECT_EQ(data["objects"][0]["name"], hostile);
    EXPECT_EQ(data["materials"][0]["name"], hostile + "mat");
    EXPECT_EQ(data["source"], s.path);
}

// --- issue #16: albedo textures ------------------------------------------------------------
namespace {

// exportScript's scene with uv sets on the ball and a _MainTex on its material.
Script texturedScript(TextureWrap s, TextureWrap t, int texCoord = 1) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6), makePlane(2)};
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}, {0, 1, 0}},
               {"Ground", 1, "Ground", {0.3f, 0.6f, 0.3f, 1}}};
    d.camera = GltfDoc::CameraNode{{0, 1, 5}, {0, 1, 0}, 0.6f, 0.1f, 20.0f};
    d.light = GltfDoc::LightNode{glm::vec3(0, 1, 0)};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene sc = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(sc, {}, diag);
    MeshInstance& ball = sc.meshes[0];
    ball.texcoords.assign(2, {});
    for (size_t v = 0; v < ball.objectPositions.size(); ++v) {
        ball.texcoords[0].push_back({0.5f, 0.25f * v});
        ball.texcoords[1].push_back({0.125f * v, 0.75f});
    }
    TextureRef tex;
    tex.path = "/in/checker.png";
    tex.texCoord = texCoord;
    tex.wrapS = s;
    tex.wrapT = t;
    tex.scale = {2, 4};
    tex.offset = {0.5f, 0.25f};
    tex.referencedBy = "ball.json: _MainTex";
    mats[ball.materialSlot].mainTex = tex;
    std::ostringstream out;
    BlenderExportOptions o;
    o.textureStem = "my scene";
    writeBlenderScene(out, sc, mats, o);
    Script script;
    script.text = out.str();
    script.data = scriptData(script.text);
    return script;
}

}  // namespace

TEST(BlenderExport, UvSetsInGltfConventionPerVertex) {
    Script s = texturedScript(TextureWrap::Repeat, TextureWrap::Repeat);
    const json& uvs = s.data["objects"][0]["uvs"];
    ASSERT_EQ(uvs.size(), 2u);
    const size_t n = s.data["objects"][0]["positions"].size() / 3;
    ASSERT_EQ(uvs[1].size(), 2 * n);
    EXPECT_FLOAT_EQ(uvs[1][2].get<float>(), 0.125f);  // vertex 1's u
    EXPECT_FLOAT_EQ(uvs[1][3].get<float>(), 0.75f);   // its v, glTF's: the script turns it
    EXPECT_FLOAT_EQ(uvs[0][3].get<float>(), 0.25f);
    EXPECT_TRUE(s.data["objects"][1]["uvs"].empty()) << "the ground has no uv set";
    EXPECT_NE(s.text.find("mesh.uv_layers.new(name=\"TEXCOORD_%d\" % n)"), std::string::npos);
    EXPECT_NE(s.text.find("loops[2 * k + 1] = 1.0 - flat[2 * i + 1]"), std::string::npos)
        << "Blender's V is 1 - glTF's, per face corner";
}

TEST(BlenderExport, AlbedoNamesTheImageUvMapTransformAndWraps) {
    Script s = texturedScript(TextureWrap::ClampToEdge, TextureWrap::MirroredRepeat);
    const json& a = s.data["materials"][0]["albedo"];
    EXPECT_EQ(a["image"], "my_scene_tex0.png") << "the copy beside the script";
    EXPECT_EQ(a["uv_map"], "TEXCOORD_1");
    // textureFromMeshUv's columns: s = 2u + 0.5, t = 4v + (1 - 4 - 0.25).
    const std::vector<float> m = a["matrix"].get<std::vector<float>>();
    const std::vector<float> want = {2, 0, 0, 4, 0.5f, -3.25f};
    ASSERT_EQ(m.size(), 6u);
    for (int i = 0; i < 6; ++i) EXPECT_FLOAT_EQ(m[i], want[i]) << i;
    EXPECT_EQ(a["wrap"], json::array({"clamp", "mirror"}));
    EXPECT_FALSE(s.data["materials"][1].contains("albedo")) << "the ground is untextured";
}

TEST(BlenderExport, MissingUvSetIsWrittenAsZeros) {
    Script s = texturedScript(TextureWrap::Repeat, TextureWrap::Repeat, 3);
    const json& uvs = s.data["objects"][0]["uvs"];
    ASSERT_EQ(uvs.size(), 4u);
    EXPECT_TRUE(uvs[2].empty());
    ASSERT_FALSE(uvs[3].empty());
    for (const auto& x : uvs[3]) EXPECT_EQ(x.get<float>(), 0.0f);
}

TEST(BlenderExport, AlbedoNodesSampleAsTheModelDoes) {
    Script s = texturedScript(TextureWrap::Repeat, TextureWrap::Repeat);
    // The group's _MainTex input multiplies _Color in the diffuse term only.
    EXPECT_NE(s.text.find("new_input(g, \"NodeSocketColor\", \"_MainTex\", (1, 1, 1, 1)"),
              std::string::npos);
    EXPECT_NE(s.text.find("albedo = b.vmath(\"MULTIPLY\", i[\"_Color\"], i[\"_MainTex\"])"),
              std::string::npos);
    EXPECT_NE(s.text.find("lit_color = b.vmath(\"MULTIPLY\", albedo, light)"), std::string::npos);
    // Stored values (no colour transform), alpha ignored, four Closest reads at texel centres.
    EXPECT_NE(s.text.find("image.colorspace_settings.name = \"Non-Color\""), std::string::npos);
    EXPECT_NE(s.text.find("image.alpha_mode = \"NONE\""), std::string::npos);
    EXPECT_NE(s.text.find("interpolation=\"Closest\""), std::string::npos);
    EXPECT_EQ(s.text.find("interpolation=\"Linear\""), std::string::npos)
        << "EEVEE mipmaps Linear lookups";
    EXPECT_NE(s.text.find("b.math(\"SUBTRACT\", b.math(\"MULTIPLY\", s, float(width)), 0.5)"),
              std::string::npos)
        << "texel centres at (i + 0.5) / width";
    // Texel-index wraps: repeat and mirror modulo n and 2n, clamp into [0, n - 1].
    EXPECT_NE(s.text.find("float(2 * n if mode == \"mirror\" else n)"), std::string::npos);
    EXPECT_NE(s.text.find("b.math(\"SUBTRACT\", 2.0 * n - 1.0, w.outputs[0])"), std::string::npos);
    EXPECT_NE(s.text.find("b.math(\"MINIMUM\", b.math(\"MAXIMUM\", i, 0.0), n - 1.0)"),
              std::string::npos);
    // Packed into the .blend on --save.
    EXPECT_NE(s.text.find("image.pack()"), std::string::npos);
}

TEST(BlenderExport, TexturesAreWrittenBesideTheScript) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6)};
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}}};
    writeGltf(dir / "s.gltf", d, GltfContainer::Embedded);
    Diagnostics diag;
    Scene sc = loadGltfScene(dir / "s.gltf", {}, diag);
    auto mats = bindMaterials(sc, {}, diag);
    sc.images.push_back({"embedded", "", "image/png", "PNG bytes"});
    TextureRef tex;
    tex.gltfImage = 0;
    mats[0].mainTex = tex;
    writeBlenderSceneFile(dir / "out.py", sc, mats, {});
    EXPECT_EQ(readTextFile(dir / "out_tex0.png"), "PNG bytes");
    EXPECT_EQ(blenderScriptData(readTextFile(dir / "out.py"))["materials"][0]["albedo"]["image"],
              "out_tex0.png");
}
