#include "toonkit/raster/renderer.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <utility>
#if defined(__SSE2__)
#include <immintrin.h>
#endif
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "toonkit/model/hbtoon.h"
#include "toonkit/model/hbtoon_batch.h"
#include "toonkit/model/outline.h"
#include "toonkit/model/texture.h"
#include "toonkit/util/stream_copy.h"

namespace toonkit {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

bool isMirrored(const glm::mat4& m) { return glm::determinant(glm::mat3(m)) < 0; }

std::span<const uint32_t> shadowIndicesOf(const MeshInstance& m) {
    return m.shadowIndices.empty() ? std::span<const uint32_t>(m.indices) : m.shadowIndices;
}

// World-space data of one mesh, computed once per frame.
struct MeshFrame {
    // What shading reads of a vertex, in one place: clip x, y, w, world position, world normal.
    struct ShadeVertex {
        float cx, cy, cw, p[3], n[3];
    };
    // Written for every vertex a drawn triangle reads: the main pass's projection skips those
    // that only runs proven culled read (DrawCall::runVertices).
    NoInitVector<ShadeVertex> shade;
    bool outline = false;  // drawn with an outline hull
    // The texture's uv per vertex (textureFromMeshUv() applied: affine, so interpolating
    // after it is the same), when the mesh's material has a _MainTex; written in full by the
    // vertex pass.
    NoInitVector<glm::vec2> textureUv;
};

// Vertices [first, first + count) of meshTextureUv() mapped to the texture's uv, into `out`.
void textureUvOf(const MeshInstance& mesh, const TextureRef& ref, size_t first, size_t count,
                 glm::vec2* out) {
    const glm::mat3x2 m = ref.textureFromMeshUv();
    const std::span<const glm::vec2> set = meshTextureUvSet(mesh, ref);
    for (size_t i = 0; i < count; ++i) {
        const glm::vec2 p = set.empty() ? glm::vec2(0) : set[first + i];
        out[first + i] = m[0] * p.x + m[1] * p.y + m[2];
    }
}

// Per vertex: world position, unit world normal and clip position (as worldFromObject,
// normalFromObject and clipFromObject times the glm vectors give them, in glm's order of
// operations, so the same bits the rasterizer computes for this draw), written to `out`.
// Plain loops over the block so that the compiler vectorizes them.
void transformVertices(const glm::mat4& W, const glm::mat3& N, const glm::mat4& C,
                       const glm::vec3* positions, const glm::vec3* normals, size_t count,
                       MeshFrame::ShadeVertex* out) {
    constexpr size_t kLanes = 64;
    static_assert(sizeof(MeshFrame::ShadeVertex) == 9 * sizeof(float) &&
                  sizeof(glm::vec3) == 3 * sizeof(float));
    static_assert(offsetof(MeshFrame::ShadeVertex, n) == 6 * sizeof(float));
    for (size_t first = 0; first < count; first += kLanes) {
        const size_t m = std::min(kLanes, count - first);
        float in[6][kLanes], res[9][kLanes];
        for (size_t i = 0; i < m; ++i)
            for (int k = 0; k < 3; ++k) {
                in[k][i] = positions[first + i][k];
                in[3 + k][i] = normals[first + i][k];
            }
        for (size_t i = 0; i < m; ++i) {
            const float x = in[0][i], y = in[1][i], z = in[2][i];
            res[0][i] = (C[0][0] * x + C[1][0] * y) + (C[2][0] * z + C[3][0] * 1.0f);
            res[1][i] = (C[0][1] * x + C[1][1] * y) + (C[2][1] * z + C[3][1] * 1.0f);
            res[2][i] = (C[0][3] * x + C[1][3] * y) + (C[2][3] * z + C[3][3] * 1.0f);
            res[3][i] = (W[0][0] * x + W[1][0] * y) + (W[2][0] * z + W[3][0] * 1.0f);
            res[4][i] = (W[0][1] * x + W[1][1] * y) + (W[2][1] * z + W[3][1] * 1.0f);
            res[5][i] = (W[0][2] * x + W[1][2] * y) + (W[2][2] * z + W[3][2] * 1.0f);
            const float a = in[3][i], b = in[4][i], c = in[5][i];
            const float nx = N[0][0] * a + N[1][0] * b + N[2][0] * c;
            const float ny = N[0][1] * a + N[1][1] * b + N[2][1] * c;
            const float nz = N[0][2] * a + N[1][2] * b + N[2][2] * c;
            const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
            const bool ok = len > 0;
            res[6][i] = ok ? nx / len : 0.0f;
            res[7][i] = ok ? ny / len : 0.0f;
            res[8][i] = ok ? nz / len : 1.0f;
        }
        float packed[9 * kLanes];
        for (size_t i = 0; i < m; ++i)
            for (int k = 0; k < 9; ++k) packed[9 * i + k] = res[k][i];
        streamCopy(packed, 9 * m, &out[first].cx);
    }
    streamFence();
}

// perspectiveBarycentrics() on plain floats, branch-free, so that the shading's loop over a
// batch vectorizes and the scalar function shares its arithmetic: solve
// [c0 c1 c2]_(x,y,w) · k = (ndc, 1) by Cramer's rule (cross(b, c), cross(c, a), cross(a, b)
// dotted with (ndc, 1), as glm computes them); k is proportional to the barycentrics, so the
// common determinant cancels.
inline void barycentricsLane(float ax, float ay, float aw, float bx, float by, float bw, float qx,
                             float qy, float qw, float ndcX, float ndcY, float& b0, float& b1,
                             float& b2) {
    const float k0 =
        ndcX * (by * qw - qy * bw) + ndcY * (bw * qx - qw * bx) + 1.0f * (bx * qy - qx * by);
    const float k1 =
        ndcX * (qy * aw - ay * qw) + ndcY * (qw * ax - aw * qx) + 1.0f * (qx * ay - ax * qy);
    const float k2 =
        ndcX * (ay * bw - by * aw) + ndcY * (aw * bx - bw * ax) + 1.0f * (ax * by - bx * ay);
    const float sum = k0 + k1 + k2;
    const bool ok = sum != 0;
    b0 = ok ? k0 / sum : 1.0f / 3;
    b1 = ok ? k1 / sum : 1.0f / 3;
    b2 = ok ? k2 / sum : 1.0f / 3;
}

// Where each pixel of a batch looks in the shadow map (ShadowLookup::locate()) and its depth
// there, kept until the texels are read.
struct ShadowTexels {
    int texel[kShadeBatch];  // -1: outside the map
    float depth[kShadeBatch], lit[kShadeBatch];
    bool allLit = false;  // proven lit without reading the map: texel, depth and lit unset
};

// The toon pixels of one row that share a material, gathered for shadeHBToonBatch(): the
// three vertices of each pixel's triangle, then perspective-correct interpolation. Pixels come
// in runs that share a triangle (a ground plane's run is the width of the image): a long run
// is interpolated from its three vertices as they are, the pixels between long runs from
// their vertices gathered across the batch, with the same arithmetic and so the same bits.
struct ToonRowBatch {
    // A long run: batch pixels [first, first + count) are x0, x0 + 1, … of the row, on one
    // triangle.
    struct Run {
        int x0, first, count;
        const MeshFrame::ShadeVertex* vertex[3];
    };
    static constexpr int kLongRun = 4;
    Run runs[kShadeBatch];
    int runCount = 0;
    int pixelX[kShadeBatch];
    const MeshFrame::ShadeVertex* vertex[3][kShadeBatch];     // of pixels outside long runs
    const uint32_t* triangle[kShadeBatch];                    // the pixel's three vertex indices
    const glm::vec2* textureUv[kShadeBatch];                  // its mesh's MeshFrame::textureUv
    float b0[kShadeBatch], b1[kShadeBatch], b2[kShadeBatch];  // perspective-correct barycentrics
    // The vertices' clip x, y, w, world position and normal, gathered: the ShadeVertex fields
    // in order, [field][vertex][pixel].
    alignas(32) float field[9][3][kShadeBatch];
    ShadeBatch shade;
    ShadowTexels shadowAt;

    int count() const { return shade.count; }
    int room() const { return kShadeBatch - shade.count; }
    void clear() { shade.count = runCount = 0; }

    // Both lines a vertex may straddle.
    static void prefetchVertex(const MeshFrame::ShadeVertex* v) {
        __builtin_prefetch(v);
        __builtin_prefetch(reinterpret_cast<const char*>(v) + sizeof(*v) - 1);
    }
    // Pixel x of the triangle `idx` of `mf`, outside a long run.
    void addPixel(int x, const MeshFrame& mf, const uint32_t* idx) {
        const int i = shade.count++;
        pixelX[i] = x;
        triangle[i] = idx;
        textureUv[i] = mf.textureUv.data();
        for (int k = 0; k < 3; ++k) {
            const MeshFrame::ShadeVertex* v = &mf.shade[idx[k]];
            vertex[k][i] = v;
            prefetchVertex(v);
        }
    }
#if defined(__AVX512F__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC bug 105593, as in bin_avx512.cpp
    // Pixels x … x + 15, none in a long run, of the triangles `keys` (indices into `indices`,
    // three per triangle) of `mf`, as sixteen addPixel() calls would add them (room() >= 16).
    void addSixteen(int x, const MeshFrame& mf, const uint32_t* indices, __m512i keys) {
        const int i = shade.count;
        shade.count += 16;
        _mm512_storeu_si512(
            &pixelX[i],
            _mm512_add_epi32(_mm512_set1_epi32(x), _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                                                     10, 11, 12, 13, 14, 15)));
        const __m512i at = _mm512_mullo_epi32(keys, _mm512_set1_epi32(3));
        // Pointers, eight to a register: base + element × size.
        auto pointers = [](const void* base, __m512i elements, int shift, int extra, void* out) {
            const __m512i b = _mm512_set1_epi64(reinterpret_cast<int64_t>(base));
            for (int h = 0; h < 2; ++h) {
                const __m512i e = _mm512_cvtepu32_epi64(h ? _mm512_extracti64x4_epi64(elements, 1)
                                                          : _mm512_castsi512_si256(elements));
                __m512i bytes = _mm512_slli_epi64(e, shift);
                if (extra) bytes = _mm512_add_epi64(bytes, _mm512_slli_epi64(e, extra));
                _mm512_storeu_si512(static_cast<char*>(out) + 64 * h, _mm512_add_epi64(b, bytes));
            }
        };
        pointers(indices, at, 2, 0, &triangle[i]);
        const __m512i uv = _mm512_set1_epi64(reinterpret_cast<int64_t>(mf.textureUv.data()));
        _mm512_storeu_si512(&textureUv[i], uv);
        _mm512_storeu_si512(&textureUv[i + 8], uv);
        static_assert(sizeof(MeshFrame::ShadeVertex) == 36);
        for (int k = 0; k < 3; ++k) {
            const __m512i v =
                _mm512_i32gather_epi32(_mm512_add_epi32(at, _mm512_set1_epi32(k)), indices, 4);
            pointers(mf.shade.data(), v, 5, 2, &vertex[k][i]);  // × 32 + × 4
            for (int l = 0; l < 16; ++l) prefetchVertex(vertex[k][i + l]);
        }
    }
#pragma GCC diagnostic pop
#endif
    // Pixels x0 … x0 + count - 1 of it, a long run or the last piece of one split across
    // batches (count <= room()).
    void addRun(int x0, int count, const MeshFrame& mf, const uint32_t* idx) {
        const int first = shade.count;
        runs[runCount++] = {
            x0, first, count, {&mf.shade[idx[0]], &mf.shade[idx[1]], &mf.shade[idx[2]]}};
        shade.count += count;
        for (int i = first; i < first + count; ++i) {
            pixelX[i] = x0 + (i - first);
            triangle[i] = idx;
            textureUv[i] = mf.textureUv.data();
        }
    }

    // The batch in order: gathered(i0, i1) for each stretch of pixels [i0, i1) outside the
    // long runs (maybe empty), run(r) for each long run.
    template <typename Gathered, typename RunFn>
    void walk(const Gathered& gathered, const RunFn& run) const {
        int pending = 0;  // the first pixel not visited yet
        for (int r = 0; r < runCount; ++r) {
            gathered(pending, runs[r].first);
            run(runs[r]);
            pending = runs[r].first + runs[r].count;
        }
        gathered(pending, shade.count);
    }

    void interpolate(float ndcY, int width) {
        walk([&](int i0, int i1) { interpolateGathered(i0, i1, ndcY, width); },
             [&](const Run& run) { interpolateRun(run, ndcY, width); });
    }

    // The fields of the vertices of pixels [i, end) into `field`, sixteen (AVX-512) or four
    // (SSE) pixels at a time, with whole-vertex loads and a transpose.
    void gather(int i, int end) {
#if defined(__AVX512F__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC bug 105593, as in bin_avx512.cpp
        // Sixteen pixels at a time where AVX-512 is: two vertices to a register (pixels l and
        // l + 4 of each eight), an 8 × 8 transpose in each 256-bit half, and a 128-bit lane
        // shuffle a field that puts the pixels in order.
        for (; i + 16 <= end; i += 16)
            for (int k = 0; k < 3; ++k) {
                const float* const* v = reinterpret_cast<const float* const*>(&vertex[k][i]);
                __m512 r[8];
                for (int j = 0; j < 4; ++j)
                    for (int h = 0; h < 2; ++h)
                        r[4 * h + j] = _mm512_insertf32x8(
                            _mm512_castps256_ps512(_mm256_loadu_ps(v[8 * h + j])),
                            _mm256_loadu_ps(v[8 * h + j + 4]), 1);
                __m512 u[8];
                for (int h = 0; h < 2; ++h) {
                    const __m512* q = &r[4 * h];
                    const __m512 t0 = _mm512_unpacklo_ps(q[0], q[1]),
                                 t1 = _mm512_unpackhi_ps(q[0], q[1]),
                                 t2 = _mm512_unpacklo_ps(q[2], q[3]),
                                 t3 = _mm512_unpackhi_ps(q[2], q[3]);
                    u[4 * h + 0] = _mm512_shuffle_ps(t0, t2, 0x44);
                    u[4 * h + 1] = _mm512_shuffle_ps(t0, t2, 0xee);
                    u[4 * h + 2] = _mm512_shuffle_ps(t1, t3, 0x44);
                    u[4 * h + 3] = _mm512_shuffle_ps(t1, t3, 0xee);
                }
                for (int f = 0; f < 4; ++f) {
                    _mm512_storeu_ps(&field[f][k][i], _mm512_shuffle_f32x4(u[f], u[4 + f], 0x88));
                    _mm512_storeu_ps(&field[f + 4][k][i],
                                     _mm512_shuffle_f32x4(u[f], u[4 + f], 0xdd));
                }
                for (int l = 0; l < 16; ++l) field[8][k][i + l] = v[l][8];
            }
#pragma GCC diagnostic pop
#endif
#if defined(__SSE2__)
        for (; i + 4 <= end; i += 4)
            for (int k = 0; k < 3; ++k) {
                const float* v[4];
                for (int l = 0; l < 4; ++l) v[l] = &vertex[k][i + l]->cx;
                for (int f = 0; f < 8; f += 4) {
                    __m128 r0 = _mm_loadu_ps(v[0] + f), r1 = _mm_loadu_ps(v[1] + f),
                           r2 = _mm_loadu_ps(v[2] + f), r3 = _mm_loadu_ps(v[3] + f);
                    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
                    _mm_storeu_ps(&field[f][k][i], r0);
                    _mm_storeu_ps(&field[f + 1][k][i], r1);
                    _mm_storeu_ps(&field[f + 2][k][i], r2);
                    _mm_storeu_ps(&field[f + 3][k][i], r3);
                }
                for (int l = 0; l < 4; ++l) field[8][k][i + l] = v[l][8];
            }
#endif
        for (; i < end; ++i)
            for (int k = 0; k < 3; ++k) {
                const float* v = &vertex[k][i]->cx;
                for (int f = 0; f < 9; ++f) field[f][k][i] = v[f];
            }
    }

    // Pixels [i0, i1), none in a long run: their vertices gathered first.
    void interpolateGathered(int i0, int i1, float ndcY, int width) {
        if (i0 == i1) return;
        gather(i0, i1);
        interpolatePixels(i0, i1, ndcY, width,
                          [this](int f, int k, int i) { return field[f][k][i]; });
    }

    // A long run: its triangle's vertex fields as they are, the same for every pixel.
    void interpolateRun(const Run& run, float ndcY, int width) {
        float v[9][3];
        for (int k = 0; k < 3; ++k)
            for (int f = 0; f < 9; ++f) v[f][k] = (&run.vertex[k]->cx)[f];
        interpolatePixels(run.first, run.first + run.count, ndcY, width,
                          [&v](int f, int k, int) { return v[f][k]; });
    }

    // Perspective-correct barycentrics and the interpolated position and normal of pixels
    // [i0, i1), from vertex(f, k, i): field f (the ShadeVertex fields in order) of pixel i's
    // vertex k.
    template <typename VertexField>
    void interpolatePixels(int i0, int i1, float ndcY, int width, const VertexField& vertex) {
        for (int i = i0; i < i1; ++i) {
            const float ndcX = 2.0f * (pixelX[i] + 0.5f) / width - 1.0f;
            barycentricsLane(vertex(0, 0, i), vertex(1, 0, i), vertex(2, 0, i), vertex(0, 1, i),
                             vertex(1, 1, i), vertex(2, 1, i), vertex(0, 2, i), vertex(1, 2, i),
                             vertex(2, 2, i), ndcX, ndcY, b0[i], b1[i], b2[i]);
        }
        float* outP[3] = {shade.px, shade.py, shade.pz};
        float* outN[3] = {shade.nx, shade.ny, shade.nz};
        for (int a = 0; a < 3; ++a) {
            float* __restrict p = outP[a];
            float* __restrict q = outN[a];
            for (int i = i0; i < i1; ++i) {
                p[i] = b0[i] * vertex(3 + a, 0, i) + b1[i] * vertex(3 + a, 1, i) +
                       b2[i] * vertex(3 + a, 2, i);
                q[i] = b0[i] * vertex(6 + a, 0, i) + b1[i] * vertex(6 + a, 1, i) +
                       b2[i] * vertex(6 + a, 2, i);
            }
        }
    }

    // _MainTex at every pixel (after interpolate()), into the batch's albedo texels: a long
    // run's uv from its triangle's three, in a loop that vectorizes, the other pixels' each
    // from its own.
    void sampleTexture(const Texture& texture, const TextureRef& ref) {
        float u[kShadeBatch], v[kShadeBatch];
        auto gathered = [&](int i0, int i1) {
            for (int i = i0; i < i1; ++i) {
                const glm::vec2* uv = textureUv[i];
                const uint32_t* t = triangle[i];
                const glm::vec2 p = b0[i] * uv[t[0]] + b1[i] * uv[t[1]] + b2[i] * uv[t[2]];
                u[i] = p.x;
                v[i] = p.y;
            }
        };
        walk(gathered, [&](const Run& run) {
            const glm::vec2* uv = textureUv[run.first];
            const uint32_t* t = triangle[run.first];
            const glm::vec2 a = uv[t[0]], b = uv[t[1]], c = uv[t[2]];
            for (int i = run.first; i < run.first + run.count; ++i) {
                u[i] = (b0[i] * a.x + b1[i] * b.x) + b2[i] * c.x;  // glm's vec2 sum, per lane
                v[i] = (b0[i] * a.y + b1[i] * b.y) + b2[i] * c.y;
            }
        });
        sampleTextureBatch(texture, ref.wrapS, ref.wrapT, shade.count, u, v, shade.texR, shade.texG,
                           shade.texB);
    }
};

// Received shadows for a batch: a ray tracer's answer is the target, so closed meshes shadow
// their own far side and lit surfaces do not shadow themselves. Facing away from the light
// (N·L <= 0) counts as shadowed, as a ray tracer finds (and POV-Ray, which skips a light
// there): a shadow map cannot say so within a texel of the light-space silhouette, which
// would speckle a band past the terminator. A slope-scaled depth bias (no normal offset,
// which would light a band past the terminator) keeps grazing lit surfaces free of acne.
struct ShadowLookup {
    // A pixel is proven to face the light when N·L exceeds this much of |N|'s 1-norm: then
    // N·L / |N| cannot round to 0.
    static constexpr float kFacingMargin = 1e-6f;
    const DepthTarget* map;  // null: no shadow pass, everything lit
    const FrameSetup& frame;
    int size;
    glm::vec3 L;

    // Where each pixel of the batch looks in the map, and its depth there; the texels are
    // prefetched, for resolve() to read after other work (they miss the cache, mostly). A
    // batch whose pixels all face the light and look at texels no caster reached (a ground
    // away from the shadows), or off the map, in front of its far plane, is lit as reading
    // the map would find, and is not looked up.
    void locate(const ShadeBatch& b, ShadowTexels& out) const {
        const int n = b.count;
        out.allLit = false;
        if (!map) return;
        const glm::mat4& M = frame.lightClipFromWorld;
        // Locals and restrict pointers: what the vectorizer needs to see that nothing aliases.
        const float m00 = M[0][0], m10 = M[1][0], m20 = M[2][0], m30 = M[3][0];
        const float m01 = M[0][1], m11 = M[1][1], m21 = M[2][1], m31 = M[3][1];
        const float m02 = M[0][2], m12 = M[1][2], m22 = M[2][2], m32 = M[3][2];
        const float Lx = L.x, Ly = L.y, Lz = L.z;
        const float S = static_cast<float>(size);
        const int side = size;
        const float texel = frame.shadowTexelWorld, range = frame.shadowDepthRange;
        int* __restrict texelIndex = out.texel;
        float* __restrict depth = out.depth;
        float* __restrict lit = out.lit;
        const float* __restrict bnx = b.nx, * __restrict bny = b.ny, * __restrict bnz = b.nz;
        const float* __restrict bpx = b.px, * __restrict bpy = b.py, * __restrict bpz = b.pz;
        // First the proof, without a store: the box of the texels the pixels look at, whether
        // every pixel faces the light (kFacingMargin) and whether every pixel on the map lies in
        // front of its far plane (clip z <= 1: then depth <= 1, the bias below being positive).
        constexpr int kNone = std::numeric_limits<int>::max();
        int uLo = kNone, uHi = -1, vLo = kNone, vHi = -1, facing = 1, nearer = 1;
        // A batch on a caster or in its shadow mostly fails at its first or last pixel.
        auto mayBeLit = [&](int i) {
            const float nx = bnx[i], ny = bny[i], nz = bnz[i];
            const float px = bpx[i], py = bpy[i], pz = bpz[i];
            const float cx = (m00 * px + m10 * py) + (m20 * pz + m30 * 1.0f);
            const float cy = (m01 * px + m11 * py) + (m21 * pz + m31 * 1.0f);
            const float fu = std::floor((cx * 0.5f + 0.5f) * S),
                        fv = std::floor((0.5f - cy * 0.5f) * S);
            if (!(nx * Lx + ny * Ly + nz * Lz > 0)) return false;
            if (!((fu >= 0) & (fv >= 0) & (fu < S) & (fv < S))) return true;
            const int iu = static_cast<int>(fu), iv = static_cast<int>(fv);
            return map->holdsOne(iu, iu, iv, iv);
        };
        if (n == 0 || !mayBeLit(0) || !mayBeLit(n - 1)) facing = 0;
        if (facing)
            for (int i = 0; i < n; ++i) {
                const float nx = bnx[i], ny = bny[i], nz = bnz[i];
                const float px = bpx[i], py = bpy[i], pz = bpz[i];
                const float cx = (m00 * px + m10 * py) + (m20 * pz + m30 * 1.0f);
                const float cy = (m01 * px + m11 * py) + (m21 * pz + m31 * 1.0f);
                const float cz = (m02 * px + m12 * py) + (m22 * pz + m32 * 1.0f);
                const float fu = std::floor((cx * 0.5f + 0.5f) * S),
                            fv = std::floor((0.5f - cy * 0.5f) * S);
                const bool inside = (fu >= 0) & (fv >= 0) & (fu < S) & (fv < S);
                facing &= nx * Lx + ny * Ly + nz * Lz >
                          kFacingMargin * (std::abs(nx) + std::abs(ny) + std::abs(nz));
                nearer &= !inside | (cz <= 1.0f);
                // Selected by a mask: GCC 12 vectorizes no min or max of a ?:.
                const int in = -static_cast<int>(inside);
                const int iu = static_cast<int>(inside ? fu : 0.0f),
                          iv = static_cast<int>(inside ? fv : 0.0f);
                uLo = std::min(uLo, (iu & in) | (kNone & ~in));
                uHi = std::max(uHi, (iu & in) | ~in);
                vLo = std::min(vLo, (iv & in) | (kNone & ~in));
                vHi = std::max(vHi, (iv & in) | ~in);
            }
        if (facing && nearer && texel > 0 && range > 0 &&
            (uLo > uHi || map->holdsOne(uLo, uHi, vLo, vHi))) {
            out.allLit = true;
            return;
        }
        for (int i = 0; i < n; ++i) {
            const float nx = bnx[i], ny = bny[i], nz = bnz[i];
            const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
            const float cosTheta = len > 0 ? (nx * Lx + ny * Ly + nz * Lz) / len : 1.0f;
            const float sin2 = 1 - cosTheta * cosTheta;
            const float tangent =
                std::sqrt((0.0f < sin2) ? sin2 : 0.0f) / cosTheta;  // std::max(0, sin2)
            const float slope = 8.0f < tangent ? 8.0f : tangent;
            const float biasWorld = texel * (1.0f + slope);
            // lightClipFromWorld × (p, 1), in glm's order of operations.
            const float px = bpx[i], py = bpy[i], pz = bpz[i];
            const float cx = (m00 * px + m10 * py) + (m20 * pz + m30 * 1.0f);
            const float cy = (m01 * px + m11 * py) + (m21 * pz + m31 * 1.0f);
            const float cz = (m02 * px + m12 * py) + (m22 * pz + m32 * 1.0f);
            const float u = (cx * 0.5f + 0.5f) * S, v = (0.5f - cy * 0.5f) * S;
            const float fu = std::floor(u), fv = std::floor(v);
            const bool inside = (fu >= 0) & (fv >= 0) & (fu < S) & (fv < S);
            texelIndex[i] = inside ? static_cast<int>(fv) * side + static_cast<int>(fu) : -1;
            depth[i] = cz * 0.5f + 0.5f - biasWorld / range;
            lit[i] = cosTheta <= 0 ? 0.0f : 1.0f;
        }
        const float* shadowDepth = map->depth.data();
        int i = 0;
#if defined(__AVX512F__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC bug 105593, as in bin_avx512.cpp
        // Neighbouring pixels mostly read the same line of 16 texels: one prefetch a line. The
        // texels that start a line are compressed together; a branch a pixel, mispredicted,
        // cost more than the prefetches it saved.
        int starts[kShadeBatch + 16];
        int m = 0;
        __m512i previous = _mm512_set1_epi32(-1);
        for (; i + 16 <= n; i += 16) {
            const __m512i t =
                _mm512_max_epi32(_mm512_loadu_si512(&texelIndex[i]), _mm512_setzero_si512());
            const __m512i line = _mm512_srli_epi32(t, 4);
            const __m512i before = _mm512_alignr_epi32(line, previous, 15);
            const __mmask16 fresh = _mm512_cmpneq_epi32_mask(line, before);
            _mm512_storeu_si512(&starts[m], _mm512_maskz_compress_epi32(fresh, t));
            m += std::popcount(static_cast<unsigned>(fresh));
            previous = line;
        }
#pragma GCC diagnostic pop
        for (int k = 0; k < m; ++k) __builtin_prefetch(&shadowDepth[starts[k]]);
#endif
        for (; i < n; ++i) __builtin_prefetch(&shadowDepth[std::max(texelIndex[i], 0)]);
    }

    void resolve(const ShadowTexels& in, ShadeBatch& b) const {
        const int n = b.count;
        if (!map || in.allLit) {
            for (int i = 0; i < n; ++i) b.shadow[i] = 1.0f;
            return;
        }
        const float* shadowDepth = map->depth.data();
        int i = 0;
#if defined(__AVX512F__)
        // Sixteen texels a gather: the scalar loop's loads, each a dependent address.
        for (; i + 16 <= n; i += 16) {
            const __m512i t = _mm512_loadu_si512(&in.texel[i]);
            const __mmask16 inside = _mm512_cmpge_epi32_mask(t, _mm512_setzero_si512());
            const __m512 stored =
                _mm512_mask_i32gather_ps(_mm512_setzero_ps(), inside, t, shadowDepth, 4);
            const __m512 one = _mm512_set1_ps(1.0f), lit = _mm512_loadu_ps(&in.lit[i]);
            const __mmask16 nearer =
                _mm512_cmp_ps_mask(_mm512_loadu_ps(&in.depth[i]), stored, _CMP_LE_OQ);
            const __m512 s = _mm512_mask_blend_ps(
                inside, one, _mm512_maskz_mov_ps(nearer, one));  // outside the map: lit
            const __mmask16 facing = _mm512_cmp_ps_mask(lit, _mm512_setzero_ps(), _CMP_GT_OQ);
            _mm512_storeu_ps(&b.shadow[i], _mm512_mask_blend_ps(facing, lit, s));
        }
#endif
        for (; i < n; ++i) {
            const int t = in.texel[i];
            const float stored = shadowDepth[t < 0 ? 0 : t];
            const float s = t < 0 ? 1.0f : (in.depth[i] <= stored ? 1.0f : 0.0f);
            b.shadow[i] = in.lit[i] > 0 ? s : in.lit[i];
        }
    }
};

}  // namespace

glm::vec3 perspectiveBarycentrics(const glm::vec4& c0, const glm::vec4& c1, const glm::vec4& c2,
                                  glm::vec2 ndc) {
    glm::vec3 b;
    barycentricsLane(c0.x, c0.y, c0.w, c1.x, c1.y, c1.w, c2.x, c2.y, c2.w, ndc.x, ndc.y, b.x, b.y,
                     b.z);
    return b;
}

namespace {

// The side of the n × n grid of samples per pixel.
int samplesPerSide(const RenderOptions& o) {
    return static_cast<int>(std::lround(std::sqrt(o.samples)));
}

}  // namespace

void validateRenderOptions(const RenderOptions& o) {
    if (o.width <= 0 || o.height <= 0)
        usageError("--width/--height must be positive, got " + std::to_string(o.width) + "x" +
                   std::to_string(o.height));
    if (o.width > kMaxImageSide || o.height > kMaxImageSide)
        usageError("--width/--height " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                   " is over the cap of " + std::to_string(kMaxImageSide) + " pixels per side");
    if (o.samples != 1 && o.samples != 4 && o.samples != 9 && o.samples != 16)
        usageError("--samples must be 1, 4, 9 or 16 (an n×n grid per pixel), got " +
                   std::to_string(o.samples));
    const int n = samplesPerSide(o);
    if (int64_t(o.width) * o.height * n * n > kMaxRenderPixels)
        usageError("--width × --height × --samples = " +
                   std::to_string(int64_t(o.width) * o.height * n * n) +
                   " pixels is over the cap of " + std::to_string(kMaxRenderPixels) +
                   " (the memory a render may take)");
    if (o.shadowMapSize < 16 || o.shadowMapSize > 16384)
        usageError("--shadow-map-size must be between 16 and 16384, got " +
                   std::to_string(o.shadowMapSize));
}

namespace {

// Everything the passes read of each mesh, computed once per frame (the vertex phase).
struct FrameMeshes {
    std::vector<MeshFrame> meshes;
    std::vector<std::span<const glm::vec3>> smoothNormals;  // per mesh with smooth outline
                                                            // normals (the renderer's cache)
    std::vector<glm::mat3> normalFromObject;
    std::vector<glm::mat4> clipFromObject;
    std::vector<const Texture*> slotTexture;  // per material slot, null when untextured
    std::vector<ClipPositionsFn> hullClip;    // per mesh drawn with an outline hull
    // Per mesh: its shaded vertices (and texture uvs), computed as the main pass projects the
    // same vertices (DrawCall::beforeProject), not in the vertex phase; empty for a textured
    // mesh in a frame that decodes images, whose vertices are done as they decode.
    std::vector<VertexBlockFn> shadeWhileProjected;
};

// Mesh i's shaded vertices [first, first + count), and their texture uvs when it is textured.
void shadeVertices(FrameMeshes& fm, const MeshInstance& mesh, const Material& mat, size_t i,
                   size_t first, size_t count) {
    transformVertices(mesh.worldFromObject, fm.normalFromObject[i], fm.clipFromObject[i],
                      &mesh.objectPositions[first], &mesh.objectNormals[first], count,
                      &fm.meshes[i].shade[first]);
    if (mat.mainTex) textureUvOf(mesh, *mat.mainTex, first, count, fm.meshes[i].textureUv.data());
}

// Whether a mesh of material `m` is drawn with an outline hull.
bool drawsHull(const RenderOptions& options, const Material& m) {
    return options.outlines && m.enableOutline;
}

// Filled in place. `reuse` holds the meshes of an earlier frame, whose vertex buffers are
// taken over here; `textures` and `smooth`, the renderer's decoded images and smooth outline
// normals, kept across frames (the time spent getting the images in textureMs).
void prepareFrameMeshes(FrameMeshes& fm, const Scene& scene, const std::vector<Material>& materials,
                        const RenderOptions& options, const FrameSetup& frame, ThreadPool& pool,
                        std::vector<MeshFrame>& reuse, TextureCache& textures,
                        SmoothNormalsCache& smooth, double& textureMs) {
    const size_t meshCount = scene.meshes.size();
    fm.meshes = std::move(reuse);
    fm.meshes.resize(meshCount);
    fm.smoothNormals.resize(meshCount);
    fm.normalFromObject.resize(meshCount);
    fm.clipFromObject.resize(meshCount);
    fm.hullClip.resize(meshCount);
    fm.shadeWhileProjected.assign(meshCount, {});
    struct Block {
        size_t mesh, first, count;
    };
    std::vector<Block> blocks;
    constexpr size_t kBlock = 16384;
    // The textures a previous frame decoded, still current; any other is decoded below.
    fm.slotTexture.assign(materials.size(), nullptr);
    bool toDecode = false;
    for (size_t s = 0; s < materials.size(); ++s)
        if (materials[s].mainTex) {
            fm.slotTexture[s] = textures.kept(*materials[s].mainTex, scene);
            toDecode |= fm.slotTexture[s] == nullptr;
        }
    for (size_t i = 0; i < meshCount; ++i) {
        const MeshInstance& mesh = scene.meshes[i];
        const Material& mat = materials[mesh.materialSlot];
        const size_t n = mesh.objectPositions.size();
        fm.normalFromObject[i] = glm::inverseTranspose(glm::mat3(mesh.worldFromObject));
        fm.clipFromObject[i] = frame.clipFromWorld * mesh.worldFromObject;
        fm.meshes[i].shade.resize(n);
        fm.meshes[i].textureUv.resize(mat.mainTex ? n : 0);
        fm.meshes[i].outline = drawsHull(options, mat);
        // A mesh's vertices wait for the main pass, which reads them anyway, unless images
        // are to be decoded: a textured mesh's are then done here, alongside the decoding.
        if (!mat.mainTex || !toDecode) {
            fm.shadeWhileProjected[i] = [&fm, &mesh, &mat, i](size_t first, size_t count) {
                shadeVertices(fm, mesh, mat, i, first, count);
            };
            continue;
        }
        for (size_t first = 0; first < n; first += kBlock)
            blocks.push_back({i, first, std::min(kBlock, n - first)});
    }
    // Smooth outline normals first (per mesh), then every vertex in blocks across threads,
    // after one task that gets the textures: each image decoded once and kept for the next
    // frame, so a first frame's decodes (one thread's work) overlap the vertex blocks.
    for (size_t i = 0; i < meshCount; ++i) {
        const MeshInstance& mesh = scene.meshes[i];
        if (fm.meshes[i].outline &&
            materials[mesh.materialSlot].outlineNormals == OutlineNormals::Smooth)
            fm.smoothNormals[i] = smooth.get(i, mesh.objectPositions, mesh.objectNormals, &pool);
    }
    textureMs = 0;
    const size_t textureTasks = toDecode ? 1 : 0;
    pool.parallelFor(textureTasks + blocks.size(), [&](size_t b, unsigned) {
        if (b < textureTasks) {
            const auto tt = Clock::now();
            for (size_t s = 0; s < materials.size(); ++s)
                if (materials[s].mainTex && !fm.slotTexture[s])
                    fm.slotTexture[s] = &textures.get(*materials[s].mainTex, scene);
            textureMs = msSince(tt);
            return;
        }
        const Block& block = blocks[b - textureTasks];
        const MeshInstance& mesh = scene.meshes[block.mesh];
        shadeVertices(fm, mesh, materials[mesh.materialSlot], block.mesh, block.first, block.count);
    });
    // Outline hulls: their clip positions come in blocks as the rasterizer projects them.
    for (size_t i = 0; i < meshCount; ++i) {
        if (!fm.meshes[i].outline) continue;
        const MeshInstance& mesh = scene.meshes[i];
        const auto& outlineNormals = fm.smoothNormals[i].empty()
                                         ? std::span<const glm::vec3>(mesh.objectNormals)
                                         : fm.smoothNormals[i];
        fm.hullClip[i] = [&mat = materials[mesh.materialSlot],
                          xf = OutlineTransform{mesh.worldFromObject, fm.normalFromObject[i],
                                                frame.clipFromWorld, frame.aspect},
                          positions = std::span<const glm::vec3>(mesh.objectPositions),
                          normals = std::span<const glm::vec3>(outlineNormals)](
                             size_t first, size_t count, glm::vec4* out) {
            outlineClipPositions(mat, xf, positions.subspan(first, count),
                                 normals.subspan(first, count), std::span<glm::vec4>(out, count));
        };
    }
}

}  // namespace

namespace {

// Whether flat mesh `g` (MeshInstance::objectPlane) shadows nothing: every other mesh lies on
// the light's side of its plane, within a hundredth of a texel (far below the shadow bias, so
// that a caster resting on it still counts). Flat, it cannot shadow itself. Each other mesh
// is tested in its own space, where a world plane's value at a point is its world distance:
// its box, else each of its runs' boxes (a ball resting on a tilted ground).
bool castsNothing(const Scene& scene, size_t g, const FrameSetup& frame) {
    const MeshInstance& flat = scene.meshes[g];
    if (!flat.objectPlane) return false;
    // A plane maps by the inverse transpose of its points' matrix.
    glm::dvec4 plane =
        glm::transpose(glm::inverse(glm::dmat4(flat.worldFromObject))) * *flat.objectPlane;
    const double length = glm::length(glm::dvec3(plane));
    if (!(length > 0) || !std::isfinite(length)) return false;
    plane /= length;
    const double towards = glm::dot(glm::dvec3(plane), glm::dvec3(scene.light.towardsLight));
    if (!(std::abs(towards) >= 1e-6)) return false;  // edge-on to the light: not worth proving
    if (towards < 0) plane = -plane;
    const double tolerance = 0.01 * frame.shadowTexelWorld;
    // The least of the plane's values over box [lo, hi] of a space the plane is given in.
    auto least = [](const glm::dvec4& p, const glm::vec3& lo, const glm::vec3& hi) {
        const glm::dvec3 mid = (glm::dvec3(lo) + glm::dvec3(hi)) * 0.5,
                         half = (glm::dvec3(hi) - glm::dvec3(lo)) * 0.5;
        return glm::dot(glm::dvec3(p), mid) + p.w - glm::dot(glm::abs(glm::dvec3(p)), half);
    };
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const MeshInstance& other = scene.meshes[m];
        if (m == g || other.objectPositions.empty()) continue;
        if (other.objectBounds.empty()) return false;  // not derived: unknown
        const glm::dvec4 inOther = glm::transpose(glm::dmat4(other.worldFromObject)) * plane;
        if (least(inOther, other.objectBounds.lo, other.objectBounds.hi) >= -tolerance) continue;
        if (other.clusters.empty()) return false;
        for (const TriangleCluster& c : other.clusters)
            if (!(c.radius > 0) || !(least(inOther, c.boxMin, c.boxMax) >= -tolerance))
                return false;
    }
    return true;
}

}  // namespace

// Every object casts, whatever its material says, but a flat one that every other lies on
// the light's side of (a ground under what stands on it), which can shadow nothing. A closed
// surface (or one closed by welding its seams, shadowIndices) casts through its faces
// towards the light alone: the others are never nearest to it. The bands of the map no
// caster reaches, already clear from the last frame, are not written again
// (DepthTarget::keepClearBands).
RasterStats drawShadowMap(const Scene& scene, const FrameSetup& frame, int size, Rasterizer& raster,
                          DepthTarget& shadowMap) {
    shadowMap.reset(size, size, false);
    shadowMap.keepClearBands = true;
    std::vector<DrawCall> draws;
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        const MeshInstance& mesh = scene.meshes[i];
        if (castsNothing(scene, i, frame)) {
            draws.emplace_back();  // nothing to draw; mesh d stays draw d (Renderer::reserve())
            continue;
        }
        draws.push_back({mesh.objectPositions,
                         frame.lightClipFromWorld * mesh.worldFromObject,
                         {},
                         shadowIndicesOf(mesh),
                         mesh.closedForShadows() ? Cull::Back : Cull::None,
                         isMirrored(mesh.worldFromObject),
                         0,
                         mesh.clusters,
                         nullptr,
                         0,
                         false,
                         {},
                         nullptr,
                         -1,
                         mesh.shadowIndices.empty()
                             ? std::span<const RunVertices>(mesh.runVertices)
                             : std::span<const RunVertices>(mesh.shadowRunVertices)});
    }
    return raster.draw(draws, shadowMap);
}

namespace {

// Which mesh, and whether its hull, a main-pass triangle id belongs to.
struct DrawInfo {
    uint32_t idBase, idEnd;
    size_t mesh;
    bool outline;
};

struct MainPassDraws {
    std::vector<DrawCall> draws;
    std::vector<DrawInfo> infos;  // by idBase
};

// Where an object-space hull's vertices lie, run by run: within the object's clusters grown by
// the outline's size (outlineClipPositions(): p + size · unit normal, then clip z + offset).
// Other spaces move vertices by amounts that depend on the view: no bounds, every triangle
// is tested.
ClusterSpheres hullSpheres(const MeshInstance& mesh, const Material& mat,
                           const glm::mat4& clipFromObject) {
    if (mat.outlineSpace != OutlineSpace::Object) return {};
    return {mesh.clusters, clipFromObject, mat.outlineSize, mat.depthOffset};
}

// Outline hulls first (front faces culled), then the toon pass (back faces culled). The
// rasterizer draws the hulls last (occludedByOthers), with the same result, so that what lies
// behind the objects, most of a hull, is dropped before it is set up.
MainPassDraws mainPassDraws(const Scene& scene, const std::vector<Material>& materials,
                            const FrameMeshes& fm) {
    MainPassDraws out;
    uint32_t nextId = 0;
    auto add = [&](size_t i, bool outline) {
        out.infos.push_back(
            {nextId, nextId + static_cast<uint32_t>(scene.meshes[i].triangleCount()), i, outline});
        nextId += static_cast<uint32_t>(scene.meshes[i].triangleCount());
    };
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        if (!fm.meshes[i].outline) continue;
        out.draws.push_back({{},
                             glm::mat4(1.0f),
                             {},
                             scene.meshes[i].indices,
                             Cull::Front,
                             isMirrored(scene.meshes[i].worldFromObject),
                             nextId,
                             {},
                             &fm.hullClip[i],
                             scene.meshes[i].objectPositions.size(),
                             true,
                             hullSpheres(scene.meshes[i], materials[scene.meshes[i].materialSlot],
                                         fm.clipFromObject[i])});
        add(i, true);
    }
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        out.draws.push_back({scene.meshes[i].objectPositions,
                             fm.clipFromObject[i],
                             {},
                             scene.meshes[i].indices,
                             Cull::Back,
                             isMirrored(scene.meshes[i].worldFromObject),
                             nextId,
                             scene.meshes[i].clusters,
                             nullptr,
                             0,
                             false,
                             {},
                             fm.shadeWhileProjected[i] ? &fm.shadeWhileProjected[i] : nullptr,
                             -1,
                             scene.meshes[i].runVertices});
        add(i, false);
    }
    // Each hull is projected with its object, whose vertices it reads too.
    const size_t hulls = out.draws.size() - scene.meshes.size();
    for (size_t k = 0; k < hulls; ++k)
        out.draws[k].projectWith = static_cast<int>(hulls + out.infos[k].mesh);
    return out;
}

// Where the main pass's colours go, converted in this one place: straight into the 8-bit
// result when one sample makes a pixel (no float frame is kept), else into the float frame
// that resolveSamples() averages. Shaded colours are clamped to [0, 1] (quantize8() clamps,
// and sends NaN to 0, itself).
class PixelSink {
  public:
    // A colour stored as it is (the background, an outline colour) and its 8-bit form.
    struct Constant {
        glm::vec4 rgba;
        uint32_t packed;
    };
    static Constant constant(const glm::vec4& c) { return {c, pack(c.r, c.g, c.b, c.a)}; }

    // The 8-bit rows are put together in a row per thread, in cache, and streamed out whole
    // by endRow(): a store that missed the cache would first read the line it overwrites.
    PixelSink(Image8* direct, Image* frame, unsigned threads) : direct_(direct), frame_(frame) {
        if (direct) staging_.assign(threads, NoInitVector<uint32_t>(direct->width));
    }

    // Pixels x … x + count - 1 of row y, shaded on `thread`.
    void put(int x, int count, int y, unsigned thread, const Constant& c) {
        if (direct_) {
            std::fill_n(staging_[thread].data() + x, count, c.packed);
        } else {
            float* o = frame_->at(x, y);
            for (int i = 0; i < count; ++i) std::memcpy(o + 4 * i, &c.rgba[0], 4 * sizeof(float));
        }
    }
    void put(int y, unsigned thread, const ToonRowBatch& batch) {
        const ShadeBatch& sb = batch.shade;
        if (direct_) {
            uint32_t packed[kShadeBatch];
            for (int i = 0; i < sb.count; ++i) packed[i] = pack(sb.r[i], sb.g[i], sb.b[i], sb.a[i]);
            uint32_t* row = staging_[thread].data();
            batch.walk(
                [&](int i0, int i1) {
                    for (int i = i0; i < i1; ++i) row[batch.pixelX[i]] = packed[i];
                },
                [&](const ToonRowBatch::Run& run) {
                    std::copy_n(&packed[run.first], run.count, row + run.x0);
                });
        } else {
            for (int i = 0; i < sb.count; ++i) {
                float* o = frame_->at(batch.pixelX[i], y);
                o[0] = glm::clamp(sb.r[i], 0.0f, 1.0f);
                o[1] = glm::clamp(sb.g[i], 0.0f, 1.0f);
                o[2] = glm::clamp(sb.b[i], 0.0f, 1.0f);
                o[3] = glm::clamp(sb.a[i], 0.0f, 1.0f);
            }
        }
    }

    // Pixels x … x + count - 1 of row y, after the rows were complete (an outline over them).
    void paint(int x, int count, int y, const Constant& c) {
        if (direct_) {
            std::fill_n(reinterpret_cast<uint32_t*>(direct_->at(x, y)), count, c.packed);
        } else {
            float* o = frame_->at(x, y);
            for (int i = 0; i < count; ++i) std::memcpy(o + 4 * i, &c.rgba[0], 4 * sizeof(float));
        }
    }

    // Row y is complete. Call streamFence() before another thread reads the image.
    void endRow(int y, unsigned thread) {
        if (direct_)
            streamCopy(staging_[thread].data(), staging_[thread].size(), direct_->at(0, y));
    }

  private:
    static uint32_t pack(float r, float g, float b, float a) {
        return uint32_t(quantize8(r)) | uint32_t(quantize8(g)) << 8 | uint32_t(quantize8(b)) << 16 |
               uint32_t(quantize8(a)) << 24;
    }
    Image8* direct_;
    Image* frame_;
    std::vector<NoInitVector<uint32_t>> staging_;  // per thread, a row of the 8-bit image
};

// The first x from `from` on where ids[x] is not `id` (or `width`).
inline int runEnd(const uint32_t* ids, int from, int width, uint32_t id) {
    int x = from;
#if defined(__AVX2__)
    const __m256i v = _mm256_set1_epi32(static_cast<int>(id));
    for (; x + 8 <= width; x += 8) {
        const __m256i same =
            _mm256_cmpeq_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(ids + x)), v);
        const unsigned other =
            ~static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(same))) & 0xffu;
        if (other) return x + std::countr_zero(other);
    }
#endif
    while (x < width && ids[x] == id) ++x;
    return x;
}

// An untextured material's lit pixels take one of a few colours: where N·L × shadow >= T + S
// its li is exactly 1, and where its specular and rim, if it has them, are each exactly 0 or
// exactly full, the colour and band are those of the state below.
struct UniformLit {
    // The specular's states: si = 0 (N·H in (0, the cut-off below)), 1 (N·H above the other),
    // or N·H <= 0; the rim's: 0 (1 - V·N <= rimLo), or full (1 - V·N >= rimHi).
    static constexpr int kSpecularStates = 3, kRimStates = 2;
    bool possible = false;
    bool specular = false, rim = false;
    float threshold = 0;  // T + S, as the shading computes it
    float specularZeroBelow = 0, specularOneAbove = 0;
    float rimLo = 0, rimHi = 0;  // the rim smoothstep's edges, as the shading computes them
    glm::vec3 camera{0}, towardsLight{0};
    PixelSink::Constant color[kSpecularStates][kRimStates];
    uint32_t band[kSpecularStates][kRimStates] = {};

    UniformLit(const PreparedMaterial& pm, const ShadeBatchLight& light, bool textured) {
        const Material& m = *pm.material;
        const float lo = m.shadowThreshold - m.shadowSmoothness,
                    hi = m.shadowThreshold + m.shadowSmoothness;
        threshold = hi;
        specular = m.enableSpecular;
        rim = m.enableRim;
        specularZeroBelow = pm.specularBaseZero;
        specularOneAbove = pm.specularBaseOne;
        const float RA = m.rimAmount, RS = m.rimSmoothness;
        rimLo = (1 - RA) - RS;
        rimHi = (1 - RA) + RS;
        camera = light.cameraPosition;
        towardsLight = light.towardsLight;
        possible = !textured && hi - lo > 0 && std::isfinite(hi) && std::isfinite(lo) &&
                   (!rim || (rimHi - rimLo > 0 && std::isfinite(rimLo + rimHi)));
        if (!possible) return;
        // One pixel per state, its terms as such pixels have them: li 1, si 0, 1 or the value
        // of N·H <= 0, and a V·N past either edge of the rim.
        const float si[kSpecularStates] = {0.0f, 1.0f, hbtoonSpecular(pm, 0.0f)};
        const float vn[kRimStates] = {1 - (rimLo - 1), 1 - (rimHi + 1)};
        for (int sState = 0; sState < kSpecularStates; ++sState)
            for (int rState = 0; rState < kRimStates; ++rState) {
                ShadeBatch one;
                one.count = 1;
                one.diffuse[0] = 1;
                one.specular[0] = specular ? si[sState] : 0.0f;
                one.scratchVN[0] = vn[rState];
                shadeHBToonFromTerms(pm, light, one);
                color[sState][rState] = PixelSink::constant(
                    glm::clamp(glm::vec4(one.r[0], one.g[0], one.b[0], one.a[0]), 0.0f, 1.0f));
                band[sState][rState] = one.band[0];
            }
    }
};

// What runIsUniformLit() proves of a run.
enum class RunProof {
    Lit,        // every pixel: li = 1, shadow 1, and the specular's and the rim's `state`
    NotProven,  // nor would any part of the run be
    Mixed,      // near where a caster drew, or across a highlight's or a rim's edge: a part of
                // the run may yet be proven
};

// The specular's and the rim's states (UniformLit) over a run, from its pixels' positions p
// and normals n (each component within err of a value between its ends' exact ones) and
// N·L's range: the view vector V = (C - p) / |C - p| and H = (L + V) / |L + V| bounded as
// intervals (|C - p| over the segment between the ends' exact positions), and the float
// normalizations' rounding bounded on top.
RunProof viewTermStates(const UniformLit& ul, const double (&p)[3][2], const double (&pErr)[3],
                        const double (&n)[3][2], const double (&nErr)[3], double nlLo, double nlHi,
                        int& specularState, int& rimState) {
    constexpr double u = 0x1p-24;
    // d = C - p at the ends (exact positions), and each float component's error.
    const glm::dvec3 C(ul.camera);
    double d[3][2], dErr[3], dMax1 = 0, dErrSum = 0;
    for (int a = 0; a < 3; ++a) {
        for (int e = 0; e < 2; ++e) d[a][e] = C[a] - p[a][e];
        const double mag = std::max(std::abs(d[a][0]), std::abs(d[a][1]));
        dErr[a] = pErr[a] + 2 * u * (std::abs(C[a]) + mag + pErr[a]);
        dMax1 += mag;
        dErrSum += dErr[a];
    }
    // |d| over the segment: largest at an end, smallest at the point nearest C.
    const glm::dvec3 d0(d[0][0], d[1][0], d[2][0]), d1(d[0][1], d[1][1], d[2][1]);
    const glm::dvec3 step = d1 - d0;
    const double len2 = glm::dot(step, step);
    const double t = len2 > 0 ? std::clamp(-glm::dot(d0, step) / len2, 0.0, 1.0) : 0.0;
    const double dMin = glm::length(d0 + t * step) * (1 - 1e-12),
                 dMax = std::max(glm::length(d0), glm::length(d1)) * (1 + 1e-12);
    if (!(dMin > 1e3 * dErrSum && std::isfinite(dMax))) return RunProof::NotProven;
    // How far a float V (d, its squares summed, sqrt, reciprocal, products) lies from the
    // exact unit d / |d|, per component.
    const double vErr = 2 * dErrSum / dMin + 8 * u;
    // w · V over the run, as an interval of the exact value: w0 · d is monotonic along the run
    // (d is a ratio of affine functions of ndc x), w - w0 is at most wSpread, |d| in
    // [dMin, dMax]; then the float dot product's error, w within wErr of the exact.
    auto dotV = [&](const double(&w)[3][2], const double(&wErr)[3], double& lo, double& hi) {
        double n0 = 0, n1 = 0, spread = 0, w1 = 0, errSum = 0;
        for (int a = 0; a < 3; ++a) {
            n0 += w[a][0] * d[a][0];
            n1 += w[a][0] * d[a][1];
            spread += (std::abs(w[a][1] - w[a][0]) + 2 * wErr[a]) *
                      std::max(std::abs(d[a][0]), std::abs(d[a][1]));
            w1 += std::max(std::abs(w[a][0]), std::abs(w[a][1])) + wErr[a];
            errSum += wErr[a];
        }
        const double numLo = std::min(n0, n1) - spread - 4 * u * w1 * dMax1,
                     numHi = std::max(n0, n1) + spread + 4 * u * w1 * dMax1;
        lo = numLo >= 0 ? numLo / dMax : numLo / dMin;
        hi = numHi >= 0 ? numHi / dMin : numHi / dMax;
        const double slack = w1 * vErr + (1 + vErr) * errSum + 4 * u * w1 * (1 + vErr);
        lo -= slack;
        hi += slack;
    };
    if (ul.rim) {
        double vnLo, vnHi;
        dotV(n, nErr, vnLo, vnHi);
        // fl(1 - vn) against the smoothstep's edges, a few units of rounding to spare.
        if ((1 - vnLo) + 4 * u <= ul.rimLo)
            rimState = 0;
        else if ((1 - vnHi) - 4 * u >= ul.rimHi)
            rimState = 1;
        else
            return RunProof::Mixed;
    }
    if (ul.specular) {
        // H = (L + V) / |L + V|; |L + V|² = |L|² + 2 L·V + 1, and N·H = (N·L + N·V) / |L + V|.
        const glm::dvec3 L(ul.towardsLight);
        const double Lends[3][2] = {{L.x, L.x}, {L.y, L.y}, {L.z, L.z}};
        const double zero[3] = {0, 0, 0};
        double lvLo, lvHi, nvLo, nvHi;
        dotV(Lends, zero, lvLo, lvHi);
        dotV(n, nErr, nvLo, nvHi);
        const double L2 = glm::dot(L, L);
        const double hMin = std::sqrt(std::max(0.0, L2 + 1 + 2 * lvLo)),
                     hMax = std::sqrt(L2 + 1 + 2 * lvHi);
        if (!(hMin > 0.1)) return RunProof::NotProven;
        // The float H's error per component: L + V rounded, then normalized as V is.
        const double hErr = 2 * (vErr + 2 * u * (1 + 1 + vErr)) * 3 / hMin + 8 * u;
        const double numLo = nlLo + nvLo, numHi = nlHi + nvHi;
        double bLo = numLo >= 0 ? numLo / hMax : numLo / hMin;
        double bHi = numHi >= 0 ? numHi / hMin : numHi / hMax;
        double n1 = 0, nErrSum = 0;
        for (int a = 0; a < 3; ++a) {
            n1 += std::max(std::abs(n[a][0]), std::abs(n[a][1])) + nErr[a];
            nErrSum += nErr[a];
        }
        const double slack = n1 * hErr + (1 + hErr) * nErrSum + 4 * u * n1 * (1 + hErr);
        bLo -= slack;
        bHi += slack;
        // base = N·H × li, li exactly 1; specularTerms()'s cases.
        if (bLo > 0 && bHi < ul.specularZeroBelow)
            specularState = 0;
        else if (bLo > ul.specularOneAbove && bLo > ul.specularZeroBelow)
            specularState = 1;
        else if (bHi <= 0)
            specularState = 2;
        else
            return RunProof::Mixed;
    }
    return RunProof::Lit;
}

// Whether every pixel of a run of one triangle, pixels x0 … x1 of the row at ndcY, shades as
// UniformLit gives: N·L >= T + S (so li = 1), the specular and rim in one state each
// (viewTermStates()) and, with `shadow`, shadow 1 as ShadowLookup::locate() would prove it. What
// interpolate() and locate() compute in float is bounded in double: a pixel's exact barycentrics,
// and so its position, normal, N·L and light clip position, are ratios of affine functions of its
// ndc x with one denominator that keeps its sign along the run, so monotonic, their extremes at the
// run's ends; each float result lies within a few units of rounding of the magnitudes it combines
// (8 allowed for the barycentrics' products and sums, 3 or 4 for each interpolation and dot
// product).
RunProof runIsUniformLit(const MeshFrame::ShadeVertex* const vertex[3], int x0, int x1, int width,
                         float ndcY, const UniformLit& ul, const ShadowLookup* shadow,
                         int& specularState, int& rimState) {
    const glm::vec3& towardsLight = ul.towardsLight;
    const float threshold = ul.threshold;
    constexpr double u = 0x1p-24;
    const float ndcX[2] = {2.0f * (x0 + 0.5f) / width - 1.0f, 2.0f * (x1 + 0.5f) / width - 1.0f};
    // k_j = ndcX A_j + ndcY B_j + C_j, as barycentricsLane() pairs the vertices; T*: the
    // magnitudes its products combine.
    double A[3], B[3], C[3], TA[3], TB[3], TC[3];
    for (int j = 0; j < 3; ++j) {
        const MeshFrame::ShadeVertex& b = *vertex[(j + 1) % 3];
        const MeshFrame::ShadeVertex& q = *vertex[(j + 2) % 3];
        const double bx = b.cx, by = b.cy, bw = b.cw, qx = q.cx, qy = q.cy, qw = q.cw;
        A[j] = by * qw - qy * bw;
        B[j] = bw * qx - qw * bx;
        C[j] = bx * qy - qx * by;
        TA[j] = std::abs(by * qw) + std::abs(qy * bw);
        TB[j] = std::abs(bw * qx) + std::abs(qw * bx);
        TC[j] = std::abs(bx * qy) + std::abs(qx * by);
    }
    const double X = std::max(std::abs(double(ndcX[0])), std::abs(double(ndcX[1]))),
                 Y = std::abs(double(ndcY));
    double E[3], k[2][3], s[2], kMax = 0;
    for (int j = 0; j < 3; ++j) E[j] = 8 * u * (X * TA[j] + Y * TB[j] + TC[j]);
    for (int e = 0; e < 2; ++e) {
        s[e] = 0;
        for (int j = 0; j < 3; ++j) {
            k[e][j] = double(ndcX[e]) * A[j] + double(ndcY) * B[j] + C[j];
            s[e] += k[e][j];
            kMax = std::max(kMax, std::abs(k[e][j]) + E[j]);
        }
    }
    const double Es = E[0] + E[1] + E[2] + 6 * u * kMax;
    const double sMin = std::min(std::abs(s[0]), std::abs(s[1]));
    if (!((s[0] > 0) == (s[1] > 0) && sMin > 4 * Es && std::isfinite(sMin + kMax)))
        return RunProof::NotProven;
    // The barycentrics at the ends, and how far a pixel's float ones may lie from the exact.
    double bc[2][3], bMax[3], dB[3];
    for (int j = 0; j < 3; ++j) {
        bMax[j] = 0;
        for (int e = 0; e < 2; ++e) {
            bc[e][j] = k[e][j] / s[e];
            bMax[j] = std::max(bMax[j], std::abs(bc[e][j]));
        }
        dB[j] = 1.01 * (E[j] + bMax[j] * Es) / (sMin - Es) + 2 * u * bMax[j];
    }
    // A field of the ShadeVertex (3 + a: position, 6 + a: normal) at both ends, and the bound on
    // how far a pixel's float value lies from the exact one.
    auto interpolated = [&](int f, double(&at)[2], double& err) {
        err = 0;
        for (int e = 0; e < 2; ++e) at[e] = 0;
        for (int j = 0; j < 3; ++j) {
            const double v = (&vertex[j]->cx)[f];
            for (int e = 0; e < 2; ++e) at[e] += bc[e][j] * v;
            err += (dB[j] + 3 * u * (bMax[j] + dB[j])) * std::abs(v);
        }
    };
    double p[3][2], pErr[3], n[3][2], nErr[3];
    for (int a = 0; a < 3; ++a) {
        interpolated(3 + a, p[a], pErr[a]);
        interpolated(6 + a, n[a], nErr[a]);
    }
    // w · v + offset over the run, v within err of a value between its two ends.
    auto range = [&](const glm::dvec3& w, double offset, const double(&v)[3][2],
                     const double(&err)[3], double& lo, double& hi) {
        double mag = std::abs(offset), slack = 0;
        for (int a = 0; a < 3; ++a) {
            mag += std::abs(w[a]) * (std::max(std::abs(v[a][0]), std::abs(v[a][1])) + err[a]);
            slack += std::abs(w[a]) * err[a];
        }
        slack += 4 * u * mag;
        const double r0 = w.x * v[0][0] + w.y * v[1][0] + w.z * v[2][0] + offset,
                     r1 = w.x * v[0][1] + w.y * v[1][1] + w.z * v[2][1] + offset;
        lo = std::min(r0, r1) - slack;
        hi = std::max(r0, r1) + slack;
    };
    double nlLo, nlHi;
    range(glm::dvec3(towardsLight), 0, n, nErr, nlLo, nlHi);
    if (!(nlLo >= threshold)) return RunProof::NotProven;
    specularState = rimState = 0;
    if (ul.specular || ul.rim) {
        const RunProof view =
            viewTermStates(ul, p, pErr, n, nErr, nlLo, nlHi, specularState, rimState);
        if (view != RunProof::Lit) return view;
    }
    if (!shadow) return RunProof::Lit;
    // locate()'s proof: facing the light by more than 1e-6 of |N|'s 1-norm, in front of the
    // map's far plane, and looking off the map or at texels no caster reached.
    const ShadowLookup& sl = *shadow;
    double l1 = 0;
    for (int a = 0; a < 3; ++a) l1 += std::max(std::abs(n[a][0]), std::abs(n[a][1])) + nErr[a];
    const glm::mat4& M = sl.frame.lightClipFromWorld;
    double cxLo, cxHi, cyLo, cyHi, czLo, czHi;
    range({M[0][0], M[1][0], M[2][0]}, M[3][0], p, pErr, cxLo, cxHi);
    range({M[0][1], M[1][1], M[2][1]}, M[3][1], p, pErr, cyLo, cyHi);
    range({M[0][2], M[1][2], M[2][2]}, M[3][2], p, pErr, czLo, czHi);
    // (The margin a little over locate()'s, for the rounding of its float product.)
    if (!(nlLo > 1.001 * ShadowLookup::kFacingMargin * l1 && czHi <= 1 &&
          sl.frame.shadowTexelWorld > 0 && sl.frame.shadowDepthRange > 0))
        return RunProof::NotProven;
    // Texels, a whole texel wider on each side than the rounding of u and v could reach.
    const double S = sl.size;
    const double uLo = std::floor((cxLo * 0.5 + 0.5) * S) - 1,
                 uHi = std::floor((cxHi * 0.5 + 0.5) * S) + 1,
                 vLo = std::floor((0.5 - cyHi * 0.5) * S) - 1,
                 vHi = std::floor((0.5 - cyLo * 0.5) * S) + 1;
    if (!std::isfinite(uLo + uHi + vLo + vHi)) return RunProof::NotProven;
    if (uHi < 0 || vHi < 0 || uLo >= S || vLo >= S) return RunProof::Lit;  // off the map
    return sl.map->holdsOne(
               static_cast<int>(std::max(uLo, 0.0)), static_cast<int>(std::min(uHi, S - 1)),
               static_cast<int>(std::max(vLo, 0.0)), static_cast<int>(std::min(vHi, S - 1)))
               ? RunProof::Lit
               : RunProof::Mixed;
}

// Shades the main pass's pixels row by row as the rasterizer completes each band: the
// background, an outline hull's colour, or HBToon in batches of one material.
struct MainPassShader {
    const Scene& scene;
    const std::vector<Material>& materials;
    const FrameMeshes& fm;
    const std::vector<DrawInfo>& infos;
    std::vector<PreparedMaterial> prepared;
    std::vector<UniformLit> uniform;  // per material slot
    bool uniformRuns;                 // RenderOptions::uniformRuns
    ShadeBatchLight light;
    ShadowLookup shadowLookup;
    PixelSink& sink;
    PixelSink::Constant background;
    std::vector<PixelSink::Constant> outline;  // per material slot
    std::vector<uint32_t>* labels;             // per pixel, when asked for
    int width, height;
    // Per row, the pixels shaded, those of them lit without reading the shadow map, and those
    // given UniformLit's colour unshaded (RenderStats).
    struct RowCounts {
        uint64_t shaded = 0, provenLit = 0, uniform = 0;
    };
    std::vector<RowCounts> perRow;

    // The draw of triangle id `key` + 1.
    const DrawInfo& drawOf(uint32_t key) const {
        return *(std::upper_bound(infos.begin(), infos.end(), key,
                                  [](uint32_t k, const DrawInfo& d) { return k < d.idBase; }) -
                 1);
    }

    // Row y's pixels an outline hull won after row() shaded them: the ids of a view of what
    // draws occludedByOthers changed that are not BandView::kUnchanged.
    void over(int y, const uint32_t* idRow) {
        uint32_t* labelRow = labels ? labels->data() + static_cast<size_t>(y) * width : nullptr;
        for (int x = runEnd(idRow, 0, width, BandView::kUnchanged); x < width;) {
            const uint32_t id = idRow[x];
            const int end = runEnd(idRow, x + 1, width, id);
            const int slot = scene.meshes[drawOf(id - 1).mesh].materialSlot;
            sink.paint(x, end - x, y, outline[slot]);
            if (labelRow) std::fill_n(labelRow + x, end - x, pixelLabel(slot, ToonBand::Outline));
            x = runEnd(idRow, end, width, BandView::kUnchanged);
        }
    }

    static constexpr int kAhead = 24;
    // The shortest run runIsUniformLit() is tried on: a few hundred operations in double.
    static constexpr int kUniformRun = 16;
    // The most triangles a draw may have for addSixteen(): three indices each, addressed by
    // the gathers' signed 32-bit lanes.
    static constexpr uint32_t kSixteenMax = (uint32_t(1) << 31) / 3;
    void row(int y, unsigned thread, const uint32_t* idRow) {
        const float ndcY = 1.0f - 2.0f * (y + 0.5f) / height;
        // The draw of the last id seen, and its mesh.
        const DrawInfo* current = &infos.front();
        const MeshFrame* meshFrame = &fm.meshes[current->mesh];
        const uint32_t* indices = scene.meshes[current->mesh].indices.data();
        int slot = scene.meshes[current->mesh].materialSlot;
        // Counted locally: neighbouring rows' counters share cache lines.
        uint64_t shaded = 0, provenLit = 0, uniformLit = 0;
        uint32_t* labelRow = labels ? labels->data() + static_cast<size_t>(y) * width : nullptr;
        // Two batches in turn: one filling, and one located whose shadow texels are on their
        // way while the next fills and is located in turn.
        ToonRowBatch batches[2];
        ToonRowBatch* batch = &batches[0];
        ToonRowBatch* located = nullptr;
        int batchSlot = -1, locatedSlot = -1;
        auto finish = [&] {
            if (!located) return;
            finishBatch(*located, locatedSlot);
            if (materials[locatedSlot].receiveShadows && located->shadowAt.allLit)
                provenLit += static_cast<uint64_t>(located->count());
            sink.put(y, thread, *located);
            if (labelRow)
                for (int i = 0; i < located->count(); ++i)
                    labelRow[located->pixelX[i]] =
                        pixelLabel(locatedSlot, static_cast<ToonBand>(located->shade.band[i]));
            located->clear();
            located = nullptr;
        };
        auto flush = [&] {
            if (batch->count() == 0) return;
            locateBatch(*batch, batchSlot, ndcY);
            finish();
            located = batch;
            locatedSlot = batchSlot;
            batch = batch == &batches[0] ? &batches[1] : &batches[0];
        };
        // The loads of a pixel are a dependent chain (id, indices, vertices): the indices of
        // the pixel kAhead on are started early, and addPixel() follows with its vertices.
        auto prefetchIndicesAhead = [&](int x) {
            if (x + kAhead >= width) return;
            const uint32_t ahead = idRow[x + kAhead] - 1 - current->idBase;
            if (ahead < current->idEnd - current->idBase) __builtin_prefetch(&indices[ahead * 3]);
        };
        for (int x = 0, end; x < width; x = end) {
#if defined(__AVX512F__)
            // Sixteen pixels of the current draw's triangles, none starting a long run: added
            // together, as the loop below would add them one by one (most of a dense mesh's).
            if (x + 19 <= width && !current->outline &&
                current->idEnd - current->idBase < kSixteenMax &&
                (slot == batchSlot || batch->count() == 0) && batch->room() >= 16) {
                const __m512i ids = _mm512_loadu_si512(idRow + x);
                const __m512i keys =
                    _mm512_sub_epi32(ids, _mm512_set1_epi32(static_cast<int>(current->idBase + 1)));
                const __mmask16 inDraw = _mm512_cmplt_epu32_mask(
                    keys, _mm512_set1_epi32(static_cast<int>(current->idEnd - current->idBase)));
                const __mmask16 runs =
                    _mm512_cmpeq_epi32_mask(ids, _mm512_loadu_si512(idRow + x + 1)) &
                    _mm512_cmpeq_epi32_mask(ids, _mm512_loadu_si512(idRow + x + 2)) &
                    _mm512_cmpeq_epi32_mask(ids, _mm512_loadu_si512(idRow + x + 3));
                if (inDraw == 0xffff && runs == 0) {
                    // prefetchIndicesAhead() for the sixteen, written out: calling it here
                    // measured 5% slower shading (its bound and captures not hoisted).
                    for (int l = 0; l < 16 && x + kAhead + l < width; ++l) {
                        const uint32_t ahead = idRow[x + kAhead + l] - 1 - current->idBase;
                        if (ahead < current->idEnd - current->idBase)
                            __builtin_prefetch(&indices[ahead * 3]);
                    }
                    batchSlot = slot;
                    batch->addSixteen(x, *meshFrame, indices, keys);
                    shaded += 16;
                    end = x + 16;
                    continue;
                }
            }
#endif
            const uint32_t id = idRow[x];
            prefetchIndicesAhead(x);
            // Runs shorter than kLongRun go pixel by pixel: on a dense mesh their lengths are
            // a coin toss, and a branch each is not.
            end = x + 1;
            static_assert(ToonRowBatch::kLongRun == 4);
            if (x + 4 <= width &&
                ((idRow[x + 1] == id) & (idRow[x + 2] == id) & (idRow[x + 3] == id)))
                end = runEnd(idRow, x + 4, width, id);
            const int count = end - x;
            if (id == 0) {
                sink.put(x, count, y, thread, background);
                continue;
            }
            const uint32_t key = id - 1;
            if (key - current->idBase >= current->idEnd - current->idBase) {
                current = &drawOf(key);
                meshFrame = &fm.meshes[current->mesh];
                indices = scene.meshes[current->mesh].indices.data();
                slot = scene.meshes[current->mesh].materialSlot;
            }
            if (current->outline) {
                sink.put(x, count, y, thread, outline[slot]);
                if (labelRow) std::fill_n(labelRow + x, count, pixelLabel(slot, ToonBand::Outline));
                continue;
            }
            shaded += static_cast<uint64_t>(count);
            const uint32_t* idx = &indices[(key - current->idBase) * 3];
            // Pixels [from, to) of this triangle into the batch, as runs.
            auto batchRun = [&](int from, int to) {
                if (slot != batchSlot) {
                    flush();
                    batchSlot = slot;
                }
                while (from < to) {
                    if (batch->room() < ToonRowBatch::kLongRun) flush();
                    const int take = std::min(to - from, batch->room());
                    batch->addRun(from, take, *meshFrame, idx);
                    from += take;
                }
            };
            // A long run of a material that lights uniformly: its state's colour where proven.
            if (count >= kUniformRun && uniform[slot].possible && uniformRuns) {
                uniformRun(x, end, y, thread, ndcY, slot, *meshFrame, idx, labelRow, provenLit,
                           uniformLit, batchRun);
                continue;
            }
            if (count < ToonRowBatch::kLongRun) {
                if (slot != batchSlot) {
                    flush();
                    batchSlot = slot;
                }
                if (batch->room() == 0) flush();
                batch->addPixel(x, *meshFrame, idx);
                continue;
            }
            batchRun(x, end);
        }
        flush();
        finish();
        sink.endRow(y, thread);
        perRow[y] = {shaded, provenLit, uniformLit};
    }

    // Pixels [x0, x1) of row y, a long run of triangle `idx` of a UniformLit material: filled
    // with their state's colour where runIsUniformLit() proves it, counted in provenLit and
    // uniformLit; the rest handed to toBatch(from, to). A piece near the casters, or across a
    // highlight's or a rim's edge, is halved, both halves tried, and a half that fails halved
    // again only while the other is proven, down to kUniformRun pixels: where the casters
    // reached along the whole run (a ground drawn into the map), three proofs are all it costs.
    template <typename ToBatch>
    void uniformRun(int x0, int x1, int y, unsigned thread, float ndcY, int slot,
                    const MeshFrame& mf, const uint32_t* idx, uint32_t* labelRow,
                    uint64_t& provenLit, uint64_t& uniformLit, const ToBatch& toBatch) const {
        const MeshFrame::ShadeVertex* const v[3] = {&mf.shade[idx[0]], &mf.shade[idx[1]],
                                                    &mf.shade[idx[2]]};
        const bool receives = materials[slot].receiveShadows && shadowLookup.map;
        // Each piece's proof, with the state its colour is of.
        struct Piece {
            RunProof proof;
            int specular = 0, rim = 0;
        };
        auto prove = [&](int from, int to) {
            Piece piece;
            piece.proof =
                runIsUniformLit(v, from, to - 1, width, ndcY, uniform[slot],
                                receives ? &shadowLookup : nullptr, piece.specular, piece.rim);
            return piece;
        };
        auto fill = [&](int a, int b, const Piece& piece) {
            sink.put(a, b - a, y, thread, uniform[slot].color[piece.specular][piece.rim]);
            if (labelRow)
                std::fill_n(labelRow + a, b - a,
                            pixelLabel(slot, static_cast<ToonBand>(
                                                 uniform[slot].band[piece.specular][piece.rim])));
            if (receives) provenLit += static_cast<uint64_t>(b - a);
            uniformLit += static_cast<uint64_t>(b - a);
        };
        Piece piece = prove(x0, x1);
        int a = x0, b = x1;
        while (piece.proof == RunProof::Mixed && b - a >= 2 * kUniformRun) {
            const int mid = a + (b - a) / 2;
            const Piece left = prove(a, mid), right = prove(mid, b);
            const bool leftLit = left.proof == RunProof::Lit,
                       rightLit = right.proof == RunProof::Lit;
            if (leftLit) fill(a, mid, left);
            if (rightLit) fill(mid, b, right);
            if (leftLit && !rightLit) {
                a = mid;
                piece = right;
            } else if (rightLit && !leftLit) {
                b = mid;
                piece = left;
            } else {
                if (!leftLit) toBatch(a, mid);
                if (!rightLit) toBatch(mid, b);
                a = b;  // done
                break;
            }
        }
        if (a < b) {
            if (piece.proof == RunProof::Lit)
                fill(a, b, piece);
            else
                toBatch(a, b);
        }
    }

    // A batch's pixels interpolated, textured, and located in the shadow map; then, once the
    // texels have had time to arrive, shadowed and shaded.
    void locateBatch(ToonRowBatch& batch, int slot, float ndcY) const {
        const Material& mat = materials[slot];
        batch.interpolate(ndcY, width);
        batch.shade.textured = fm.slotTexture[slot] != nullptr;
        if (batch.shade.textured) batch.sampleTexture(*fm.slotTexture[slot], *mat.mainTex);
        if (mat.receiveShadows) shadowLookup.locate(batch.shade, batch.shadowAt);
    }
    void finishBatch(ToonRowBatch& batch, int slot) const {
        if (materials[slot].receiveShadows) shadowLookup.resolve(batch.shadowAt, batch.shade);
        shadeHBToonBatch(prepared[slot], light, batch.shade);
    }
};

// `ss` × `ss` samples per pixel averaged, into whichever output is wanted.
void resolveSamples(const Image& frame, int ss, int width, int height, Image* floatOut,
                    Image8* byteOut, ThreadPool& pool) {
    if (floatOut)
        *floatOut = Image(width, height, Image::Uninitialized{});
    else
        *byteOut = Image8(width, height);
    const float inv = 1.0f / float(ss * ss);
    pool.parallelFor(static_cast<size_t>(height), [&](size_t y, unsigned) {
        for (int x = 0; x < width; ++x) {
            float acc[4] = {0, 0, 0, 0};
            for (int sy = 0; sy < ss; ++sy)
                for (int sx = 0; sx < ss; ++sx) {
                    const float* p = frame.at(x * ss + sx, static_cast<int>(y) * ss + sy);
                    for (int c = 0; c < 4; ++c) acc[c] += p[c];
                }
            if (floatOut) {
                float* o = floatOut->at(x, static_cast<int>(y));
                for (int c = 0; c < 4; ++c) o[c] = acc[c] * inv;
            } else {
                uint8_t* o = byteOut->at(x, static_cast<int>(y));
                for (int c = 0; c < 4; ++c) o[c] = quantize8(acc[c] * inv);
            }
        }
    });
}

}  // namespace

struct Renderer::FrameBuffers {
    DepthTarget shadowMap;
    std::vector<MeshFrame> meshes;  // the last frame's, for their vertex buffers
    TextureCache textures;
    SmoothNormalsCache smoothNormals;
    // From reserve(), for the next frame of their size.
    Image8 image8;
    Image samples;
};

namespace {

// `reserved` when it has the size asked for (and then no longer), else a new image, made as
// Img(w, h, init...).
template <typename Img, typename... Init>
Img takeImage(Img& reserved, int w, int h, Init... init) {
    Img out = std::exchange(reserved, Img{});
    return out.width == w && out.height == h ? std::move(out) : Img(w, h, init...);
}

// What a frame refuses before it starts: bad options, or materials that are not the scene's
// slots.
void checkFrameInputs(const Scene& scene, const std::vector<Material>& materials,
                      const RenderOptions& options) {
    validateRenderOptions(options);
    if (materials.size() != scene.materialSlots.size())
        throw Error("internal: " + std::to_string(materials.size()) + " materials for " +
                    std::to_string(scene.materialSlots.size()) + " material slots");
}

}  // namespace

Renderer::Renderer(ThreadPool& pool)
    : pool_(pool), raster_(pool), buffers_(std::make_unique<FrameBuffers>()) {}
Renderer::~Renderer() = default;

Image Renderer::render(const Scene& scene, const std::vector<Material>& materials,
                       const RenderOptions& options, RenderStats* stats) {
    Image out;
    renderInto(scene, materials, options, stats, &out, nullptr);
    return out;
}

Image8 Renderer::render8(const Scene& scene, const std::vector<Material>& materials,
                         const RenderOptions& options, RenderStats* stats) {
    Image8 out;
    renderInto(scene, materials, options, stats, nullptr, &out);
    return out;
}

void Renderer::reserve(const Scene& scene, const std::vector<Material>& materials,
                       const RenderOptions& options, bool eightBit) {
    checkFrameInputs(scene, materials, options);
    const int ss = samplesPerSide(options);
    const int W = options.width * ss, H = options.height * ss;
    if (options.shadows)
        buffers_->shadowMap.reset(options.shadowMapSize, options.shadowMapSize, false);
    // Each draw's vertices in whichever pass has more, the draws as mainPassDraws() lists them
    // (the hulls, then every mesh); drawShadowMap() draws mesh d as draw d.
    std::vector<size_t> vertices;
    buffers_->meshes.resize(scene.meshes.size());
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        const MeshInstance& mesh = scene.meshes[i];
        MeshFrame& mf = buffers_->meshes[i];
        mf.shade.resize(mesh.objectPositions.size());
        if (materials[mesh.materialSlot].mainTex) mf.textureUv.resize(mesh.objectPositions.size());
        if (drawsHull(options, materials[mesh.materialSlot]))
            vertices.push_back(mesh.objectPositions.size());
    }
    const bool hulls = !vertices.empty();
    for (const MeshInstance& mesh : scene.meshes) vertices.push_back(mesh.objectPositions.size());
    if (options.shadows)
        for (size_t d = 0; d < scene.meshes.size(); ++d)
            vertices[d] = std::max(vertices[d], scene.meshes[d].objectPositions.size());
    raster_.reserve(W, H, hulls, vertices);
    if (eightBit && ss == 1)
        buffers_->image8 = Image8(W, H);
    else
        buffers_->samples = Image(W, H, Image::Uninitialized{});
}

void Renderer::renderInto(const Scene& scene, const std::vector<Material>& materials,
                          const RenderOptions& options, RenderStats* statsOut, Image* floatOut,
                          Image8* byteOut) {
    checkFrameInputs(scene, materials, options);
    RenderStats stats;
    const int ss = samplesPerSide(options);
    const int W = options.width * ss, H = options.height * ss;
    const Bounds bounds = parallelWorldBounds(scene, pool_);
    const FrameSetup frame = computeFrameSetup(scene, W, H, options.shadowMapSize, &bounds);

    auto t0 = Clock::now();
    FrameMeshes fm;
    prepareFrameMeshes(fm, scene, materials, options, frame, pool_, buffers_->meshes,
                       buffers_->textures, buffers_->smoothNormals, stats.textureMs);
    stats.vertexMs = msSince(t0);

    DepthTarget& shadowMap = buffers_->shadowMap;
    if (options.shadows) {
        auto ts = Clock::now();
        stats.shadowPass = drawShadowMap(scene, frame, options.shadowMapSize, raster_, shadowMap);
        stats.shadowMs = msSince(ts);
    }

    auto tm = Clock::now();
    const MainPassDraws pass = mainPassDraws(scene, materials, fm);
    const bool direct8 = byteOut && ss == 1;
    Image samples;
    if (direct8)
        *byteOut = takeImage(buffers_->image8, W, H);
    else
        samples = takeImage(buffers_->samples, W, H, Image::Uninitialized{});
    PixelSink sink(direct8 ? byteOut : nullptr, direct8 ? nullptr : &samples, pool_.threadCount());
    MainPassShader shader{
        scene,
        materials,
        fm,
        pass.infos,
        {},
        {},
        options.uniformRuns,
        {frame.shadingEye, scene.light.towardsLight, scene.light.radiance()},
        {options.shadows ? &shadowMap : nullptr, frame, options.shadowMapSize,
         scene.light.towardsLight},
        sink,
        PixelSink::constant(options.background ? glm::vec4(*options.background, 1) : glm::vec4(0)),
        {},
        ss == 1 ? options.labels : nullptr,
        W,
        H,
        std::vector<MainPassShader::RowCounts>(H)};
    for (const Material& m : materials) {
        shader.prepared.push_back(prepareMaterial(m));
        const size_t slot = shader.prepared.size() - 1;
        shader.uniform.emplace_back(shader.prepared.back(), shader.light,
                                    fm.slotTexture[slot] != nullptr);
        shader.outline.push_back(PixelSink::constant(glm::clamp(m.outlineColor, 0.0f, 1.0f)));
    }
    if (shader.labels) shader.labels->assign(static_cast<size_t>(W) * H, 0u);
    std::vector<double> shadeCpuMs(pool_.threadCount(), 0.0);
    const Rasterizer::BandSink over = [&](const BandView& band, unsigned thread) {
        const auto t = Clock::now();
        for (int r = 0; r < band.rows; ++r)
            shader.over(band.y0 + r, band.ids + static_cast<size_t>(r) * W);
        shadeCpuMs[thread] += msSince(t);
    };
    stats.mainPass = raster_.drawBands(
        pass.draws, W, H,
        [&](const BandView& band, unsigned thread) {
            const auto t = Clock::now();
            for (int r = 0; r < band.rows; ++r)
                shader.row(band.y0 + r, thread, band.ids + static_cast<size_t>(r) * W);
            streamFence();
            shadeCpuMs[thread] += msSince(t);
        },
        &over);
    stats.mainMs = msSince(tm);
    for (double t : shadeCpuMs) stats.shadeCpuMs += t;
    for (const MainPassShader::RowCounts& c : shader.perRow) {
        stats.shadedPixels += c.shaded;
        stats.provenLitPixels += c.provenLit;
        stats.uniformPixels += c.uniform;
    }

    auto tr = Clock::now();
    if (floatOut && ss == 1)
        *floatOut = std::move(samples);
    else if (!direct8)
        resolveSamples(samples, ss, options.width, options.height, floatOut, byteOut, pool_);
    stats.resolveMs = msSince(tr);
    buffers_->textures.endFrame();
    buffers_->smoothNormals.endFrame();
    buffers_->meshes = std::move(fm.meshes);
    if (statsOut) *statsOut = stats;
}

}  // namespace toonkit
