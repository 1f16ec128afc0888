#include "toonkit/model/texture.h"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string_view>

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

// The same texels from an 8-bit image's bytes, with no float image between: fromImage() of
// the bytes × 1/255 gives these floats and these bytes back (every value is exact).
Texture fromBytes(const Image8& image) {
    Texture t;
    t.width = image.width;
    t.height = image.height;
    const size_t n = static_cast<size_t>(t.width) * t.height;
    t.rgb.resize(n * 3);
    t.rgbx8.resize(n * 4);
    const uint8_t* __restrict in = image.rgba.data();
    float* __restrict rgb = t.rgb.data();
    uint8_t* __restrict bytes = t.rgbx8.data();
    for (size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = float(in[i * 4 + c]) * (1.0f / 255.0f);
        for (int c = 0; c < 4; ++c) bytes[i * 4 + c] = c < 3 ? in[i * 4 + c] : 0;
    }
    return t;
}

Texture fromDecoded(const DecodedImage& d) {
    return d.bytes.width > 0 ? fromBytes(d.bytes) : fromImage(d.floats);
}

}  // namespace

std::span<const glm::vec2> meshTextureUvSet(const MeshInstance& mesh, const TextureRef& tex) {
    if (tex.texCoord >= 0 && size_t(tex.texCoord) < mesh.texcoords.size() &&
        mesh.texcoords[tex.texCoord].size() == mesh.objectPositions.size())
        return mesh.texcoords[tex.texCoord];
    return {};
}

std::vector<glm::vec2> meshTextureUv(const MeshInstance& mesh, const TextureRef& tex) {
    const std::span<const glm::vec2> set = meshTextureUvSet(mesh, tex);
    if (!set.empty()) return {set.begin(), set.end()};
    return std::vector<glm::vec2>(mesh.objectPositions.size(), glm::vec2(0));
}

std::string imageExtensionOfMime(const std::string& mimeType) {
    if (mimeType == "image/png") return ".png";
    if (mimeType == "image/jpeg") return ".jpg";
    if (mimeType == "image/webp") return ".webp";
    if (mimeType == "image/ktx2") return ".ktx2";
    return "";
}

Texture decodeTexture(const std::string& path) { return fromDecoded(readImageKeeping8Bit(path)); }

Texture decodeTexture(const std::string& bytes, const std::string& mimeType,
                      const std::string& name) {
    try {
        // The name's extension tells a non-PNG decoder the format.
        return fromDecoded(
            readImageFromMemoryKeeping8Bit(reinterpret_cast<const unsigned char*>(bytes.data()),
                                           bytes.size(), name + imageExtensionOfMime(mimeType)));
    } catch (const Error& e) {
        throw Error(name + ": cannot decode the embedded image (" + mimeType + ")");
    }
}

namespace {

// A file's size and time of change, or zeros when it cannot be read (decoding then says why).
TextureCache::FileStamp fileStamp(const std::string& path) {
    std::error_code e1, e2;
    const uintmax_t size = std::filesystem::file_size(path, e1);
    const auto time = std::filesystem::last_write_time(path, e2);
    if (e1 || e2) return {};
    return {size, static_cast<int64_t>(time.time_since_epoch().count())};
}

}  // namespace

TextureCache::Key TextureCache::keyOf(const TextureRef& ref, const Scene& scene) {
    Key k;
    if (ref.path.empty()) {
        if (ref.gltfImage < 0 || ref.gltfImage >= static_cast<int>(scene.images.size()))
            throw Error("no image " + std::to_string(ref.gltfImage) + " in " + scene.path +
                        " (the texture of " + ref.referencedBy + ")");
        k.image = &scene.images[ref.gltfImage];
        k.key = "#" + k.image->mimeType + " " + std::to_string(k.image->bytes.size()) + " " +
                std::to_string(std::hash<std::string_view>{}(k.image->bytes));
    } else {
        k.key = ref.path;
        k.stamp = fileStamp(ref.path);
    }
    return k;
}

// The kept texture of `k` if its image is unchanged (marked used); else null, and a kept
// texture of an image that changed is dropped.
const Texture* TextureCache::find(const Key& k) {
    auto it = textures_.find(k.key);
    if (it == textures_.end()) return nullptr;
    Entry& e = it->second;
    const bool same = k.image ? e.bytes == k.image->bytes : k.stamp.size != 0 && e.file == k.stamp;
    if (!same) {
        // Another slot of this frame may hold it (same file, changed since): it lives on
        // until the frame ends.
        if (e.used) retired_.push_back(std::move(e.texture));
        textures_.erase(it);
        return nullptr;
    }
    e.used = true;
    return e.texture.get();
}

const Texture* TextureCache::kept(const TextureRef& ref, const Scene& scene) {
    return find(keyOf(ref, scene));
}

const Texture& TextureCache::get(const TextureRef& ref, const Scene& scene) {
    const Key k = keyOf(ref, scene);
    if (const Texture* t = find(k)) return *t;
    const bool embedded = k.image != nullptr;
    const SceneImage* image = k.image;
    const std::string& key = k.key;
    const FileStamp& stamp = k.stamp;
    auto texture = std::make_unique<Texture>();
    try {
        if (!embedded) {
            *texture = decodeTexture(ref.path);
        } else {
            if (image->bytes.empty()) throw Error(scene.path + ": " + image->name + " has no data");
            *texture =
                decodeTexture(image->bytes, image->mimeType, scene.path + ": " + image->name);
        }
    } catch (const Error& e) {
        throw Error(std::string(e.what()) + " (the texture of " + ref.referencedBy + ")");
    }
    ++decodes_;
    if (texture->width <= 0 || texture->height <= 0)
        throw Error((embedded ? scene.path + ": " + image->name : ref.path) +
                    ": the texture has no texels (the texture of " + ref.referencedBy + ")");
    Entry entry;
    entry.texture = std::move(texture);
    if (embedded) entry.bytes = image->bytes;
    entry.file = stamp;
    return *textures_.insert_or_assign(key, std::move(entry)).first->second.texture;
}

void TextureCache::endFrame() {
    retired_.clear();
    std::erase_if(textures_, [](const auto& kv) { return !kv.second.used; });
    for (auto& [key, e] : textures_) e.used = false;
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

namespace {

// wrapTexel() of texels i and i + 1 for `count` points: the common wraps branch-free, Repeat
// with a double division that vectorizes (a double holds every quotient exactly) instead of
// an integer one per texel, the mirrored wrap as wrapTexel() does it.
void wrapPairs(const int* i, int count, int n, TextureWrap w, int* lo, int* hi) {
    switch (w) {
        case TextureWrap::ClampToEdge:
            for (int k = 0; k < count; ++k) {
                lo[k] = std::clamp(i[k], 0, n - 1);
                hi[k] = std::clamp(i[k] + 1, 0, n - 1);
            }
            return;
        case TextureWrap::Repeat: {
            if ((n & (n - 1)) == 0) {  // a power of two: the floored remainder is a mask
                for (int k = 0; k < count; ++k) {
                    lo[k] = i[k] & (n - 1);
                    hi[k] = (i[k] + 1) & (n - 1);
                }
                return;
            }
            const double dn = n;
            for (int k = 0; k < count; ++k) {
                int m = i[k] - n * static_cast<int>(std::floor(i[k] / dn));
                m = m < 0 ? m + n : (m >= n ? m - n : m);
                lo[k] = m;
                hi[k] = m + 1 == n ? 0 : m + 1;
            }
            return;
        }
        case TextureWrap::MirroredRepeat:
            break;
    }
    for (int k = 0; k < count; ++k) {
        lo[k] = wrapTexel(i[k], n, w);
        hi[k] = wrapTexel(i[k] + 1, n, w);
    }
}

#if defined(__AVX2__)
// mixTexels8() for eight points at once: the same float operations lane by lane.
void mixTexels8x8(const uint8_t* bytes, int width, const int* i0, const int* i1, const int* j0,
                  const int* j1, const float* ax, const float* ay, float* r, float* g, float* b) {
    const __m256i W = _mm256_set1_epi32(width);
    const __m256i x0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(i0)),
                  x1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(i1));
    const __m256i row0 = _mm256_mullo_epi32(
                      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j0)), W),
                  row1 = _mm256_mullo_epi32(
                      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j1)), W);
    const int* base = reinterpret_cast<const int*>(bytes);
    const __m256i t00 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row0, x0), 4),
                  t10 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row0, x1), 4),
                  t01 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row1, x0), 4),
                  t11 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row1, x1), 4);
    const __m256 wx = _mm256_loadu_ps(ax), wy = _mm256_loadu_ps(ay);
    const __m256 scale = _mm256_set1_ps(1.0f / 255.0f);
    const __m256i mask = _mm256_set1_epi32(0xff);
    float* out[3] = {r, g, b};
    for (int c = 0; c < 3; ++c) {
        auto channel = [&](__m256i t) {
            const __m256i q = _mm256_and_si256(_mm256_srli_epi32(t, 8 * c), mask);
            return _mm256_mul_ps(_mm256_cvtepi32_ps(q), scale);
        };
        const __m256 p00 = channel(t00), p10 = channel(t10), p01 = channel(t01), p11 = channel(t11);
        const __m256 top = _mm256_add_ps(p00, _mm256_mul_ps(_mm256_sub_ps(p10, p00), wx));
        const __m256 bottom = _mm256_add_ps(p01, _mm256_mul_ps(_mm256_sub_ps(p11, p01), wx));
        _mm256_storeu_ps(out[c], _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), wy)));
    }
}
#endif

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
        // Phase 2: the four texels' columns and rows, wrapped.
        int i0[kChunk], i1[kChunk], j0[kChunk], j1[kChunk];
        wrapPairs(x0, n, t.width, wrapS, i0, i1);
        wrapPairs(y0, n, t.height, wrapT, j0, j1);
        // Phase 3: the texels mixed as sampleTexture() does (eight points at a time from
        // 8-bit texels where AVX2 is built in, else a channel per SSE lane).
        int i = 0;
#if defined(__AVX2__)
        if (bytes)
            for (; i + 8 <= n; i += 8)
                mixTexels8x8(bytes, t.width, i0 + i, i1 + i, j0 + i, j1 + i, ax + i, ay + i,
                             r + first + i, g + first + i, b + first + i);
#endif
        for (; i < n; ++i) {
            if (bytes)
                mixTexels8(bytes + (static_cast<size_t>(j0[i]) * t.width + i0[i]) * 4,
                           bytes + (static_cast<size_t>(j0[i]) * t.width + i1[i]) * 4,
                           bytes + (static_cast<size_t>(j1[i]) * t.width + i0[i]) * 4,
                           bytes + (static_cast<size_t>(j1[i]) * t.width + i1[i]) * 4, ax[i], ay[i],
                           r[first + i], g[first + i], b[first + i]);
            else
                mixTexels(t.at(i0[i], j0[i]), t.at(i1[i], j0[i]), t.at(i0[i], j1[i]),
                          t.at(i1[i], j1[i]), ax[i], ay[i], last, r[first + i], g[first + i],
                          b[first + i]);
        }
    }
}

}  // namespace toonkit
