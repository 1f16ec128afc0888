#include "toonkit/image/oiio_module.h"

#include <dlfcn.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <vector>

#include "toonkit/image/image.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

namespace {

constexpr const char* kModuleName = "libtoonkit_oiio.so";

std::vector<std::string> moduleCandidates() {
    if (const char* chosen = std::getenv("TOONKIT_OIIO_MODULE"); chosen && *chosen) return {chosen};
    std::vector<std::string> paths;
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        paths.push_back((exe.parent_path() / kModuleName).string());
        paths.push_back((exe.parent_path() / "../lib/toonkit" / kModuleName).string());
    }
#ifdef TOONKIT_OIIO_MODULE_BUILD_PATH
    paths.push_back(TOONKIT_OIIO_MODULE_BUILD_PATH);
#endif
    return paths;
}

struct LoadedModule {
    const ToonkitOiioApi* api = nullptr;
    std::string why;  // when api is null
};

LoadedModule loadModule() {
    LoadedModule loaded;
    std::string tried;
    for (const std::string& path : moduleCandidates()) {
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) {
            tried += (tried.empty() ? "" : ", ") + path;
            continue;
        }
        void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            loaded.why = std::string("cannot load ") + path + ": " + dlerror();
            return loaded;
        }
        auto entry = reinterpret_cast<ToonkitOiioApiFunction>(dlsym(handle, "toonkit_oiio_api"));
        const ToonkitOiioApi* api = entry ? entry() : nullptr;
        if (!api || api->version != kToonkitOiioApiVersion) {
            loaded.why = path + " is not a toonkit OpenImageIO module of this version";
            return loaded;
        }
        loaded.api = api;
        return loaded;
    }
    loaded.why = std::string(kModuleName) + " not found (looked for " + tried + ")";
    return loaded;
}

// Pixels of any channel count as toonkit's RGBA: grey and RGB gain alpha 1, non-finite
// values read as 0.
Image toRgba(const ToonkitOiioPixels& pixels) {
    std::unique_ptr<float, decltype(&std::free)> owned(pixels.data, &std::free);
    const int nc = pixels.channels;
    Image img(pixels.width, pixels.height);
    for (size_t i = 0, n = static_cast<size_t>(pixels.width) * pixels.height; i < n; ++i) {
        const float* s = &pixels.data[i * nc];
        float* d = &img.rgba[i * 4];
        if (nc >= 3) {
            d[0] = s[0];
            d[1] = s[1];
            d[2] = s[2];
            d[3] = nc >= 4 ? s[3] : 1.0f;
        } else {
            d[0] = d[1] = d[2] = s[0];
            d[3] = nc == 2 ? s[1] : 1.0f;
        }
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(d[c])) d[c] = 0;
    }
    return img;
}

std::string formatOf(const std::string& name) {
    std::string ext = fileExtensionLower(name);
    if (ext.empty()) return "non-PNG";
    std::string format = ext.substr(1);
    for (auto& c : format) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return format;
}

}  // namespace

const ToonkitOiioApi& oiioModule(const std::string& file, const std::string& format) {
    static const LoadedModule loaded = loadModule();
    if (!loaded.api)
        fail(file, format + " images need toonkit's OpenImageIO module: " + loaded.why);
    return *loaded.api;
}

Image readImageWithOiio(const std::string& path) {
    const ToonkitOiioApi& api = oiioModule(path, formatOf(path));
    ToonkitOiioPixels pixels{};
    char error[512];
    if (api.readFile(path.c_str(), &pixels, error, sizeof error) != 0) fail(path, error);
    return toRgba(pixels);
}

Image readImageWithOiio(const unsigned char* data, size_t size, const std::string& name) {
    const ToonkitOiioApi& api = oiioModule(name, formatOf(name));
    ToonkitOiioPixels pixels{};
    char error[512];
    if (api.readMemory(data, size, name.c_str(), &pixels, error, sizeof error) != 0)
        fail(name, error);
    return toRgba(pixels);
}

void writeImageWithOiio(const std::string& path, const std::string& tmp, int width, int height,
                        ToonkitOiioType fileType, ToonkitOiioType pixelType, const void* pixels) {
    const ToonkitOiioApi& api = oiioModule(path, formatOf(path));
    char error[512];
    if (api.write(tmp.c_str(), width, height, fileType, pixelType, pixels, error, sizeof error) !=
        0)
        fail(path, error);
}

}  // namespace toonkit
