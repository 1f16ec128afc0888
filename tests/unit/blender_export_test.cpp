// The Blender exporter's script, read from the stream it writes to.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <functional>
#include <sstream>

#include "test_paths.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/scene/gltf_writer.h"

using namespace toonkit;
using nlohmann::json;

namespace {

struct Script {
    std::string text;
    json data;
};

Script exportScript(const std::function<void(Material&)>& edit = {}) {
    TempDir dir;
    GltfDoc d;
    d.meshes = {makeUvSphere(1, 10, 6), makePlane(2)};
    d.nodes = {{"Ball", 0, "Ball", {0.8f, 0.4f, 0.2f, 1}, {0, 1, 0}}, {"Ground", 1, "Ground", {0.3f, 0.6f, 0.3f, 1}}};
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
    const std::string open = "TOONKIT_DATA = r'''";
    size_t a = sc.text.find(open), b = sc.text.find("'''\n", a + open.size());
    EXPECT_NE(a, std::string::npos);
    sc.data = json::parse(sc.text.substr(a + open.size(), b - a - open.size()));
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
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(s.data["light"]["direction"][i].get<double>(), L[i], 1e-5);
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
    // The group declares every surface input the data names (TOONKIT_PARAMS, ahead of the template).
    for (const auto& p : hbtoonParams())
        if (p.group == ParamInfo::Group::Surface)
            EXPECT_NE(s.text.find(std::string("[\"") + p.unityName + "\","), std::string::npos) << p.unityName;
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
    for (auto edit : {std::function<void(Material&)>([](Material& m) { m.outlineSpace = OutlineSpace::Screen; }),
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
