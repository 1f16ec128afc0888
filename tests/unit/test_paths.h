#pragma once
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

// Test inputs are found through paths CMake passes in, never through the working folder.
inline std::string testData(const std::string& rel) {
    return std::string(TOONKIT_TEST_DATA) + "/" + rel;
}
inline std::string sourcePath(const std::string& rel) {
    return std::string(TOONKIT_SOURCE_DIR) + "/" + rel;
}
// The original project's materials, when ../shared is beside the checkout.
inline std::string seedMaterialsDir() {
    return std::string(TOONKIT_SOURCE_DIR) + "/../shared/unity_materials";
}

// The whole file, or "" when it cannot be read (tests then fail on what they expected in it).
inline std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// A fresh temporary folder per test, removed at the end.
struct TempDir {
    std::filesystem::path path;
    TempDir() {
        char tmpl[] = "/tmp/toonkit-test-XXXXXX";
        path = mkdtemp(tmpl);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path, ec);
    }
    std::string operator/(const std::string& name) const { return (path / name).string(); }
};
