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
