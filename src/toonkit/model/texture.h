#pragma once
// HBToon's albedo texture (`_MainTex`): decoded texels and the one sampler every toonkit
// render uses (docs/hbtoon-model.md, "Beyond the seed: albedo texture"): texel values as stored
// (no sRGB decoding), RGB only, bilinear between texel centres ((i + 0.5) / width), wrap per
// axis, no mipmaps.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct Texture {
    int width = 0, height = 0;
    std::vector<float> rgb;  // 3 floats per texel, rows top to bottom (glTF's v = 0 on top)
    // The same texels as bytes (r, g, b, unused), when every value is exactly q × (1/255)
    // (an 8-bit image: what PNG and OpenImageIO make of its bytes): the batch sampler reads
    // these, a quarter of the memory, and gets the same floats back. Empty otherwise.
    std::vector<uint8_t> rgbx8;
    const float* at(int x, int y) const { return &rgb[(static_cast<size_t>(y) * width + x) * 3]; }
};

// Texel index i (any integer) to one of 0 … n-1, as OpenGL wraps the two texels of a
// bilinear lookup.
inline int wrapTexel(int i, int n, TextureWrap w) {
    switch (w) {
        case TextureWrap::ClampToEdge:
            return i < 0 ? 0 : (i >= n ? n - 1 : i);
        case TextureWrap::MirroredRepeat: {
            int m = i % (2 * n);
            if (m < 0) m += 2 * n;
            return m < n ? m : 2 * n - 1 - m;
        }
        case TextureWrap::Repeat:
            break;
    }
    int m = i % n;
    return m < 0 ? m + n : m;
}

// The model's bilinear mix of four texel values, x first: every sampler uses this order.
inline float bilinear(float p00, float p10, float p01, float p11, float ax, float ay) {
    const float top = p00 + (p10 - p00) * ax;
    const float bottom = p01 + (p11 - p01) * ax;
    return top + (bottom - top) * ay;
}

// The texture at uv (glTF convention, after textureFromMeshUv()).
inline glm::vec3 sampleTexture(const Texture& t, TextureWrap wrapS, TextureWrap wrapT,
                               glm::vec2 uv) {
    // A coordinate far outside any texture would overflow int: only its place in the
    // period matters for repeat and mirror, and clamp sends it to an edge anyway.
    const float x = std::clamp(uv.x, -1e6f, 1e6f) * t.width - 0.5f;
    const float y = std::clamp(uv.y, -1e6f, 1e6f) * t.height - 0.5f;
    const float fx = std::floor(x), fy = std::floor(y);
    const float ax = x - fx, ay = y - fy;
    const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
    const int i0 = wrapTexel(x0, t.width, wrapS), i1 = wrapTexel(x0 + 1, t.width, wrapS);
    const int j0 = wrapTexel(y0, t.height, wrapT), j1 = wrapTexel(y0 + 1, t.height, wrapT);
    const float *p00 = t.at(i0, j0), *p10 = t.at(i1, j0), *p01 = t.at(i0, j1), *p11 = t.at(i1, j1);
    glm::vec3 out;
    for (int c = 0; c < 3; ++c) out[c] = bilinear(p00[c], p10[c], p01[c], p11[c], ax, ay);
    return out;
}

// sampleTexture() at `count` points (u[i], v[i]), into r, g, b: the same bits, in phases the
// compiler vectorizes (coordinates and weights, then the lerps) around the texel reads. Texel
// indices inside the image need no wrapping, which is most of them.
void sampleTextureBatch(const Texture& t, TextureWrap wrapS, TextureWrap wrapT, int count,
                        const float* u, const float* v, float* r, float* g, float* b);

// Decodes each image once, and keeps it for as long as frames ask for it: a renderer that
// draws several frames (validate, --time sequences, benchmarks) decodes each image once. A
// file is known by its path and is decoded again when its size or time of change differ; an
// embedded image by its bytes (compared whole on a match of MIME type, size and hash). A
// missing or unreadable image is an error naming the file and who referenced it.
class TextureCache {
  public:
    const Texture& get(const TextureRef& ref, const Scene& scene);
    // The texture get() would return without decoding, if it is kept and its image has not
    // changed (marked used, as get() does); else null.
    const Texture* kept(const TextureRef& ref, const Scene& scene);
    // Ends a frame: the images it did not ask for are dropped.
    void endFrame();
    size_t decodes() const { return decodes_; }  // images decoded so far

    struct FileStamp {
        uintmax_t size = 0;  // 0: not read
        int64_t time = 0;    // of the last change
        bool operator==(const FileStamp&) const = default;
    };

  private:
    // Where get() looks an image up, and what tells whether its kept texture is current.
    struct Key {
        std::string key;
        FileStamp stamp;                    // a file's
        const SceneImage* image = nullptr;  // an embedded image
    };
    static Key keyOf(const TextureRef& ref, const Scene& scene);
    const Texture* find(const Key& k);
    struct Entry {
        std::unique_ptr<Texture> texture;
        std::string bytes;  // an embedded image's
        FileStamp file;     // a file's, when decoded
        bool used = true;
    };
    std::map<std::string, Entry> textures_;
    std::vector<std::unique_ptr<Texture>> retired_;  // replaced while this frame used them
    size_t decodes_ = 0;
};

// The uv set a textured mesh samples: its TEXCOORD_n, or (0, 0) per vertex where the mesh
// has no such set (the model's albedo is then the texel at uv (0, 0) everywhere).
std::vector<glm::vec2> meshTextureUv(const MeshInstance& mesh, const TextureRef& tex);
// The same without a copy: the TEXCOORD_n set, or empty where it stands for (0, 0).
std::span<const glm::vec2> meshTextureUvSet(const MeshInstance& mesh, const TextureRef& tex);

// The file extension of an embedded image's MIME type (".png", ".jpg", …), "" when unknown.
std::string imageExtensionOfMime(const std::string& mimeType);

// The texels of an image file as stored (RGB; grey expands; alpha dropped).
Texture decodeTexture(const std::string& path);
// An embedded image (its encoded bytes); `name` for messages, `mimeType` picks the decoder.
Texture decodeTexture(const std::string& bytes, const std::string& mimeType,
                      const std::string& name);

}  // namespace toonkit
