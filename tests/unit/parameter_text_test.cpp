// The exporters' parameter lists are generated from the one C++ table (hbtoonParams()).
#include "toonkit/export/parameter_text.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_paths.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/export/templates.h"
#include "toonkit/material/material.h"

using namespace toonkit;

namespace {
bool surface(const ParamInfo& p) { return p.group == ParamInfo::Group::Surface; }
}  // namespace

// pov_templates/hbtoon.inc is usable on its own, so it holds the generated block too; this
// keeps it the same as the table. TOONKIT_UPDATE_GOLDEN=1 rewrites it (then look at the diff).
TEST(ParameterText, PovTemplateHoldsWhatTheTableGenerates) {
    const std::string path = sourcePath("pov_templates/hbtoon.inc");
    const std::string generated = povMacrosInclude();
    if (const char* u = std::getenv("TOONKIT_UPDATE_GOLDEN"); u && std::string(u) == "1") {
        std::ofstream(path, std::ios::binary) << generated;
        GTEST_SKIP() << "rewrote " << path;
    }
    EXPECT_EQ(readFile(path), generated)
        << path
        << "'s parameter block is not what src/toonkit/material/material.cpp's table generates; "
        << "rebuild and run TOONKIT_UPDATE_GOLDEN=1 ctest -R ParameterText";
}

TEST(ParameterText, PovDefaultsAndClampsComeFromTheTable) {
    const std::string inc = povMacrosInclude();
    for (const ParamInfo& p : hbtoonParams()) {
        const std::string var = "HBToon" + std::string(p.unityName);
        EXPECT_EQ(inc.find("#declare " + var + " = ") != std::string::npos, surface(p)) << var;
        if (!surface(p) || p.kind != ParamInfo::Kind::Float) continue;
        std::ostringstream clamp;
        clamp << "#macro HBToon__Clamp" << p.unityName << "(X) min(max(X, " << p.minValue << "), "
              << p.maxValue << ") #end";
        EXPECT_NE(inc.find(clamp.str()), std::string::npos) << clamp.str();
        EXPECT_NE(inc.find("HBToon__Clamp" + std::string(p.unityName) + "(" +
                           std::string(p.unityName + 1) + ")"),
                  std::string::npos)
            << "HBToon_TextureFlat clamps " << p.unityName;
    }
    EXPECT_EQ(inc.find("min(max(ShadowThreshold"), std::string::npos) << "no clamp kept by hand";
}

TEST(ParameterText, PovDefaultsAreTheMaterialDefaults) {
    const std::string inc = povMacrosInclude();
    EXPECT_NE(inc.find("#declare HBToon_AmbientColor = <0.5, 0.5, 0.5>;"), std::string::npos);
    EXPECT_NE(inc.find("#declare HBToon_ShadowSmoothness = 0.01;"), std::string::npos);
    EXPECT_NE(inc.find("#declare HBToon_EnableCastShadows = 1;"), std::string::npos);
    EXPECT_NE(inc.find("#declare HBToon_EnableRimlight = 0;"), std::string::npos);
}

TEST(ParameterText, BlenderGroupInputsAreTheSurfaceParametersInOrder) {
    const auto rows = nlohmann::json::parse(blenderParameterRows());
    size_t i = 0;
    const Material defaults;
    for (const ParamInfo& p : hbtoonParams()) {
        if (!surface(p)) continue;
        ASSERT_LT(i, rows.size());
        const auto& r = rows[i++];
        EXPECT_EQ(r[0], p.unityName);
        EXPECT_EQ(r[3].get<float>(), p.minValue) << p.unityName;
        EXPECT_EQ(r[4].get<float>(), p.maxValue) << p.unityName;
        if (p.kind == ParamInfo::Kind::Color) {
            EXPECT_EQ(r[1], "color");
            EXPECT_EQ(r[2][0].get<float>(), (defaults.*p.colorMember).r) << p.unityName;
        } else if (p.kind == ParamInfo::Kind::Float) {
            EXPECT_EQ(r[1], "float");
            EXPECT_EQ(r[2].get<float>(), defaults.*p.floatMember) << p.unityName;
        } else {
            EXPECT_EQ(r[1], "toggle");
            EXPECT_EQ(r[2].get<float>(), (defaults.*p.toggleMember) ? 1.0f : 0.0f) << p.unityName;
        }
    }
    EXPECT_EQ(i, rows.size());
}

TEST(ParameterText, BlenderScriptCarriesTheParametersInItsData) {
    std::ostringstream out;
    writeBlenderLibrary(out, {Material{}});
    const std::string script = out.str();
    const std::string b64 = "TOONKIT_DATA_BASE64 = \"";
    const size_t at = script.find(b64);
    ASSERT_NE(at, std::string::npos);
    const std::string encoded =
        script.substr(at + b64.size(), script.find('"', at + b64.size()) - at - b64.size());
    // base64 decoding, enough for a test.
    static const std::string abc =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string decoded;
    int bits = 0, value = 0;
    for (char c : encoded) {
        if (c == '=') break;
        value = value << 6 | static_cast<int>(abc.find(c));
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            decoded += static_cast<char>((value >> bits) & 0xff);
        }
    }
    const auto data = nlohmann::json::parse(decoded);
    EXPECT_EQ(data["parameters"], nlohmann::json::parse(blenderParameterRows()));
    EXPECT_NE(
        exportTemplate("blender_scripts/hbtoon_blender.py").find("TOONKIT_DATA[\"parameters\"]"),
        std::string::npos);
    EXPECT_EQ(exportTemplate("blender_scripts/hbtoon_blender.py").find("(\"_Color\", \"color\""),
              std::string::npos)
        << "no parameter list kept by hand in the template";
}
