#include "toonkit/model/texture.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>

#include "toonkit/image/image.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

namespace {

Texture fromImage(const Image& image) {
    Texture t;
    t.width = image.width;
    t.height = image.height;
    t.rgb.resize(static_cast<size_t>(t.width) * t.height * 3);
    for (size_t i = 0, n = static_cast<size_t>(t.width) * t.height; i < n; ++i)
        for (int c = 0; c < 3; ++c) t.rgb[i * 3 + c] = image.rgba[i * 4 + c];
    return t;
}

std::string extensionFor(const std::string& mimeType) {
    if (mimeType == "image/jpeg") return ".jpg";
    if (mimeType == "image/webp") return ".webp";
    if (mimeType == "image/ktx2") return ".ktx2";
    return ".png";
}

}  // namespace

Texture decodeTexture(const std::string& path) { return fromImage(readImage(path)); }

Texture decodeTexture(const std::string& bytes, const std::string& mimeType,
                      const std::string& name) {
    // The image layer reads files: the bytes go through a private temporary file.
    static std::atomic<unsigned> counter{0};
    namespace fs = std::filesystem;
    const fs::path tmp =
        fs::temp_directory_path() / ("toonkit-texture-" + std::to_string(::getpid()) + "-" +
                                     std::to_string(counter++) + extensionFor(mimeType));
    struct Remove {
        fs::path p;
        ~Remove() {
            std::error_code ec;
            fs::remove(p, ec);
        }
    } remove{tmp};
    writeTextFileAtomically(tmp.string(), bytes);
    try {
        return fromImage(readImage(tmp.string()));
    } catch (const Error& e) {
        throw Error(name + ": cannot decode the embedded image (" + mimeType + ")");
    }
}

const Texture& TextureCache::get(const TextureRef& ref, const Scene& scene) {
    const bool embedded = ref.path.empty();
    const std::string key = embedded ? "#gltf image " + std::to_string(ref.gltfImage) : ref.path;
    auto it = textures_.find(key);
    if (it != textures_.end()) return *it->second;
    auto texture = std::make_unique<Texture>();
    try {
        if (!embedded) {
            *texture = decodeTexture(ref.path);
        } else {
            if (ref.gltfImage < 0 || ref.gltfImage >= static_cast<int>(scene.images.size()))
                throw Error("no image " + std::to_string(ref.gltfImage) + " in " + scene.path);
            const SceneImage& image = scene.images[ref.gltfImage];
            if (image.bytes.empty()) throw Error(scene.path + ": " + image.name + " has no data");
            *texture = decodeTexture(image.bytes, image.mimeType, scene.path + ": " + image.name);
        }
    } catch (const Error& e) {
        throw Error(std::string(e.what()) + " (the texture of " + ref.referencedBy + ")");
    }
    if (texture->width <= 0 || texture->height <= 0)
        throw Error(key + ": the texture has no texels (the texture of " + ref.referencedBy + ")");
    return *textures_.emplace(key, std::move(texture)).first->second;
}

}  // namespace toonkit
