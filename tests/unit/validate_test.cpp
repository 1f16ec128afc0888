// validate/ and the renderer backend table it reads (export/backends.h).
#include "toonkit/validate/validate.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_paths.h"
#include "toonkit/export/backends.h"

using namespace toonkit;
namespace fs = std::filesystem;

namespace {

struct Loaded {
    Scene scene;
    std::vector<Material> materials;
};
Loaded sphereGround() {
    Diagnostics diag;
    Loaded l;
    l.scene = loadGltfScene(sourcePath("assets/sphere_ground.gltf"), {}, diag);
    l.materials = bindMaterials(l.scene, {}, diag);
    return l;
}

// PATH without the external renderers, for the length of a test.
struct NoRenderersOnPath {
    std::string saved;
    explicit NoRenderersOnPath(const std::string& emptyDir) {
        const char* p = std::getenv("PATH");
        saved = p ? p : "";
        setenv("PATH", emptyDir.c_str(), 1);
    }
    ~NoRenderersOnPath() { setenv("PATH", saved.c_str(), 1); }
};
}  // namespace

TEST(Backends, ToonkitFirstThenEveryExporterWithItsThresholds) {
    auto backends = rendererBackends();
    ASSERT_FALSE(backends.empty());
    EXPECT_STREQ(backends.front().name, "toonkit");
    EXPECT_FALSE(backends.front().exports());
    for (const auto& b : backends.subspan(1)) {
        EXPECT_TRUE(b.exports()) << b.name;
        EXPECT_NE(b.renderCommand, nullptr) << b.name;
        EXPECT_STRNE(b.program, "") << b.name;
        EXPECT_EQ(b.exportExtension[0], '.') << b.name;
        EXPECT_STRNE(b.exportHelp, "") << b.name;
        EXPECT_NO_THROW(builtinThresholds(b.name))
            << b.name << " has no thresholds/" << b.name << ".json";
        EXPECT_EQ(findRendererBackend(b.name), &b);
    }
    EXPECT_EQ(findRendererBackend("maya"), nullptr);
    EXPECT_EQ(rendererNameList(","), "toonkit,blender,pov");
}

// The report prints the command that runs, not a shorter one (issue #14).
TEST(Backends, PovReproduceCommandIsTheCommandThatRuns) {
    const RendererBackend& pov = *findRendererBackend("pov");
    RenderCommand c =
        pov.renderCommand("/tmp/report/pov/scene.pov", "/tmp/report/pov.png", 320, 240);
    EXPECT_EQ(c.workingDir, "/tmp/report/pov");
    EXPECT_EQ(shellCommandLine(c),
              "cd /tmp/report/pov && povray +Iscene.pov +O/tmp/report/pov.png +W320 +H240 -D -A "
              "+FN8 +UA -V -GS -GR");
}

TEST(Backends, BlenderRendersTheScriptWithAPythonErrorAsFailure) {
    const RendererBackend& blender = *findRendererBackend("blender");
    RenderCommand c = blender.renderCommand("/tmp/r/scene.py", "/tmp/r/blender.png", 320, 240);
    EXPECT_EQ(shellCommandLine(c),
              "blender -b --factory-startup --disable-autoexec --python-exit-code 1 -P "
              "/tmp/r/scene.py -- -o "
              "/tmp/r/blender.png");
}

TEST(Backends, MissingRendererIsAnExternalErrorNamingIt) {
    TempDir dir;
    fs::create_directories(dir / "bin");
    Loaded l = sphereGround();
    const RendererBackend& pov = *findRendererBackend("pov");
    const std::string scene = dir / "scene.pov";
    pov.writeExport(scene, l.scene, l.materials, ExportSettings{32, 24, std::nullopt});
    EXPECT_TRUE(fs::exists(dir / "hbtoon.inc"));
    NoRenderersOnPath noPath(dir / "bin");
    try {
        renderExport(pov, scene, dir / "out.png", 32, 24, 30);
        FAIL() << "rendered without povray";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::External);
        EXPECT_NE(std::string(e.what()).find("povray is not installed"), std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out.png"));
}

TEST(Validate, ToonkitAloneRendersAndPasses) {
    TempDir dir;
    Loaded l = sphereGround();
    ValidateConfig c;
    c.scenePath = sourcePath("assets/sphere_ground.gltf");
    c.width = 32;
    c.height = 24;
    c.renderers = {"toonkit"};
    c.reportDir = dir / "report";
    std::vector<std::string> progress;
    ValidateReport rep = runValidation(c, l.scene, l.materials,
                                       [&](const std::string& s) { progress.push_back(s); });
    ASSERT_EQ(rep.results.size(), 1u);
    EXPECT_TRUE(rep.results[0].reference);
    EXPECT_TRUE(rep.passed());
    EXPECT_TRUE(fs::exists(dir / "report/toonkit.png"));
    EXPECT_FALSE(progress.empty());
    writeValidateReport(rep);
    auto j = nlohmann::json::parse(readFile(dir / "report/report.json"));
    EXPECT_EQ(j["verdict"], "PASS");
    EXPECT_EQ(j["renderers"][0]["name"], "toonkit");
}

// A renderer that cannot run fails validation, and the report says why; toonkit's render stays.
TEST(Validate, MissingRendererFailsAndTheReportSaysWhy) {
    TempDir dir;
    fs::create_directories(dir / "bin");
    Loaded l = sphereGround();
    ValidateConfig c;
    c.scenePath = sourcePath("assets/sphere_ground.gltf");
    c.width = 32;
    c.height = 24;
    c.renderers = {"toonkit", "pov"};
    c.reportDir = dir / "report";
    ValidateReport rep;
    {
        NoRenderersOnPath noPath(dir / "bin");
        rep = runValidation(c, l.scene, l.materials, [](const std::string&) {});
    }
    ASSERT_EQ(rep.results.size(), 2u);
    const RendererResult& pov = rep.results[1];
    EXPECT_EQ(pov.name, "pov");
    EXPECT_FALSE(pov.ran);
    EXPECT_NE(pov.failure.find("povray is not installed"), std::string::npos) << pov.failure;
    EXPECT_FALSE(rep.passed());
    ASSERT_EQ(pov.commands.size(), 2u);
    EXPECT_NE(pov.commands[0].find(" export pov "), std::string::npos) << pov.commands[0];
    EXPECT_NE(pov.commands[1].find("povray +Iscene.pov"), std::string::npos) << pov.commands[1];
    EXPECT_NE(pov.commands[1].find("+FN8 +UA -V -GS -GR"), std::string::npos) << pov.commands[1];
    writeValidateReport(rep);
    auto j = nlohmann::json::parse(readFile(dir / "report/report.json"));
    EXPECT_EQ(j["verdict"], "FAILURE");
    EXPECT_EQ(j["renderers"][1]["status"], "failed");
    EXPECT_NE(readFile(dir / "report/index.html").find("povray is not installed"),
              std::string::npos);
}

TEST(Validate, UnknownRendererIsAUsageError) {
    TempDir dir;
    Loaded l = sphereGround();
    ValidateConfig c;
    c.width = 32;
    c.height = 24;
    c.renderers = {"toonkit", "maya"};
    c.reportDir = dir / "report";
    try {
        runValidation(c, l.scene, l.materials, [](const std::string&) {});
        FAIL() << "accepted renderer 'maya'";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Usage);
        EXPECT_NE(
            std::string(e.what()).find("unknown renderer 'maya' (known: toonkit, blender, pov)"),
            std::string::npos)
            << e.what();
    }
}
