#include "toonkit/export/texture_files.h"

#include <filesystem>

#include "toonkit/image/image.h"
#include "toonkit/model/texture.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"

namespace fs = std::filesystem;

namespace toonkit {

namespace {

// The image_map keyword POV-Ray 3.7 reads each extension with; Blender reads all of them.
std::string povTypeOf(const std::string& ext) {
    if (ext == ".png") return "png";
    if (ext == ".jpg" || ext == ".jpeg") return "jpeg";
    if (ext == ".tga") return "tga";
    if (ext == ".tif" || ext == ".tiff") return "tiff";
    if (ext == ".exr") return "exr";
    if (ext == ".hdr") return "hdr";
    if (ext == ".ppm") return "ppm";
    if (ext == ".bmp") return "bmp";
    return "";
}

ExportedTexture plannedFile(const Scene& s, const TextureRef& t, const std::string& stem,
                            size_t k) {
    ExportedTexture e;
    e.referencedBy = t.referencedBy;
    std::string ext;
    if (t.path.empty() && t.gltfImage >= 0 && size_t(t.gltfImage) < s.images.size()) {
        const SceneImage& img = s.images[t.gltfImage];
        if (img.bytes.empty())
            e.sourcePath = img.path;
        else
            e.sceneImage = t.gltfImage;
        ext = img.bytes.empty() ? fileExtensionLower(img.path) : imageExtensionOfMime(img.mimeType);
    } else {
        e.sourcePath = t.path;
        ext = fileExtensionLower(t.path);
    }
    e.povType = povTypeOf(ext);
    e.convert = e.povType.empty();
    if (e.convert) {
        ext = ".png";
        e.povType = "png";
    }
    e.file = fileNameStem(stem, 60) + "_tex" + std::to_string(k) + ext;
    return e;
}

}  // namespace

std::string povImageType(const std::string& path) { return povTypeOf(fileExtensionLower(path)); }

namespace {

std::string sourceKey(const Scene& s, const TextureRef& t) {
    if (t.path.empty() && t.gltfImage >= 0 && size_t(t.gltfImage) < s.images.size())
        return s.images[t.gltfImage].bytes.empty() ? "file:" + s.images[t.gltfImage].path
                                                   : "image:" + std::to_string(t.gltfImage);
    return "file:" + t.path;
}

}  // namespace

TexturePlan planTextures(const Scene& s, const std::vector<Material>& materials,
                         const std::string& stem) {
    TexturePlan plan;
    std::vector<std::string> keys;
    for (const Material& m : materials) {
        if (!m.mainTex || (m.mainTex->path.empty() && m.mainTex->gltfImage < 0)) {
            plan.byMaterial.push_back(-1);
            continue;
        }
        const std::string key = sourceKey(s, *m.mainTex);
        size_t k = 0;
        while (k < keys.size() && keys[k] != key) ++k;
        if (k == keys.size()) {
            keys.push_back(key);
            plan.files.push_back(plannedFile(s, *m.mainTex, stem, k));
        }
        plan.byMaterial.push_back(static_cast<int>(k));
    }
    return plan;
}

void writeTextureFiles(const TexturePlan& plan, const Scene& s, const std::string& dir) {
    for (const ExportedTexture& t : plan.files) {
        const std::string target = (fs::path(dir) / t.file).string();
        const std::string who = t.referencedBy.empty() ? "" : " (" + t.referencedBy + ")";
        std::string source = t.sourcePath;
        if (t.sceneImage >= 0) {
            const SceneImage& img = s.images[t.sceneImage];
            if (t.convert)
                writeImage(
                    target,
                    readImageFromMemory(
                        reinterpret_cast<const unsigned char*>(img.bytes.data()), img.bytes.size(),
                        s.path + ": " + img.name + imageExtensionOfMime(img.mimeType)));
            else
                writeTextFileAtomically(target, img.bytes);
            continue;
        }
        std::error_code ec;
        if (!fs::is_regular_file(source, ec))
            throw Error(source + ": texture file not found" + who);
        if (t.convert) {
            writeImage(target, readImage(source));
            continue;
        }
        writeFileAtomically(target, [&](const std::string& tmp) {
            if (!fs::copy_file(source, tmp, fs::copy_options::overwrite_existing, ec))
                throw Error(source + ": cannot copy the texture" + who + ": " + ec.message());
        });
    }
}

}  // namespace toonkit
