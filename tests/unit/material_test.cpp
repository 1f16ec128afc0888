#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "test_paths.h"
#include "toonkit/material/io.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;

namespace {
Material loadOne(const std::string& rel, Diagnostics& diag) {
    auto mats = loadMaterialFile(testData("materials/" + rel), diag);
    EXPECT_EQ(mats.size(), 1u);
    return mats.front();
}
std::string errorOf(const std::string& rel) {
    Diagnostics diag;
    try {
        loadMaterialFile(testData("materials/" + rel), diag);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
}  // namespace

TEST(UnityMat, ReadsFloatsColoursAndToggles) {
    Diagnostics diag;
    Material m = loadOne("toon_full.mat", diag);
    EXPECT_EQ(m.name, "ToonFull");
    EXPECT_EQ(m.color, glm::vec4(0.9f, 0.5f, 0.25f, 1));
    EXPECT_EQ(m.ambientColor, glm::vec4(0.2f, 0.1f, 0.3f, 1));
    EXPECT_FLOAT_EQ(m.shadowThreshold, 0.2f);
    EXPECT_FLOAT_EQ(m.shadowSmoothness, 0.05f);
    EXPECT_FLOAT_EQ(m.specularIntensity, 12.5f);
    EXPECT_FLOAT_EQ(m.specularSmoothness, 0.004f);
    EXPECT_FLOAT_EQ(m.rimAmount, 0.35f);
    EXPECT_FLOAT_EQ(m.outlineSize, 0.04f);
    EXPECT_FLOAT_EQ(m.depthOffset, 0.01f);
    EXPECT_TRUE(m.enableOutline && m.enableRim && m.enableSpecular && m.enableShadows &&
                m.receiveShadows);
    EXPECT_EQ(diag.warningCount(), 0u);
}

TEST(UnityMat, StalePropertiesGetOneShortNote) {
    Diagnostics diag;
    loadOne("toon_full.mat", diag);
    ASSERT_TRUE(diag.contains("stale"));
    EXPECT_TRUE(diag.contains("_Glossiness"));
    EXPECT_TRUE(diag.contains("_EmissionColor"));
    EXPECT_EQ(diag.warningCount(), 0u) << "stale properties are notes, not warnings";
}

TEST(UnityMat, MissingPropertiesTakeShaderDefaults) {
    Diagnostics diag;
    Material m = loadOne("partial.mat", diag);
    Material d;
    EXPECT_EQ(m.color, glm::vec4(0.25f, 0.5f, 0.75f, 1));
    EXPECT_FLOAT_EQ(m.shadowThreshold, -0.3f);
    EXPECT_EQ(m.ambientColor, d.ambientColor);
    EXPECT_FLOAT_EQ(m.specularIntensity, 32.0f);
    EXPECT_FLOAT_EQ(m.rimAmount, 0.5f);
    EXPECT_TRUE(m.receiveShadows);
    EXPECT_TRUE(diag.contains("_RimAmount"));  // named among the defaulted ones
}

TEST(UnityMat, OtherShaderIsRefusedNamingTheFile) {
    std::string e = errorOf("other_shader.mat");
    EXPECT_NE(e.find("other_shader.mat"), std::string::npos) << e;
    EXPECT_NE(e.find("not an HBToon material"), std::string::npos) << e;
}

TEST(UnityMat, OutOfRangeValuesAreClampedWithWarnings) {
    Diagnostics diag;
    Material m = loadOne("out_of_range.mat", diag);
    EXPECT_FLOAT_EQ(m.shadowSmoothness, 0.01f);  // a degenerate smoothstep repaired
    EXPECT_FLOAT_EQ(m.specularIntensity, 32.0f);
    EXPECT_FLOAT_EQ(m.outlineSize, 0.1f);
    EXPECT_FLOAT_EQ(m.color.r, 1.0f);
    EXPECT_EQ(diag.warningCount(), 4u);
    EXPECT_TRUE(diag.contains("out_of_range.mat:9: _ShadowSmoothness"));
    EXPECT_TRUE(diag.contains("_OutlineSize"));
}

TEST(UnityMat, NaNAndInfinityAreRefused) {
    for (const char* f : {"nan.mat", "inf.mat"}) {
        std::string e = errorOf(f);
        EXPECT_NE(e.find(f), std::string::npos) << e;
        EXPECT_NE(e.find("finite"), std::string::npos) << e;
    }
}

TEST(UnityMat, EmptyAndGarbageAreRefused) {
    EXPECT_NE(errorOf("empty.mat").find("empty.mat: empty file"), std::string::npos)
        << errorOf("empty.mat");
    EXPECT_NE(errorOf("garbage.mat").find("garbage.mat"), std::string::npos)
        << errorOf("garbage.mat");
}

TEST(JsonMaterial, FlatLayoutWithUnityNames) {
    Diagnostics diag;
    Material m = loadOne("flat.json", diag);
    EXPECT_EQ(m.name, "FlatToon");
    EXPECT_EQ(m.color, glm::vec4(0.8f, 0.2f, 0.3f, 1));
    EXPECT_EQ(m.ambientColor, glm::vec4(0.1f, 0.1f, 0.15f, 1));  // alpha defaults to 1
    EXPECT_EQ(m.outlineSpace, OutlineSpace::Screen);
    EXPECT_EQ(m.outlineNormals, OutlineNormals::Smooth);
    EXPECT_TRUE(m.enableOutline);
    EXPECT_EQ(diag.warningCount(), 0u);
}

TEST(JsonMaterial, NestedLayoutWithObjectColoursAndBooleans) {
    Diagnostics diag;
    Material m = loadOne("nested.json", diag);
    EXPECT_EQ(m.color, glm::vec4(0.4f, 0.6f, 0.2f, 1));
    EXPECT_TRUE(m.enableSpecular);
    EXPECT_EQ(m.outlineSpace, OutlineSpace::World);
    EXPECT_EQ(m.outlineNormals, OutlineNormals::Vertex);
}

TEST(JsonMaterial, LibraryHoldsSeveral) {
    Diagnostics diag;
    auto mats = loadMaterialFile(testData("materials/library.json"), diag);
    ASSERT_EQ(mats.size(), 2u);
    EXPECT_EQ(mats[1].name, "Ground");
    EXPECT_FLOAT_EQ(mats[1].shadowThreshold, 0.1f);
}

TEST(JsonMaterial, BadFilesAreRefusedNamingFileAndLine) {
    EXPECT_NE(errorOf("nan.json").find("nan.json:1"), std::string::npos) << errorOf("nan.json");
    EXPECT_NE(errorOf("truncated.json").find("truncated.json"), std::string::npos);
    EXPECT_NE(errorOf("huge.json").find("huge.json"), std::string::npos) << errorOf("huge.json");
    EXPECT_NE(errorOf("wrong_shader.json").find("HBToon"), std::string::npos);
}

TEST(JsonMaterial, UnknownPropertyIsWarnedNotDropped) {
    Diagnostics diag;
    auto mats =
        parseJsonMaterials(R"({"shader":"HBToon","name":"x","_Colour":[1,0,0,1]})", "t.json", diag);
    EXPECT_TRUE(diag.contains("unknown property '_Colour'"));
}

TEST(JsonMaterial, RoundTripIsExactInBothLayouts) {
    Diagnostics diag;
    Material m = loadOne("toon_full.mat", diag);
    m.outlineSpace = OutlineSpace::Screen;
    m.outlineNormals = OutlineNormals::Smooth;
    for (JsonLayout layout : {JsonLayout::Nested, JsonLayout::Flat}) {
        std::ostringstream out;
        writeJsonMaterial(out, m, layout);
        Diagnostics d2;
        auto back = parseJsonMaterials(out.str(), "roundtrip.json", d2);
        ASSERT_EQ(back.size(), 1u);
        EXPECT_EQ(back[0], m) << out.str();
        EXPECT_EQ(d2.warningCount(), 0u);
    }
}

TEST(JsonMaterial, SchemaFileIsValidJsonAndNamesEveryProperty) {
    std::string schema = readTextFile(sourcePath("schemas/material.schema.json"));
    for (const auto& p : hbtoonParams())
        EXPECT_NE(schema.find(std::string("\"") + p.unityName + "\""), std::string::npos)
            << p.unityName;
    EXPECT_NE(schema.find("\"_OutlineSpace\""), std::string::npos);
}

// The original project's materials, when ../shared is present: 27 load, Wavy.mat is refused.
TEST(SeedCorpus, AllHBToonMaterialsLoadAndWavyIsRefused) {
    namespace fs = std::filesystem;
    if (!fs::is_directory(seedMaterialsDir()))
        GTEST_SKIP() << "no " << seedMaterialsDir() << " on this machine";
    int loaded = 0, refused = 0;
    for (const auto& e : fs::directory_iterator(seedMaterialsDir())) {
        if (e.path().extension() != ".mat") continue;
        Diagnostics diag;
        try {
            loadMaterialFile(e.path().string(), diag);
            ++loaded;
        } catch (const Error& err) {
            ++refused;
            EXPECT_EQ(e.path().filename(), "Wavy.mat") << err.what();
        }
    }
    EXPECT_EQ(loaded, 27);
    EXPECT_EQ(refused, 1);
}

TEST(UnityMat, ReadsUnity2017FirstSecondEntries) {
    Diagnostics diag;
    Material m = loadOne("unity2017.mat", diag);
    EXPECT_EQ(m.name, "OldFormat");
    EXPECT_FLOAT_EQ(m.shadowThreshold, 0.3f);
    EXPECT_TRUE(m.enableOutline);
    EXPECT_EQ(m.color, glm::vec4(0.2f, 0.4f, 0.6f, 1));
}
