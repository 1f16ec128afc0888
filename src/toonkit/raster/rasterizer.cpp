#include "toonkit/raster/rasterizer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "toonkit/raster/binning.h"
#include "toonkit/util/stream_copy.h"
#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace toonkit {

void DepthTarget::reset(int w, int h, bool ids) {
    if (w != width || h != height) clearBands.clear();
    width = w;
    height = h;
    writeIds = ids;
    depth.resize(static_cast<size_t>(w) * h);
    if (ids)
        id.resize(static_cast<size_t>(w) * h);
    else
        id.clear();
}

bool DepthTarget::holdsOne(int x0, int x1, int y0, int y1) const {
    if (reachedLo.empty()) return false;
    const int last = static_cast<int>(reachedLo.size()) - 1;
    for (int r = std::max(y0, 0) / kReachRows; r <= std::min(y1 / kReachRows, last); ++r)
        if (reachedLo[r] <= reachedHi[r] && x0 <= reachedHi[r] && x1 >= reachedLo[r]) return false;
    return true;
}

namespace {

using binning::SetupTriangle;

// The first and last columns of `rows` rows of `width` depths where a depth is below 1, into
// lo and hi (lo > hi: none), scanning each row from both ends.
void columnsBelowOne(const float* depth, int rows, int width, int& lo, int& hi) {
    lo = std::numeric_limits<int>::max();
    hi = -1;
    for (int r = 0; r < rows; ++r) {
        const float* row = depth + static_cast<size_t>(r) * width;
        int x = 0;
#if defined(__AVX2__)
        const __m256 one = _mm256_set1_ps(1.0f);
        for (; x + 8 <= width; x += 8) {
            const unsigned below = static_cast<unsigned>(
                _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(row + x), one, _CMP_LT_OQ)));
            if (below) {
                x += std::countr_zero(below);
                break;
            }
        }
#endif
        while (x < width && !(row[x] < 1.0f)) ++x;
        if (x == width) continue;
        lo = std::min(lo, x);
        int e = width - 1;
#if defined(__AVX2__)
        for (; e - 7 > x; e -= 8) {
            const unsigned below = static_cast<unsigned>(
                _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(row + e - 7), one, _CMP_LT_OQ)));
            if (below) {
                e -= std::countl_zero(below << 24);
                break;
            }
        }
#endif
        while (!(row[e] < 1.0f)) --e;
        hi = std::max(hi, e);
    }
}

// The largest float below 1: what a staged frame's empty pixels hold (rasterizeBands()).
constexpr float kBelowOne = 0x1.fffffep-1f;

// Where a band's pixels go: rows from y0, `width` pixels apart (ids may be null).
struct BandBuffer {
    float* depth;
    uint32_t* ids;
    int width, y0;
};

}  // namespace

Rasterizer::Rasterizer(ThreadPool& pool) : pool_(pool) {}
Rasterizer::~Rasterizer() = default;

namespace {

using namespace binning;

// Projects vertices [first, first + count) of a draw, 64 at a time in branch-free loops the
// compiler vectorizes: the outcode against planeDistance()'s six planes (kNonFinite for
// overflowed geometry, which draws nothing rather than undefined pixels), and
// projectInside() where the code is 0.
void projectVertices(const DrawCall& draw, size_t first, size_t count, int width, int height,
                     ScreenVertex* out) {
    constexpr size_t kLanes = 64;
    const glm::mat4& M = draw.clipFromPosition;
    const VertexSource source = draw.vertexSource();
    const bool precomputed = source != VertexSource::Positions;
    const float fw = static_cast<float>(width), fh = static_cast<float>(height);
    for (size_t start = first; start < first + count; start += kLanes) {
        const size_t n = std::min(kLanes, first + count - start);
        float cx[kLanes], cy[kLanes], cz[kLanes], cw[kLanes];
        if (precomputed) {
            glm::vec4 computed[kLanes];
            const bool given = source == VertexSource::ClipPositions;
            const glm::vec4* clip = given ? &draw.clipPositions[start] : computed;
            if (!given) (*draw.clipPositionsOf)(start, n, computed);
            for (size_t i = 0; i < n; ++i) {
                const glm::vec4& c = clip[i];
                cx[i] = c.x;
                cy[i] = c.y;
                cz[i] = c.z;
                cw[i] = c.w;
            }
        } else {
            float px[kLanes], py[kLanes], pz[kLanes];
            for (size_t i = 0; i < n; ++i) {
                const glm::vec3& p = draw.positions[start + i];
                px[i] = p.x;
                py[i] = p.y;
                pz[i] = p.z;
            }
            // clipFromPosition × (p, 1) in glm's order of operations.
            for (size_t i = 0; i < n; ++i) {
                const float x = px[i], y = py[i], z = pz[i];
                cx[i] = (M[0][0] * x + M[1][0] * y) + (M[2][0] * z + M[3][0] * 1.0f);
                cy[i] = (M[0][1] * x + M[1][1] * y) + (M[2][1] * z + M[3][1] * 1.0f);
                cz[i] = (M[0][2] * x + M[1][2] * y) + (M[2][2] * z + M[3][2] * 1.0f);
                cw[i] = (M[0][3] * x + M[1][3] * y) + (M[2][3] * z + M[3][3] * 1.0f);
            }
        }
        int32_t sx[kLanes], sy[kLanes];
        float sz[kLanes];
        uint32_t code[kLanes];
        for (size_t i = 0; i < n; ++i) {
            const float x = cx[i], y = cy[i], z = cz[i], w = cw[i];
            auto finite = [](float v) {
                return (std::bit_cast<uint32_t>(v) & 0x7f800000u) != 0x7f800000u;
            };
            const bool ok =
                (int(finite(x)) & int(finite(y)) & int(finite(z)) & int(finite(w))) != 0;
            // planeDistance() 0 to 5, bit by bit.
            const uint32_t c = ((z + w < 0) ? 1u : 0u) | ((w - z < 0) ? 2u : 0u) |
                               ((kGuard * w - x < 0) ? 4u : 0u) | ((kGuard * w + x < 0) ? 8u : 0u) |
                               ((kGuard * w - y < 0) ? 16u : 0u) |
                               ((kGuard * w + y < 0) ? 32u : 0u);
            const uint32_t cc = ok ? c : kNonFinite;
            // projectInside(), on a safe stand-in where the vertex is not projected (so no
            // float-to-int conversion is out of range).
            const bool inside = cc == 0;
            const float invW = 1.0f / (inside ? w : 1.0f);
            const float fx = ((inside ? x : 0.0f) * invW * 0.5f + 0.5f) * fw;
            const float fy = (0.5f - (inside ? y : 0.0f) * invW * 0.5f) * fh;
            const float vx = fx * kSub, vy = fy * kSub;
            sx[i] = inside ? roundToInt(vx) : 0;
            sy[i] = inside ? roundToInt(vy) : 0;
            sz[i] = inside ? z * invW * 0.5f + 0.5f : 0.0f;
            code[i] = cc;
        }
#if defined(__AVX2__)
        // Past the cache (as util/stream_copy.h does), one 16-byte store per vertex straight
        // from the lanes: staging them for streamCopy() measured slower. ScreenVertex is
        // 16-byte aligned.
        for (size_t i = 0; i < n; ++i)
            _mm_stream_si128(reinterpret_cast<__m128i*>(&out[start + i]),
                             _mm_setr_epi32(sx[i], sy[i], std::bit_cast<int32_t>(sz[i]),
                                            static_cast<int32_t>(code[i])));
#else
        for (size_t i = 0; i < n; ++i) out[start + i] = ScreenVertex{sx[i], sy[i], sz[i], code[i]};
#endif
    }
    streamFence();
}

// The depth test: LESS, or with ByIdTies (where ids are written) LESS or equal with a lower
// id, which gives what submission order would have. And never in front of the near plane.
template <bool ByIdTies>
inline bool depthPasses(float z, float stored, uint32_t id, uint32_t storedId) {
    const bool nearer = ByIdTies ? (z < stored) | ((z == stored) & (id < storedId)) : z < stored;
    return nearer & (z >= 0.0f);
}

// Scans [minX, maxX] × [minY, maxY] of a small triangle (no edge value can overflow 32
// bits) a pixel at a time: the fallback of scanSmallAvx2() where AVX2 is not built in.
template <bool ByIdTies>
[[maybe_unused]] inline void scanSmall(const SetupTriangle& t, int minX, int minY, int maxX,
                                       int maxY, const BandBuffer& target, RasterStats& stats) {
    using Int = int32_t;
    Int row[3], stepX[3], stepY[3];
    edgeFunctions(t, minX, minY, row, stepX, stepY);
    const int W = target.width;
    float* depth = target.depth;
    uint32_t* ids = target.ids;
    uint64_t tested = 0, written = 0;
    for (int y = minY; y <= maxY; ++y) {
        Int e0 = row[0], e1 = row[1], e2 = row[2];
        size_t base = static_cast<size_t>(y - target.y0) * W;
        for (int x = minX; x <= maxX; ++x) {
            if ((e0 | e1 | e2) >= 0) {
                const float z =
                    t.z0 + static_cast<float>(e2) * t.dz1 + static_cast<float>(e0) * t.dz2;
                ++tested;
                if (depthPasses<ByIdTies>(z, depth[base + x], t.id, ByIdTies ? ids[base + x] : 0)) {
                    depth[base + x] = z;
                    if (ids) ids[base + x] = t.id;
                    ++written;
                }
            }
            e0 += stepX[0];
            e1 += stepX[1];
            e2 += stepX[2];
        }
        row[0] += stepY[0];
        row[1] += stepY[1];
        row[2] += stepY[2];
    }
    stats.fragmentsTested += tested;
    stats.fragmentsWritten += written;
}

#if defined(__AVX2__)
// scanSmall() eight pixels of a row at a time: the same integer edge values and
// the same float operations for depth, so the same pixels and bits, without a branch per
// pixel. Masked loads and stores keep it inside [minX, maxX].
template <bool ByIdTies>
inline void scanSmallAvx2(const SetupTriangle& t, int minX, int minY, int maxX, int maxY,
                          const BandBuffer& target, RasterStats& stats) {
    int32_t row[3], stepX[3], stepY[3];
    edgeFunctions(t, minX, minY, row, stepX, stepY);
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256i laneStep0 = _mm256_mullo_epi32(lane, _mm256_set1_epi32(stepX[0]));
    const __m256i laneStep1 = _mm256_mullo_epi32(lane, _mm256_set1_epi32(stepX[1]));
    const __m256i laneStep2 = _mm256_mullo_epi32(lane, _mm256_set1_epi32(stepX[2]));
    const __m256i block0 = _mm256_set1_epi32(stepX[0] * 8),
                  block1 = _mm256_set1_epi32(stepX[1] * 8),
                  block2 = _mm256_set1_epi32(stepX[2] * 8);
    const __m256 z0 = _mm256_set1_ps(t.z0), dz1 = _mm256_set1_ps(t.dz1),
                 dz2 = _mm256_set1_ps(t.dz2);
    const __m256 zero = _mm256_setzero_ps();
    const __m256i id = _mm256_set1_epi32(static_cast<int32_t>(t.id));
    const __m256i minusOne = _mm256_set1_epi32(-1);
    const int W = target.width;
    float* depth = target.depth;
    uint32_t* ids = target.ids;
    uint64_t tested = 0, written = 0;
    for (int y = minY; y <= maxY; ++y) {
        __m256i e0 = _mm256_add_epi32(_mm256_set1_epi32(row[0]), laneStep0);
        __m256i e1 = _mm256_add_epi32(_mm256_set1_epi32(row[1]), laneStep1);
        __m256i e2 = _mm256_add_epi32(_mm256_set1_epi32(row[2]), laneStep2);
        const size_t base = static_cast<size_t>(y - target.y0) * W;
        for (int x = minX; x <= maxX; x += 8) {
            const __m256i inRange = _mm256_cmpgt_epi32(_mm256_set1_epi32(maxX - x + 1), lane);
            const __m256i inside = _mm256_and_si256(
                inRange,
                _mm256_cmpgt_epi32(_mm256_or_si256(_mm256_or_si256(e0, e1), e2), minusOne));
            const int insideBits = _mm256_movemask_ps(_mm256_castsi256_ps(inside));
            if (insideBits) {
                const __m256 z =
                    _mm256_add_ps(_mm256_add_ps(z0, _mm256_mul_ps(_mm256_cvtepi32_ps(e2), dz1)),
                                  _mm256_mul_ps(_mm256_cvtepi32_ps(e0), dz2));
                float* d = depth + base + x;
                const __m256 stored = _mm256_maskload_ps(d, inside);
                __m256 nearer = _mm256_cmp_ps(z, stored, _CMP_LT_OQ);
                if constexpr (ByIdTies) {
                    const __m256i storedId =
                        _mm256_maskload_epi32(reinterpret_cast<const int*>(ids + base + x), inside);
                    nearer = _mm256_or_ps(
                        nearer,
                        _mm256_and_ps(_mm256_cmp_ps(z, stored, _CMP_EQ_OQ),
                                      _mm256_castsi256_ps(_mm256_cmpgt_epi32(storedId, id))));
                }
                const __m256 pass =
                    _mm256_and_ps(_mm256_castsi256_ps(inside),
                                  _mm256_and_ps(nearer, _mm256_cmp_ps(z, zero, _CMP_GE_OQ)));
                const __m256i passMask = _mm256_castps_si256(pass);
                _mm256_maskstore_ps(d, passMask, z);
                if (ids)
                    _mm256_maskstore_epi32(reinterpret_cast<int*>(ids + base + x), passMask, id);
                tested += static_cast<unsigned>(__builtin_popcount(insideBits));
                written += static_cast<unsigned>(__builtin_popcount(_mm256_movemask_ps(pass)));
            }
            e0 = _mm256_add_epi32(e0, block0);
            e1 = _mm256_add_epi32(e1, block1);
            e2 = _mm256_add_epi32(e2, block2);
        }
        row[0] += stepY[0];
        row[1] += stepY[1];
        row[2] += stepY[2];
    }
    stats.fragmentsTested += tested;
    stats.fragmentsWritten += written;
}
#endif

// One row of a large triangle: the depth test over the covered span [k0, k1] (pixels from
// the row's first), depth from the plane. Branch-free so that it vectorizes.
template <bool WriteIds, bool ByIdTies>
inline uint64_t fillSpan(float* __restrict depth, uint32_t* __restrict ids, int k0, int k1,
                         float zRow, float dzdx, uint32_t id) {
    uint64_t written = 0;
    for (int k = k0; k <= k1; ++k) {
        const float z = zRow + dzdx * static_cast<float>(k);
        const bool pass = depthPasses<ByIdTies>(z, depth[k], id, ByIdTies ? ids[k] : 0);
        depth[k] = pass ? z : depth[k];
        if constexpr (WriteIds) ids[k] = pass ? id : ids[k];
        written += pass;
    }
    return written;
}

// Triangles of 64 px and more: per row, the span where all three edge functions pass,
// solved exactly in 64-bit integers, then a vectorized depth test along it.
template <bool ByIdTies>
inline void scanLarge(const SetupTriangle& t, int minX, int minY, int maxX, int maxY,
                      const BandBuffer& target, RasterStats& stats) {
    int64_t row[3], stepX[3], stepY[3];
    edgeFunctions(t, minX, minY, row, stepX, stepY);
    const float dzdx = static_cast<float>(stepX[2]) * t.dz1 + static_cast<float>(stepX[0]) * t.dz2;
    const int W = target.width;
    float* depth = target.depth;
    uint32_t* ids = target.ids;
    uint64_t tested = 0, written = 0;
    const int64_t last = maxX - minX;
    for (int y = minY; y <= maxY; ++y) {
        int64_t k0 = 0, k1 = last;
        for (int e = 0; e < 3 && k0 <= k1; ++e) {
            const int64_t R = row[e], S = stepX[e];  // E(k) = R + k S >= 0
            if (S > 0) {
                if (R < 0) k0 = std::max(k0, (-R + S - 1) / S);
            } else if (S < 0) {
                if (R < 0)
                    k1 = -1;
                else
                    k1 = std::min(k1, R / -S);
            } else if (R < 0) {
                k1 = -1;
            }
        }
        if (k0 <= k1) {
            const float zRow =
                t.z0 + static_cast<float>(row[2]) * t.dz1 + static_cast<float>(row[0]) * t.dz2;
            const size_t base = static_cast<size_t>(y - target.y0) * W + minX;
            written += ids ? fillSpan<true, ByIdTies>(depth + base, ids + base, int(k0), int(k1),
                                                      zRow, dzdx, t.id)
                           : fillSpan<false, false>(depth + base, nullptr, int(k0), int(k1), zRow,
                                                    dzdx, t.id);
            tested += static_cast<uint64_t>(k1 - k0 + 1);
        }
        row[0] += stepY[0];
        row[1] += stepY[1];
        row[2] += stepY[2];
    }
    stats.fragmentsTested += tested;
    stats.fragmentsWritten += written;
}

// Rasterizes the rows [y0, y1] of one set-up triangle.
template <bool ByIdTies>
inline void scanRows(const SetupTriangle& t, int y0, int y1, const BandBuffer& target,
                     RasterStats& stats) {
    const int minY = std::max<int>(t.minY, y0), maxY = std::min<int>(t.maxY, y1);
    if (minY > maxY) return;
#if defined(__AVX2__)
    if (t.small) scanSmallAvx2<ByIdTies>(t, t.minX, minY, t.maxX, maxY, target, stats);
#else
    if (t.small) scanSmall<ByIdTies>(t, t.minX, minY, t.maxX, maxY, target, stats);
#endif
    else
        scanLarge<ByIdTies>(t, t.minX, minY, t.maxX, maxY, target, stats);
}

// Phase two for one band of rows: every chunk's triangles in order.
template <bool ByIdTies>
void rasterBand(std::span<const Rasterizer::Chunk> chunks, int band, int width, int height,
                const BandBuffer& target, RasterStats& stats) {
    const int y0 = band * Rasterizer::kBandHeight,
              y1 = std::min(height, y0 + Rasterizer::kBandHeight) - 1;
    // The fragments' counts in registers: counted in `stats`, each fragment's add would wait
    // for the previous one's store.
    uint64_t fragmentsTested = 0, fragmentsWritten = 0;
    for (const auto& c : chunks) {
        const DrawCall& draw = *c.draw;
        const uint32_t end = c.binOffsets[band + 1];
        for (uint32_t k = c.binOffsets[band]; k < end; ++k) {
            // The loads of a triangle are a dependent chain (reference, indices, vertices):
            // start the vertices of the one 8 ahead and the indices of the one 16 ahead.
            // (A fragment's depth word may pass for a triangle here; it is in range, and a
            // prefetch changes nothing but the cache.)
            if (k + 16 < end && c.binned[k + 16] < c.triangleCount)
                __builtin_prefetch(&draw.indices[(c.firstTriangle + c.binned[k + 16]) * 3]);
            if (k + 8 < end && c.binned[k + 8] < c.triangleCount) {
                const uint32_t* ahead = &draw.indices[(c.firstTriangle + c.binned[k + 8]) * 3];
                __builtin_prefetch(&c.screen[ahead[0]]);
                __builtin_prefetch(&c.screen[ahead[1]]);
                __builtin_prefetch(&c.screen[ahead[2]]);
            }
            const uint32_t ref = c.binned[k];
            if ((ref & kFragment) == kFragment) {
                const float z = std::bit_cast<float>(c.binned[++k]);
                const uint32_t pixel = ref & ((1u << kFragmentPixelBits) - 1);
                const float stored = target.depth[pixel];
                const uint32_t id = draw.idBase + static_cast<uint32_t>(c.firstTriangle) +
                                    ((ref & ~kFragment) >> kFragmentPixelBits) + 1;
                const bool pass =
                    depthPasses<ByIdTies>(z, stored, id, ByIdTies ? target.ids[pixel] : 0);
                target.depth[pixel] = pass ? z : stored;
                if (target.ids) target.ids[pixel] = pass ? id : target.ids[pixel];
                ++fragmentsTested;
                fragmentsWritten += pass;
                continue;
            }
            if (ref & kClipped) {
                scanRows<ByIdTies>(c.clipped[ref & ~kClipped], y0, y1, target, stats);
                continue;
            }
            const size_t tri = c.firstTriangle + ref;
            const uint32_t* idx = &draw.indices[tri * 3];
            const ScreenVertex &a = c.screen[idx[0]], &b = c.screen[idx[1]], &v = c.screen[idx[2]];
            int32_t X[3] = {a.x, b.x, v.x}, Y[3] = {a.y, b.y, v.y};
            float Z[3] = {a.z, b.z, v.z};
            const PixelBounds px = pixelBounds(X, Y, width, height);
            const SetupTriangle t =
                setUp(X, Y, Z, signedArea(X, Y), px, draw.idBase + static_cast<uint32_t>(tri) + 1);
            scanRows<ByIdTies>(t, y0, y1, target, stats);
        }
    }
    stats.fragmentsTested += fragmentsTested;
    stats.fragmentsWritten += fragmentsWritten;
}

// CoarseDepth of the rows [y0, y0 + rows) of a band just drawn (y0 a multiple of the tile):
// a block of columns at a time, the farthest of each column over the tile's rows first (a
// loop that vectorizes), then of each tile's columns. Depths are never NaN, and the tiles
// are only compared with, so which zero a maximum keeps does not matter.
void farthestPerTile(const float* depth, int y0, int rows, int width, float* farthest, int tilesX) {
    constexpr int kTile = 1 << Rasterizer::CoarseDepth::kTileShift;
    constexpr int kBlock = 8 * kTile;
    for (int r0 = 0; r0 < rows; r0 += kTile) {
        float* out = farthest + static_cast<size_t>((y0 + r0) / kTile) * tilesX;
        const int r1 = std::min(rows, r0 + kTile);
        for (int x0 = 0; x0 < width; x0 += kBlock) {
            const int n = std::min(kBlock, width - x0);
            float column[kBlock] = {};
            // Values, not std::max()'s references, so that the loops become vector maxima.
            auto farther = [](float a, float b) { return a < b ? b : a; };
            for (int r = r0; r < r1; ++r) {
                const float* __restrict row = depth + static_cast<size_t>(r) * width + x0;
                if (n == kBlock)
                    for (int i = 0; i < kBlock; ++i) column[i] = farther(column[i], row[i]);
                else
                    for (int i = 0; i < n; ++i) column[i] = farther(column[i], row[i]);
            }
            for (int t = 0; t * kTile < n; ++t) {
                float m = 0.0f;
                for (int i = t * kTile; i < std::min(n, (t + 1) * kTile); ++i)
                    m = farther(m, column[i]);
                out[x0 / kTile + t] = m;
            }
        }
    }
}

}  // namespace

bool Rasterizer::triangleCulled(const DrawCall& draw, size_t triangle, int width, int height) {
    ScreenVertex v[3];
    for (int i = 0; i < 3; ++i) {
        DrawCall one = draw;
        const uint32_t index = draw.indices[triangle * 3 + i];
        const bool fromPositions = draw.vertexSource() == VertexSource::Positions;
        const glm::vec4 clip = fromPositions ? glm::vec4(0) : clipPosition(draw, index);
        if (fromPositions) {
            one.positions = draw.positions.subspan(index, 1);
        } else {
            one.clipPositionsOf = nullptr;
            one.clipPositions = std::span<const glm::vec4>(&clip, 1);
        }
        projectVertices(one, 0, 1, width, height, &v[i]);
    }
    if (v[0].code | v[1].code | v[2].code) return false;
    const int32_t X[3] = {v[0].x, v[1].x, v[2].x}, Y[3] = {v[0].y, v[1].y, v[2].y};
    return culled(signedArea(X, Y), draw);
}

bool Rasterizer::clusterCulled(const DrawCall& draw, size_t cluster, int width, int height) {
    return ClusterCuller(draw, width, height).culls(draw.clusters[cluster]);
}

RasterStats Rasterizer::draw(std::span<const DrawCall> draws, DepthTarget& target) {
    return run(draws, target.width, target.height, &target, nullptr, nullptr);
}

RasterStats Rasterizer::drawBands(std::span<const DrawCall> draws, int width, int height,
                                  const BandSink& sink, const BandSink* over) {
    return run(draws, width, height, nullptr, &sink, over);
}

RasterStats Rasterizer::run(std::span<const DrawCall> draws, int width, int height,
                            DepthTarget* target, const BandSink* sink, const BandSink* over) {
    const int bands = (height + kBandHeight - 1) / kBandHeight;
    using Clock = std::chrono::steady_clock;
    auto ms = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double, std::milli>(b - a).count();
    };
    // Where ids are written a depth tie goes to the lower id, which is submission order only
    // while ids ascend with it (occludedByOthers draws aside, which are drawn after the rest).
    if (sink || (target && target->writeIds)) {
        uint64_t next = 0;
        for (size_t d = 0; d < draws.size(); ++d) {
            if (draws[d].occludedByOthers) continue;
            if (draws[d].idBase < next)
                throw std::logic_error("internal: draw " + std::to_string(d) +
                                       "'s ids do not follow the previous draw's");
            next = uint64_t(draws[d].idBase) + draws[d].indices.size() / 3;
        }
        if (next >= BandView::kUnchanged)
            throw std::logic_error("internal: ids reach BandView::kUnchanged");
    }
    // Binning indexes a run's decision by its first triangle, and decideRuns() marks the
    // vertices a run reads from runVertices: both need one entry per run.
    for (size_t d = 0; d < draws.size(); ++d) {
        const size_t runs =
            (draws[d].indices.size() / 3 + kClusterTriangles - 1) / kClusterTriangles;
        if (!draws[d].clusters.empty() && draws[d].clusters.size() != runs)
            throw std::logic_error("internal: draw " + std::to_string(d) + " has " +
                                   std::to_string(draws[d].clusters.size()) + " clusters for " +
                                   std::to_string(runs) + " runs of triangles");
        if (!draws[d].runVertices.empty() &&
            draws[d].runVertices.size() != draws[d].clusters.size())
            throw std::logic_error("internal: draw " + std::to_string(d) + " has " +
                                   std::to_string(draws[d].runVertices.size()) +
                                   " runVertices for " + std::to_string(draws[d].clusters.size()) +
                                   " clusters");
    }
    RasterStats total;
    const auto t0 = Clock::now();
    decideRuns(draws, width, height);
    projectAll(draws, width, height);
    const auto t1 = Clock::now();
    total.projectMs = ms(t0, t1);
    // Chunks in draw order, those of draws occludedByOthers after all the others.
    const auto [all, first] = buildChunks(draws);
    if (first == all.size()) {
        binChunks(all, width, height, bands, nullptr);
        const auto t2 = Clock::now();
        rasterizeBands<false>(all, width, height, target, sink, nullptr, 0, total);
        total.binMs = ms(t1, t2);
        total.rasterMs = ms(t2, Clock::now());
    } else {
        if (target && !target->writeIds)
            throw std::logic_error("internal: occludedByOthers needs a target that keeps ids");
        if (sink && !over)
            throw std::logic_error("internal: occludedByOthers needs drawBands()'s `over`");
        // What comes first, drawn whole into a frame-sized buffer, and its tiles' farthest
        // depth; then the rest, binned against those tiles and drawn over it.
        constexpr int kTileMask = (1 << CoarseDepth::kTileShift) - 1;
        CoarseDepth coarse;
        coarse.tilesX = (width + kTileMask) >> CoarseDepth::kTileShift;
        coarse_.resize(static_cast<size_t>(coarse.tilesX) *
                       ((height + kTileMask) >> CoarseDepth::kTileShift));
        coarse.farthest = coarse_.data();
        binChunks(all.first(first), width, height, bands, nullptr);
        const auto t2 = Clock::now();
        rasterizeBands<false>(all.first(first), width, height, target, sink, coarse_.data(),
                              coarse.tilesX, total);
        const auto t3 = Clock::now();
        binChunks(all.subspan(first), width, height, bands, &coarse);
        const auto t4 = Clock::now();
        rasterizeBands<true>(all.subspan(first), width, height, target, over, nullptr, 0, total);
        total.binMs = ms(t1, t2) + ms(t3, t4);
        total.rasterMs = ms(t2, t3) + ms(t4, Clock::now());
    }
    for (const auto& c : all) {
        total.trianglesIn += c.stats.trianglesIn;
        total.trianglesSetUp += c.stats.trianglesSetUp;
        total.trianglesClusterCulled += c.stats.trianglesClusterCulled;
        total.trianglesOccluded += c.stats.trianglesOccluded;
        total.trianglesOccludedWhole += c.stats.trianglesOccludedWhole;
    }
    return total;
}

void Rasterizer::reserve(int width, int height, bool staged, std::span<const size_t> vertices) {
    if (staged) frameDepth_.resize(static_cast<size_t>(width) * height);
    if (screen_.size() < vertices.size()) screen_.resize(vertices.size());
    for (size_t d = 0; d < vertices.size(); ++d)
        if (screen_[d].size() < vertices[d]) screen_[d].resize(vertices[d]);
}

// Which runs of each draw its ClusterCuller proves culled, decided once a frame, in parallel:
// binning skips them unread, and a vertex only they read is neither projected nor handed
// to DrawCall::beforeProject (a sphere's far half, about half of its vertices).
void Rasterizer::decideRuns(std::span<const DrawCall> draws, int width, int height) {
    cullers_.clear();
    cullers_.reserve(draws.size());
    runCulled_.resize(draws.size());
    neededBlocks_.resize(draws.size());
    struct Block {
        size_t draw, first, count;
    };
    constexpr size_t kRuns = 512;
    std::vector<Block> blocks;
    for (size_t d = 0; d < draws.size(); ++d) {
        cullers_.emplace_back(draws[d], width, height);
        runCulled_[d].clear();
        neededBlocks_[d].clear();
        if (!cullers_[d].enabled) continue;
        const size_t runs = draws[d].clusters.size(), n = draws[d].vertices();
        runCulled_[d].resize(runs);
        if (!draws[d].runVertices.empty() && n > 0)  // one per run, run() checked
            neededBlocks_[d].assign((n + kNeedBlock - 1) / kNeedBlock, 0);
        for (size_t first = 0; first < runs; first += kRuns)
            blocks.push_back({d, first, std::min(kRuns, runs - first)});
    }
    pool_.parallelFor(blocks.size(), [&](size_t i, unsigned) {
        const Block& b = blocks[i];
        const DrawCall& draw = draws[b.draw];
        const size_t n = draw.vertices();
        uint8_t* needed = neededBlocks_[b.draw].empty() ? nullptr : neededBlocks_[b.draw].data();
        for (size_t k = b.first; k < b.first + b.count; ++k) {
            const bool culled = cullers_[b.draw].culls(draw.clusters[k]);
            runCulled_[b.draw][k] = culled ? 1 : 0;
            if (culled || !needed) continue;
            // Runs of other blocks mark the same vertex blocks: the same byte, atomically.
            const RunVertices& run = draw.runVertices[k];
            for (int s = 0; s < run.count; ++s) {
                const size_t last = std::min<size_t>(run.last[s], n - 1);
                for (size_t v = std::min<size_t>(run.first[s], n - 1) / kNeedBlock;
                     v <= last / kNeedBlock; ++v)
                    std::atomic_ref<uint8_t>(needed[v]).store(1, std::memory_order_relaxed);
            }
        }
    });
}

namespace {

// The first stretch [a, e) of vertices from `from` on, before `end`, whose blocks of
// kNeedBlock `needed` marks (all of them when it is empty); a == end when none is left.
// `from` is a multiple of kNeedBlock.
std::pair<size_t, size_t> neededRange(const std::vector<uint8_t>& needed, size_t from, size_t end,
                                      size_t block) {
    if (needed.empty()) return {from, end};
    size_t a = from;
    while (a < end && !needed[a / block]) a += block;
    if (a >= end) return {end, end};
    size_t e = a;
    while (e < end && needed[e / block]) e += block;
    return {a, std::min(e, end)};
}

}  // namespace

// Every vertex projected once, in blocks across the threads: a draw's blocks with those of
// the draws projected with it (DrawCall::projectWith), stretch by stretch of kStretch
// vertices, each after its DrawCall::beforeProject, so that what they read stays in cache.
// Of a draw whose runs decideRuns() decided, only the blocks of kNeedBlock vertices that a run
// it did not cull reads.
void Rasterizer::projectAll(std::span<const DrawCall> draws, int width, int height) {
    // Never shrunk: a pass of fewer draws keeps the buffers reserve() sized and a previous
    // frame faulted in for another pass of more.
    if (screen_.size() < draws.size()) screen_.resize(draws.size());
    struct Block {
        size_t draw, first, count;
    };
    constexpr size_t kBlock = 16384, kStretch = 2048;
    std::vector<Block> blocks;
    std::vector<std::vector<size_t>> with(draws.size());  // the draws projected with each
    for (size_t d = 0; d < draws.size(); ++d) {
        const DrawCall& draw = draws[d];
        const int sources = !draw.positions.empty() + !draw.clipPositions.empty() +
                            (draw.clipPositionsOf != nullptr);
        if (sources > 1)
            throw std::logic_error(
                "internal: draw " + std::to_string(d) + " gives " + std::to_string(sources) +
                " vertex sources; a draw gives positions, clipPositions or clipPositionsOf");
        const size_t n = draw.vertices();
        screen_[d].resize(n);
        if (draw.projectWith >= 0) {
            const size_t lead = static_cast<size_t>(draw.projectWith);
            if (lead >= draws.size() || lead == d || draws[lead].projectWith >= 0 ||
                draws[lead].vertices() != n || draw.beforeProject)
                throw std::logic_error("internal: draw " + std::to_string(d) +
                                       " is projected with a draw it cannot follow");
            with[lead].push_back(d);
            continue;
        }
        for (size_t first = 0; first < n; first += kBlock)
            blocks.push_back({d, first, std::min(kBlock, n - first)});
    }
    pool_.parallelFor(blocks.size(), [&](size_t i, unsigned) {
        const Block& b = blocks[i];
        const DrawCall& draw = draws[b.draw];
        const std::vector<uint8_t>& needed = neededBlocks_[b.draw];
        for (size_t first = b.first; first < b.first + b.count; first += kStretch) {
            const size_t count = std::min(kStretch, b.first + b.count - first);
            const size_t end = first + count;
            for (auto r = neededRange(needed, first, end, kNeedBlock); r.first < end;
                 r = neededRange(needed, r.second, end, kNeedBlock)) {
                const size_t n = r.second - r.first;
                if (draw.beforeProject) (*draw.beforeProject)(r.first, n);
                projectVertices(draw, r.first, n, width, height, screen_[b.draw].data());
            }
            for (size_t f : with[b.draw])
                projectVertices(draws[f], first, count, width, height, screen_[f].data());
        }
    });
}

// Small chunks keep each chunk's bands few, so a band skips most references quickly.
// Returns the draw's chunks and how many come before those of draws occludedByOthers.
std::pair<std::span<Rasterizer::Chunk>, size_t> Rasterizer::buildChunks(
    std::span<const DrawCall> draws) {
    size_t count = 0;
    for (const auto& d : draws)
        count += (d.indices.size() / 3 + kChunkTriangles - 1) / kChunkTriangles;
    if (chunks_.size() < count) chunks_.resize(count);
    size_t ci = 0, first = 0;
    for (const bool occluded : {false, true}) {
        for (size_t d = 0; d < draws.size(); ++d) {
            if (draws[d].occludedByOthers != occluded) continue;
            const size_t n = draws[d].indices.size() / 3;
            for (size_t start = 0; start < n; start += kChunkTriangles) {
                Chunk& c = chunks_[ci++];
                c.draw = &draws[d];
                c.runCulled = runCulled_[d].empty() ? nullptr : runCulled_[d].data();
                c.screen = screen_[d].data();
                c.firstTriangle = start;
                c.triangleCount = std::min(kChunkTriangles, n - start);
                c.stats = {};
            }
        }
        if (!occluded) first = ci;
    }
    return {std::span<Chunk>(chunks_.data(), count), first};
}

void Rasterizer::binChunks(std::span<Chunk> chunks, int width, int height, int bands,
                           const CoarseDepth* coarse) {
    binScratch_.resize(pool_.threadCount());
    pool_.parallelFor(chunks.size(), [&](size_t i, unsigned thread) {
        binChunk(chunks[i], binScratch_[thread], width, height, bands, coarse);
    });
}

// Phase two, band by band across the threads, into `target`, or a band-sized buffer per thread
// handed to `sink`. When draws occludedByOthers come later (farthestOut, with each band's
// CoarseDepth tiles, tilesX to a row), the depth goes to a frame-sized buffer (or `target`) too,
// and those draws (OverFirstStage) are drawn over it: in `target`, or with their ids in a band
// buffer that starts as BandView::kUnchanged, handed to `sink` where they won a pixel.
template <bool OverFirstStage>
void Rasterizer::rasterizeBands(std::span<const Chunk> chunks, int width, int height,
                                DepthTarget* target, const BandSink* sink, float* farthestOut,
                                int tilesX, RasterStats& total) {
    const int bands = (height + kBandHeight - 1) / kBandHeight;
    const bool staged = OverFirstStage || farthestOut;
    std::vector<RasterStats> bandStats(static_cast<size_t>(bands));
    const size_t bandPixels = static_cast<size_t>(kBandHeight) * width;
    if (staged && !target) frameDepth_.resize(static_cast<size_t>(width) * height);
    const bool keepIds = !target || target->writeIds;
    const bool keepClear = !OverFirstStage && target && target->keepClearBands && !keepIds;
    if (target && (!keepClear || target->clearBands.size() != static_cast<size_t>(bands)))
        target->clearBands.assign(keepClear ? static_cast<size_t>(bands) : 0, 0);
    static_assert(kBandHeight % DepthTarget::kReachRows == 0);
    constexpr int kReachPerBand = kBandHeight / DepthTarget::kReachRows;
    if (target) {
        const size_t reach = keepClear ? static_cast<size_t>(bands) * kReachPerBand : 0;
        target->reachedLo.assign(reach, std::numeric_limits<int>::max());
        target->reachedHi.assign(reach, -1);
    }
    scratch_.resize(pool_.threadCount());
    for (auto& sc : scratch_) {
        sc.depth.resize(bandPixels);
        if (keepIds) sc.ids.resize(bandPixels);
    }
    pool_.parallelFor(bandStats.size(), [&](size_t band, unsigned thread) {
        RasterStats local;  // neighbouring bands' counters share cache lines
        const int y0 = static_cast<int>(band) * kBandHeight,
                  rows = std::min(kBandHeight, height - y0);
        const size_t offset = static_cast<size_t>(y0) * width,
                     pixels = static_cast<size_t>(rows) * width;
        if (keepClear) {
            const bool empty = std::all_of(chunks.begin(), chunks.end(), [&](const Chunk& c) {
                return c.binOffsets[band] == c.binOffsets[band + 1];
            });
            if (empty && target->clearBands[band]) return;  // still all 1 from the last draw
            target->clearBands[band] = empty;
        }
        // Where the band's depth and ids end up (nowhere when only `sink` sees them).
        float* outDepth = nullptr;
        uint32_t* outIds = nullptr;
        if (target) {
            outDepth = target->depth.data() + offset;
            outIds = target->writeIds ? target->id.data() + offset : nullptr;
        } else if (staged) {
            outDepth = frameDepth_.data() + offset;
        }
        // A band drawn from clear goes into a band-sized buffer per thread, cleared and kept
        // in cache, then streamed out whole (an ordinary store that missed the cache would
        // first read the line it clears); one drawn over the first stage's, in place, but for
        // the ids of a band handed to `sink`.
        float* depth = scratch_[thread].depth.data();
        uint32_t* ids = keepIds ? scratch_[thread].ids.data() : nullptr;
        if (OverFirstStage) {
            depth = outDepth;
            if (target)
                ids = outIds;
            else
                std::fill_n(ids, pixels, BandView::kUnchanged);
        } else {
            std::fill_n(depth, pixels, 1.0f);
            if (ids) std::fill_n(ids, pixels, 0u);
        }
        // Where ids are written, the lower id wins a tie: what submission order gives (ids
        // ascend with it, run() checks), whatever order binning listed fragments in.
        if (ids)
            rasterBand<true>(chunks, static_cast<int>(band), width, height,
                             BandBuffer{depth, ids, width, y0}, local);
        else
            rasterBand<false>(chunks, static_cast<int>(band), width, height,
                              BandBuffer{depth, ids, width, y0}, local);
        if (farthestOut) farthestPerTile(depth, y0, rows, width, farthestOut, tilesX);
        if (keepClear)
            for (int k = 0; k < kReachPerBand && k * DepthTarget::kReachRows < rows; ++k) {
                const size_t r = band * kReachPerBand + static_cast<size_t>(k);
                columnsBelowOne(
                    depth + static_cast<size_t>(k) * DepthTarget::kReachRows * width,
                    std::min(DepthTarget::kReachRows, rows - k * DepthTarget::kReachRows), width,
                    target->reachedLo[r], target->reachedHi[r]);
            }
        if (sink && (!OverFirstStage || local.fragmentsWritten))
            (*sink)(BandView{y0, rows, width, depth, ids}, thread);
        if (!OverFirstStage && outDepth) {
            if (target) {
                streamCopy(depth, pixels, outDepth);
                if (outIds) streamCopy(ids, pixels, outIds);
            } else {
                // Without the first stage's ids, an empty pixel keeps the largest depth
                // below 1 instead: a fragment at 1 loses to it, as to empty (id 0), and any
                // nearer one wins, as it would from empty (which kUnchanged's tie would
                // give a fragment at 1). Every depth drawn is below 1, so no other changes.
                streamCopyAtMost(depth, pixels, outDepth, kBelowOne);
            }
            streamFence();
        }
        bandStats[band] = local;
    });
    for (const auto& s : bandStats) {
        total.fragmentsTested += s.fragmentsTested;
        total.fragmentsWritten += s.fragmentsWritten;
    }
}

}  // namespace toonkit
