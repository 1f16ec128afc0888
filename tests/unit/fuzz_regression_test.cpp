// Every input the fuzzers found a problem with (tests/data/fuzz_regressions/<target>/) is
// replayed here through the same entry points: each must load or be refused with a
// toonkit::Error, nothing else.
#include <gtest/gtest.h>

#include <filesystem>

#include "test_paths.h"
#include "toonkit/material/io.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/fileutil.h"

using namespace toonkit;
namespace fs = std::filesystem;

namespace {
std::vector<fs::path> inputs(const std::string& target) {
    std::vector<fs::path> out;
    fs::path dir = testData("fuzz_regressions/" + target);
    if (fs::is_directory(dir))
        for (const auto& e : fs::directory_iterator(dir))
            if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
    return out;
}
template <typename F>
void replay(const std::string& target, F&& f) {
    for (const auto& p : inputs(target)) {
        std::string bytes = readTextFile(p.string());
        Diagnostics diag;
        try {
            f(bytes, diag);
        } catch (const Error&) {
        } catch (const std::exception& e) {
            ADD_FAILURE() << p << ": escaped as " << e.what();
        }
    }
}
}  // namespace

TEST(FuzzRegressions, UnityMat) {
    replay("fuzz_unity_mat",
           [](const std::string& b, Diagnostics& d) { parseUnityMat(b, "regression.mat", d); });
}
TEST(FuzzRegressions, JsonMaterial) {
    replay("fuzz_json_material", [](const std::string& b, Diagnostics& d) {
        parseJsonMaterials(b, "regression.json", d);
    });
}
TEST(FuzzRegressions, Gltf) {
    replay("fuzz_gltf", [](const std::string& b, Diagnostics& d) {
        if (b.empty()) return;
        bool binary = b[0] & 1;
        Scene s = loadGltfSceneFromMemory(b.substr(1), "regression", "/nonexistent", binary, {}, d);
        bindMaterials(s, {}, d);
    });
}
