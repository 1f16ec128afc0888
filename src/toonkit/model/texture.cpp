#include "toonkit/model/texture.h"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstring>

#include "toonkit/image/image.h"
#include "toonkit/util/error.h"

namespace toonkit {

namespace {

Texture fromImage(const Image& image) {
    Texture t;
    t.width = image.width;
    t.height = image.height;
    t.rgb.resize(static_cast<size_t>(t.width) * t.height * 3);
    const size_t n = static_cast<size_t>(t.width) * t.height;
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) t.rgb[i * 3 + c] = image.rgba[i * 4 + c];
    t.rgbx8.resize(n * 4, 0);
    for (size_t i = 0; i < n * 3; ++i) {
        const float f = t.rgb[i];
        const long q = std::lrint(f * 255.0f);
        if (q < 0 || q > 255 || static_cast<float>(q) * (1.0f / 255.0f) != f) {
            t.rgbx8.clear();
            break;
        }
        t.rgbx8[i / 3 * 4 + i % 3] = static_cast<uint8_t>(q);
    }
    return t;
}

}  // namespace

std::vector<glm::vec2> meshTextureUv(const MeshInstance& mesh, const TextureRef& tex) {
    if (tex.texCoord >= 0 && size_t(tex.texCoord) < mesh.texcoords.size() &&
        mesh.texcoords[tex.texCoord].size() == mesh.objectPositions.size())
        return mesh.texcoords[tex.texCoord];
    return std::vector<glm::vec2>(mesh.objectPositions.size(), glm::vec2(0));
}

std::string imageExtensionOfMime(const std::string& mimeType) {
    if (mimeType == "image/png") return ".png";
    if (mimeType == "image/jpeg") return ".jpg";
    if (mimeType == "image/webp") return ".webp";
    if (mimeType == "image/ktx2") return ".ktx2";
    return "";
}

Texture decodeTexture(const std::string& path) { return fromImage(readImage(path)); }

Texture decodeTexture(const std::string& bytes, const std::string& mimeType,
                      const std::string& name) {
    try {
        // The name's extension tells a non-PNG decoder the format.
        return fromImage(readImageFromMemory(reinterpret_cast<const unsigned char*>(bytes.data()),
                                             bytes.size(), name + imageExtensionOfMime(mimeType)));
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

namespace {

#if defined(__SSE2__)
// bilinear() of four texels a channel per lane (r, g, b, and a fourth lane not kept).
inline void mixLanes(__m128 p00, __m128 p10, __m128 p01, __m128 p11, float ax, float ay, float& r,
                     float& g, float& b) {
    const __m128 wx = _mm_set1_ps(ax), wy = _mm_set1_ps(ay);
    const __m128 top = _mm_add_ps(p00, _mm_mul_ps(_mm_sub_ps(p10, p00), wx));
    const __m128 bottom = _mm_add_ps(p01, _mm_mul_ps(_mm_sub_ps(p11, p01), wx));
    alignas(16) float out[4];
    _mm_store_ps(out, _mm_add_ps(top, _mm_mul_ps(_mm_sub_ps(bottom, top), wy)));
    r = out[0];
    g = out[1];
    b = out[2];
}
#endif

// bilinear() of four texels of 3 floats; `last` is the last place a 4-float load may start.
inline void mixTexels(const float* p00, const float* p10, const float* p01, const float* p11,
                      float ax, float ay, const float* last, float& r, float& g, float& b) {
#if defined(__SSE2__)
    if (last && p00 <= last && p10 <= last && p01 <= last && p11 <= last)
        return mixLanes(_mm_loadu_ps(p00), _mm_loadu_ps(p10), _mm_loadu_ps(p01), _mm_loadu_ps(p11),
                        ax, ay, r, g, b);
#else
    (void)last;
#endif
    r = bilinear(p00[0], p10[0], p01[0], p11[0], ax, ay);
    g = bilinear(p00[1], p10[1], p01[1], p11[1], ax, ay);
    b = bilinear(p00[2], p10[2], p01[2], p11[2], ax, ay);
}

// The same from 8-bit texels: each byte q is the float q × (1/255) (Texture::rgbx8).
inline void mixTexels8(const uint8_t* p00, const uint8_t* p10, const uint8_t* p01,
                       const uint8_t* p11, float ax, float ay, float& r, float& g, float& b) {
#if defined(__SSE4_1__)
    const __m128 scale = _mm_set1_ps(1.0f / 255.0f);
    auto load = [&](const uint8_t* p) {
        int32_t v;
        std::memcpy(&v, p, 4);
        return _mm_mul_ps(_mm_cvtepi32_ps(_mm_cvtepu8_epi32(_mm_cvtsi32_si128(v))), scale);
    };
    mixLanes(load(p00), load(p10), load(p01), load(p11), ax, ay, r, g, b);
#else
    auto f = [](uint8_t q) { return static_cast<float>(q) * (1.0f / 255.0f); };
    auto mix = [&](int k) { return bilinear(f(p00[k]), f(p10[k]), f(p01[k]), f(p11[k]), ax, ay); };
    r = mix(0);
    g = mix(1);
    b = mix(2);
#endif
}

}  // namespace

void sampleTextureBatch(const Texture& t, TextureWrap wrapS, TextureWrap wrapT, int count,
                        const float* __restrict u, const float* __restrict v, float* __restrict r,
                        float* __restrict g, float* __restrict b) {
    constexpr int kChunk = 64;
    const float W = static_cast<float>(t.width), H = static_cast<float>(t.height);
    const uint8_t* bytes = t.rgbx8.empty() ? nullptr : t.rgbx8.data();
    // The last place a 4-float load of a texel may start (one float past it is read).
    const float* last = t.rgb.size() >= 4 ? t.rgb.data() + t.rgb.size() - 4 : nullptr;
    for (int first = 0; first < count; first += kChunk) {
        const int n = std::min(kChunk, count - first);
        float ax[kChunk], ay[kChunk];
        int x0[kChunk], y0[kChunk];
        // Phase 1, vectorized: texel coordinates, their floors and the bilinear weights.
        for (int i = 0; i < n; ++i) {
            const float x = std::clamp(u[first + i], -1e6f, 1e6f) * W - 0.5f;
            const float y = std::clamp(v[first + i], -1e6f, 1e6f) * H - 0.5f;
            const float fx = std::floor(x), fy = std::floor(y);
            ax[i] = x - fx;
            ay[i] = y - fy;
            x0[i] = static_cast<int>(fx);
            y0[i] = static_cast<int>(fy);
        }
        // Phase 2, per point: the four texels, wrapped only when a neighbour falls outside
        // the image, mixed as sampleTexture() does, a channel per SSE lane (r, g, b and a
        // fourth lane that is not kept).
        for (int i = 0; i < n; ++i) {
            int i0 = x0[i], i1 = x0[i] + 1, j0 = y0[i], j1 = y0[i] + 1;
            if (static_cast<unsigned>(i0) >= static_cast<unsigned>(t.width - 1)) {
                i0 = wrapTexel(x0[i], t.width, wrapS);
                i1 = wrapTexel(x0[i] + 1, t.width, wrapS);
            }
            if (static_cast<unsigned>(j0) >= static_cast<unsigned>(t.height - 1)) {
                j0 = wrapTexel(y0[i], t.height, wrapT);
                j1 = wrapTexel(y0[i] + 1, t.height, wrapT);
            }
            if (bytes)
                mixTexels8(bytes + (static_cast<size_t>(j0) * t.width + i0) * 4,
                           bytes + (static_cast<size_t>(j0) * t.width + i1) * 4,
                           bytes + (static_cast<size_t>(j1) * t.width + i0) * 4,
                           bytes + (static_cast<size_t>(j1) * t.width + i1) * 4, ax[i], ay[i],
                           r[first + i], g[first + i], b[first + i]);
            else
                mixTexels(t.at(i0, j0), t.at(i1, j0), t.at(i0, j1), t.at(i1, j1), ax[i], ay[i],
                          last, r[first + i], g[first + i], b[first + i]);
        }
    }
}

}  // namespace toonkit
