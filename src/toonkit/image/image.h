#pragma once
// Images in memory (float RGBA, rows top to bottom) and their files: PNG through libpng, the
// other formats through OpenImageIO in a module loaded on first use (oiio_module.h).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "toonkit/util/noinit.h"

namespace toonkit {

class ThreadPool;

struct Image {
    struct Uninitialized {};
    int width = 0, height = 0;
    NoInitVector<float> rgba;  // 4 floats per pixel
    Image() = default;
    Image(int w, int h) : width(w), height(h), rgba(static_cast<size_t>(w) * h * 4, 0.0f) {}
    // Every pixel must be written before it is read.
    Image(int w, int h, Uninitialized)
        : width(w), height(h), rgba(static_cast<size_t>(w) * h * 4) {}
    float* at(int x, int y) { return &rgba[(static_cast<size_t>(y) * width + x) * 4]; }
    const float* at(int x, int y) const { return &rgba[(static_cast<size_t>(y) * width + x) * 4]; }
};

// 8-bit RGBA, as a PNG stores it.
struct Image8 {
    int width = 0, height = 0;
    NoInitVector<uint8_t> rgba;  // 4 bytes per pixel, uninitialised until written
    Image8() = default;
    Image8(int w, int h) : width(w), height(h), rgba(static_cast<size_t>(w) * h * 4) {}
    uint8_t* at(int x, int y) { return &rgba[(static_cast<size_t>(y) * width + x) * 4]; }
    const uint8_t* at(int x, int y) const {
        return &rgba[(static_cast<size_t>(y) * width + x) * 4];
    }
};

// The value 8-bit files store for v: round(255 · clamp(v, 0, 1)).
// Branch-free (NaN goes to 0), so that loops over it vectorize.
inline unsigned char quantize8(float v) {
    const float c = v > 0 ? (v > 1 ? 1.0f : v) : 0.0f;
    return static_cast<unsigned char>(static_cast<int>(c * 255.0f + 0.5f));
}

// Reads PNG (known by its signature) and any format OpenImageIO reads; the stored values
// scaled to 0..1, no gamma applied, grey and RGB gain alpha 1. Throws toonkit::Error naming
// the file, or naming the format and the module when a non-PNG image finds no module.
Image readImage(const std::string& path);
// The same from bytes in memory (an image embedded in a glTF buffer); `name` is used in
// errors and its extension names a non-PNG format ("texture.jpg").
Image readImageFromMemory(const unsigned char* data, size_t size, const std::string& name);

// readImage()'s image with an 8-bit PNG's samples kept as bytes: `bytes`, RGBA, grey
// replicated and alpha 255 where the file has none (readImage() gives these × 1/255); any
// other image in `floats`, as readImage() gives it. The one that is not used has width 0.
// For textures, which keep bytes: no float image between.
struct DecodedImage {
    Image8 bytes;
    Image floats;
};
DecodedImage readImageKeeping8Bit(const std::string& path);
DecodedImage readImageFromMemoryKeeping8Bit(const unsigned char* data, size_t size,
                                            const std::string& name);

// By extension: .png (8-bit RGBA), .tif/.tiff (16-bit RGBA), .exr (32-bit float RGBA).
// Written to a temporary file, then renamed. A large PNG is deflated on `pool`'s threads
// (without one, on a pool of every core).
void writeImage(const std::string& path, const Image& image, ThreadPool* pool = nullptr);
bool isSupportedOutputImage(const std::string& path);
// .png only (the one 8-bit format).
void writeImage(const std::string& path, const Image8& image, ThreadPool* pool = nullptr);

}  // namespace toonkit
