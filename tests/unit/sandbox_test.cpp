// Issue 13, defence in depth: POV-Ray started by toonkit (in bubblewrap) reads only the system's
// folders and its scene's folder, writes only into its private folder, and the image still
// arrives. Skipped where bwrap is missing or cannot make namespaces.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "test_paths.h"
#include "toonkit/export/render_external.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/subprocess.h"

using namespace toonkit;

namespace {

const char* kScene = R"(#version 3.6;
camera { location <0, 0, -4> look_at 0 }
light_source { <5, 5, -5> color rgb 1 }
sphere { 0, 1 pigment { rgb 1 } }
)";

void writeScene(const std::string& path, const std::string& extra) {
    std::ofstream(path) << kScene << extra;
}

}  // namespace

TEST(PovSandbox, PlainSceneRenders) {
    if (!programOnPath("povray") || !externalRenderersSandboxed())
        GTEST_SKIP() << "povray or bwrap missing";
    TempDir dir;
    writeScene(dir / "s.pov", "");
    renderPov(dir / "s.pov", dir / "s.png", 16, 16, 60);
    EXPECT_GT(std::filesystem::file_size(dir / "s.png"), 0u);
}

TEST(PovSandbox, SceneCannotWriteBesideItself) {
    if (!programOnPath("povray") || !externalRenderersSandboxed())
        GTEST_SKIP() << "povray or bwrap missing";
    TempDir dir;
    // Debian's own povray.conf permits this write (read+write in the current folder).
    writeScene(dir / "s.pov", "#fopen F \"written.txt\" write\n#write (F, \"x\")\n#fclose F\n");
    EXPECT_THROW(renderPov(dir / "s.pov", dir / "s.png", 16, 16, 60), Error);
    EXPECT_FALSE(std::filesystem::exists(dir / "written.txt"));
    EXPECT_FALSE(std::filesystem::exists(dir / "s.png"));
}

TEST(PovSandbox, SceneCannotWriteToTmp) {
    if (!programOnPath("povray") || !externalRenderersSandboxed())
        GTEST_SKIP() << "povray or bwrap missing";
    TempDir dir, other;
    writeScene(dir / "s.pov", "#fopen F \"" + (other / "written.txt") + "\" write\n#fclose F\n");
    EXPECT_THROW(renderPov(dir / "s.pov", dir / "s.png", 16, 16, 60), Error);
    EXPECT_FALSE(std::filesystem::exists(other / "written.txt"));
}

TEST(PovSandbox, SceneCannotReadOutsideItsFolder) {
    if (!programOnPath("povray") || !externalRenderersSandboxed())
        GTEST_SKIP() << "povray or bwrap missing";
    TempDir dir, other;
    std::ofstream(other / "secret.inc") << "#declare Secret = 1;\n";
    writeScene(dir / "s.pov", "#include \"" + (other / "secret.inc") + "\"\n");
    EXPECT_THROW(renderPov(dir / "s.pov", dir / "s.png", 16, 16, 60), Error);
}

TEST(PovSandbox, SceneReadsIncludesBesideIt) {
    if (!programOnPath("povray") || !externalRenderersSandboxed())
        GTEST_SKIP() << "povray or bwrap missing";
    TempDir dir;
    std::ofstream(dir / "mine.inc") << "#declare Mine = 1;\n";
    writeScene(dir / "s.pov", "#include \"mine.inc\"\n#if (Mine != 1) #error \"wrong\" #end\n");
    renderPov(dir / "s.pov", dir / "s.png", 16, 16, 60);
    EXPECT_GT(std::filesystem::file_size(dir / "s.png"), 0u);
}

TEST(Subprocess, EnvironmentOverridesReachTheChild) {
    TempDir dir;
    ProcessResult r = runProcess({"sh", "-c", "echo \"$HOME|$TOONKIT_TEST_VAR\""}, 10, dir / "log",
                                 "", {"HOME=/nowhere", "TOONKIT_TEST_VAR=a b"});
    ASSERT_EQ(r.status, ProcessResult::Status::Ok);
    EXPECT_EQ(readTextFile(dir / "log"), "/nowhere|a b\n");
}
