#include "toonkit/image/image.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "toonkit/image/oiio_module.h"
#include "toonkit/image/png_io.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

namespace {

// PNG is known by its signature, not its name; anything else goes to the OpenImageIO module.
bool fileIsPng(const std::string& path) {
    unsigned char signature[8];
    std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
    return file && std::fread(signature, 1, sizeof signature, file.get()) == sizeof signature &&
           hasPngSignature(signature, sizeof signature);
}

// A path readImage() can open, or the one-line reason it cannot.
void requireImageFile(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
    if (std::filesystem::is_directory(path, ec)) fail(path, "is a folder, not an image");
}

}  // namespace

Image readImage(const std::string& path) {
    requireImageFile(path);
    return fileIsPng(path) ? readPng(path) : readImageWithOiio(path);
}

Image readImageFromMemory(const unsigned char* data, size_t size, const std::string& name) {
    return hasPngSignature(data, size) ? readPng(data, size, name)
                                       : readImageWithOiio(data, size, name);
}

DecodedImage readImageKeeping8Bit(const std::string& path) {
    requireImageFile(path);
    if (fileIsPng(path)) return readPngKeeping8Bit(path);
    return {{}, readImageWithOiio(path)};
}

DecodedImage readImageFromMemoryKeeping8Bit(const unsigned char* data, size_t size,
                                            const std::string& name) {
    if (hasPngSignature(data, size)) return readPngKeeping8Bit(data, size, name);
    return {{}, readImageWithOiio(data, size, name)};
}

bool isSupportedOutputImage(const std::string& path) {
    std::string ext = fileExtensionLower(path);
    return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".exr";
}

void writeImage(const std::string& path, const Image& image, ThreadPool* pool) {
    std::string ext = fileExtensionLower(path);
    if (!isSupportedOutputImage(path))
        fail(path, "unsupported output format '" + ext + "' (use .png, .exr or .tif)");
    writeFileAtomically(path, [&](const std::string& tmp) {
        if (ext == ".png") {
            NoInitVector<uint8_t> bytes(image.rgba.size());
            for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = quantize8(image.rgba[i]);
            writePng(path, tmp, image.width, image.height, bytes.data(), pool);
        } else {
            // The numbers are the model's own (Unity's Gamma colour space): no transfer
            // function.
            writeImageWithOiio(path, tmp, image.width, image.height,
                               ext == ".exr" ? kToonkitOiioFloat : kToonkitOiioUint16,
                               kToonkitOiioFloat, image.rgba.data());
        }
    });
}

void writeImage(const std::string& path, const Image8& image, ThreadPool* pool) {
    const std::string ext = fileExtensionLower(path);
    if (ext != ".png") fail(path, "8-bit images are written as .png only, not '" + ext + "'");
    writeFileAtomically(path, [&](const std::string& tmp) {
        writePng(path, tmp, image.width, image.height, image.rgba.data(), pool);
    });
}

}  // namespace toonkit
