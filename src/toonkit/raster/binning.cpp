// Phase one of the rasterizer: culling, clipping and binning a chunk of triangles, one
// triangle at a time (bin_avx2.cpp and bin_avx512.cpp take eight or sixteen at a time where
// they can).
#include "toonkit/raster/binning.h"

#include <bit>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "toonkit/util/stream_copy.h"

namespace toonkit::binning {

namespace {

// Signed distance to the clip planes: >= 0 inside.
inline float planeDistance(const glm::vec4& p, int plane) {
    switch (plane) {
        case 0:
            return p.z + p.w;  // near
        case 1:
            return p.w - p.z;  // far
        case 2:
            return kGuard * p.w - p.x;  // right guard
        case 3:
            return kGuard * p.w + p.x;  // left guard
        case 4:
            return kGuard * p.w - p.y;  // top guard
        default:
            return kGuard * p.w + p.y;  // bottom guard
    }
}

// Sutherland–Hodgman in homogeneous space; returns the vertex count (at most 9).
int clipPolygon(std::array<glm::vec4, 12>& poly, int n, unsigned planes) {
    std::array<glm::vec4, 12> tmp;
    for (int plane = 0; plane < 6; ++plane) {
        if (!(planes & (1u << plane))) continue;
        int m = 0;
        for (int i = 0; i < n; ++i) {
            const glm::vec4& a = poly[i];
            const glm::vec4& b = poly[(i + 1) % n];
            float da = planeDistance(a, plane), db = planeDistance(b, plane);
            if (da >= 0) tmp[m++] = a;
            if ((da >= 0) != (db >= 0)) {
                float t = da / (da - db);
                tmp[m++] = a + t * (b - a);
            }
        }
        n = m;
        std::copy(tmp.begin(), tmp.begin() + n, poly.begin());
        if (n < 3) return 0;
    }
    return n;
}

// A triangle whose bounds hold at most 2 × 2 pixel centres of one band, scanned here with
// the edge values and depth arithmetic of the band's scanSmall() and listed as the fragments
// it covers. The four candidates go without a branch each (coverage is a coin toss).
void listFragments(BinContext& ctx, uint32_t tri, int32_t X[3], int32_t Y[3], float Z[3],
                   int64_t area, const PixelBounds& px) {
    const int band = px.y0 >> kBandShift;
    const SetupTriangle st = setUp(X, Y, Z, area, px, 0);
    int32_t row[3], stepX[3], stepY[3];
    edgeFunctions(st, px.x0, px.y0, row, stepX, stepY);
    uint32_t* out = ctx.room(band, 8);
    const int width = ctx.width;
    const uint32_t word =
        kFragment | tri << kFragmentPixelBits |
        static_cast<uint32_t>((px.y0 & (Rasterizer::kBandHeight - 1)) * width + px.x0);
    const int lastX = px.x1 - px.x0, lastY = px.y1 - px.y0;
    size_t m = 0;
    for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
            const int32_t e0 = row[0] + dx * stepX[0] + dy * stepY[0];
            const int32_t e1 = row[1] + dx * stepX[1] + dy * stepY[1];
            const int32_t e2 = row[2] + dx * stepX[2] + dy * stepY[2];
            const bool inside = (dx <= lastX) & (dy <= lastY) & ((e0 | e1 | e2) >= 0);
            const float z =
                st.z0 + static_cast<float>(e2) * st.dz1 + static_cast<float>(e0) * st.dz2;
            out[m] = word + static_cast<uint32_t>(dy * width + dx);
            out[m + 1] = std::bit_cast<uint32_t>(z);
            m += inside ? 2 : 0;
        }
    ctx.count[band] += static_cast<uint32_t>(m);
}

// A triangle with every vertex inside the clip planes: culled, or listed whole or as its
// fragments.
inline void binInside(BinContext& ctx, size_t t, const ScreenVertex& a, const ScreenVertex& b,
                      const ScreenVertex& c) {
    int32_t X[3] = {a.x, b.x, c.x}, Y[3] = {a.y, b.y, c.y};
    const int64_t area = signedArea(X, Y);
    if (culled(area, ctx.draw)) return;
    const PixelBounds px = pixelBounds(X, Y, ctx.width, ctx.height);
    if (px.empty()) return;
    if (ctx.coarse && ctx.coarse->hides(std::min({a.z, b.z, c.z}), px.x0, px.y0, px.x1, px.y1)) {
        ++ctx.occluded;
        return;
    }
    ++ctx.survivors;
    const uint32_t tri = static_cast<uint32_t>(t - ctx.chunk.firstTriangle);
    if (!ctx.fragments || px.x1 - px.x0 > 1 || px.y1 - px.y0 > 1 ||
        (px.y1 >> kBandShift) != (px.y0 >> kBandShift)) {
        ctx.keep(tri, px);
        return;
    }
    float Z[3] = {a.z, b.z, c.z};
    listFragments(ctx, tri, X, Y, Z, area, px);
}

// A triangle that crosses clip planes `planes`: its pieces inside, set up here.
void binClipped(BinContext& ctx, size_t t, unsigned planes) {
    const DrawCall& draw = ctx.draw;
    const uint32_t* idx = &draw.indices[t * 3];
    std::array<glm::vec4, 12> poly{clipPosition(draw, idx[0]), clipPosition(draw, idx[1]),
                                   clipPosition(draw, idx[2])};
    const int np = clipPolygon(poly, 3, planes);
    std::array<int32_t, 12> px, py;
    std::array<float, 12> pz;
    for (int i = 0; i < np; ++i) projectInside(poly[i], ctx.width, ctx.height, px[i], py[i], pz[i]);
    const uint32_t id = draw.idBase + static_cast<uint32_t>(t) + 1;
    for (int i = 1; i + 1 < np; ++i) {
        int32_t X[3] = {px[0], px[i], px[i + 1]}, Y[3] = {py[0], py[i], py[i + 1]};
        float Z[3] = {pz[0], pz[i], pz[i + 1]};
        const int64_t area = signedArea(X, Y);
        if (culled(area, draw)) continue;
        const PixelBounds bounds = pixelBounds(X, Y, ctx.width, ctx.height);
        if (bounds.empty()) continue;
        ++ctx.survivors;
        ctx.keep(kClipped | static_cast<uint32_t>(ctx.chunk.clipped.size()), bounds);
        ctx.chunk.clipped.push_back(setUp(X, Y, Z, area, bounds, id));
    }
}

// The vertex loads are the binning's stalls: the indices 4 × kPrefetchAhead triangles ahead,
// the vertices kPrefetchAhead ahead.
inline void prefetch(const BinContext& ctx, size_t t, size_t end) {
    const uint32_t* indices = ctx.draw.indices.data();
    if (t + 4 * kPrefetchAhead < end && t % 16 == 0) {
        __builtin_prefetch(&indices[(t + 4 * kPrefetchAhead) * 3]);
        __builtin_prefetch(&indices[(t + 4 * kPrefetchAhead) * 3 + 16]);
        __builtin_prefetch(&indices[(t + 4 * kPrefetchAhead) * 3 + 32]);
    }
    if (t + kPrefetchAhead < end) {
        const uint32_t* ahead = &indices[(t + kPrefetchAhead) * 3];
        __builtin_prefetch(&ctx.screen[ahead[0]]);
        __builtin_prefetch(&ctx.screen[ahead[1]]);
        __builtin_prefetch(&ctx.screen[ahead[2]]);
    }
}

// Triangles [t, runEnd) as batches of `lanes` for binBatch() while they last; returns the
// first triangle left.
[[maybe_unused]] size_t binBatches(BinContext& ctx, size_t t, size_t runEnd, size_t end,
                                   size_t lanes, void (*binBatch)(BinContext&, size_t)) {
    for (; t + lanes <= runEnd; t += lanes) {
        for (size_t l = 0; l < lanes; ++l) prefetch(ctx, t + l, end);
        binBatch(ctx, t);
    }
    return t;
}

// Triangles [t, runEnd) of the chunk, sixteen or eight at a time where AVX-512 or AVX2 is
// built in.
void binRun(BinContext& ctx, size_t t, size_t runEnd, size_t end) {
#if defined(TOONKIT_BIN_SIXTEEN)
    if (ctx.fragments) t = binBatches(ctx, t, runEnd, end, 16, binSixteen);
#endif
#if defined(__AVX2__)
    if (ctx.fragments) t = binBatches(ctx, t, runEnd, end, 8, binEight);
#endif
    for (; t < runEnd; ++t) {
        prefetch(ctx, t, end);
        binTriangle(ctx, t);
    }
}

// Walks the chunk's runs of kClusterTriangles: a run the culler proves culled, or that
// ctx.coarse hides whole, is skipped unread. Returns the triangles culled so.
uint64_t binRuns(BinContext& ctx) {
    const Rasterizer::Chunk& chunk = ctx.chunk;
    const DrawCall& draw = ctx.draw;
    const size_t end = chunk.firstTriangle + chunk.triangleCount;
    const std::span<const TriangleCluster> spheres =
        ctx.coarse ? draw.clusterSpheres.clusters : std::span<const TriangleCluster>{};
    uint64_t clusterCulled = 0;
    for (size_t t = chunk.firstTriangle; t < end;) {
        size_t runEnd = end;
        if (!draw.clusters.empty() || !spheres.empty()) {
            const size_t k = t / kClusterTriangles;
            runEnd = std::min(end, (k + 1) * kClusterTriangles);
            if (chunk.runCulled && chunk.runCulled[k]) {
                clusterCulled += runEnd - t;
                t = runEnd;
                continue;
            }
            if (k < spheres.size() &&
                ctx.coarse->hidesRun(draw.clusterSpheres, spheres[k], ctx.width, ctx.height)) {
                ctx.occluded += runEnd - t;
                ctx.occludedWhole += runEnd - t;
                t = runEnd;
                continue;
            }
        }
        binRun(ctx, t, runEnd, end);
        t = runEnd;
    }
    return clusterCulled;
}

// The listed words, band after band, into chunk.binned.
void gatherBands(const BinContext& ctx) {
    Rasterizer::Chunk& chunk = ctx.chunk;
    const int bands = ctx.bands;
    for (int b = 0; b < bands; ++b) chunk.binOffsets[b + 1] += chunk.binOffsets[b];
    chunk.binned.resize(chunk.binOffsets[bands]);
    for (int b = 0; b < bands; ++b)
        streamCopy(ctx.scratch.bandWords[b].data(), chunk.binOffsets[b + 1] - chunk.binOffsets[b],
                   chunk.binned.data() + chunk.binOffsets[b]);
    streamFence();
}

}  // namespace

bool cornerBoundsOneByOne(const glm::dvec4& base, const glm::dvec4 edge[3], double clipZOffset,
                          int width, int height, double lo[2], double hi[2], double& nearest) {
    lo[0] = lo[1] = nearest = 1e300;
    hi[0] = hi[1] = -1e300;
    for (int i = 0; i < 8; ++i) {
        glm::dvec4 p = base;
        for (int k = 0; k < 3; ++k)
            if (i & (1 << k)) p += edge[k];
        if (!(p.w > 1e-9 * (std::abs(p.x) + std::abs(p.y) + std::abs(p.z)) + 1e-30)) return false;
        const double invW = 1.0 / p.w;
        const double sx = (p.x * invW * 0.5 + 0.5) * width, sy = (0.5 - p.y * invW * 0.5) * height;
        const double z = (p.z + clipZOffset) * invW * 0.5 + 0.5;
        if (!std::isfinite(sx) || !std::isfinite(sy) || !std::isfinite(z)) return false;
        lo[0] = std::min(lo[0], sx);
        hi[0] = std::max(hi[0], sx);
        lo[1] = std::min(lo[1], sy);
        hi[1] = std::max(hi[1], sy);
        nearest = std::min(nearest, z);
    }
    return true;
}

bool cornerBounds(const glm::dvec4& base, const glm::dvec4 edge[3], double clipZOffset, int width,
                  int height, double lo[2], double hi[2], double& nearest) {
#if defined(__AVX512F__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC bug 105593, as in bin_avx512.cpp
    // The eight corners in the lanes of one register per coordinate: cornerBoundsOneByOne()'s
    // operations lane by lane, so the same bounds (a quarter of the hull's binning went to
    // that loop).
    const __mmask8 has[3] = {0xaa, 0xcc, 0xf0};
    __m512d c[4];
    for (int j = 0; j < 4; ++j) {
        c[j] = _mm512_set1_pd(base[j]);
        for (int k = 0; k < 3; ++k)
            c[j] = _mm512_mask_add_pd(c[j], has[k], c[j], _mm512_set1_pd(edge[k][j]));
    }
    const __m512d x = c[0], y = c[1], z = c[2], w = c[3];
    const __m512d sumAbs =
        _mm512_add_pd(_mm512_add_pd(_mm512_abs_pd(x), _mm512_abs_pd(y)), _mm512_abs_pd(z));
    const __m512d least =
        _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(1e-9), sumAbs), _mm512_set1_pd(1e-30));
    if (_mm512_cmp_pd_mask(w, least, _CMP_GT_OQ) != 0xff) return false;
    const __m512d half = _mm512_set1_pd(0.5), invW = _mm512_div_pd(_mm512_set1_pd(1.0), w);
    const __m512d sx = _mm512_mul_pd(
        _mm512_add_pd(_mm512_mul_pd(_mm512_mul_pd(x, invW), half), half), _mm512_set1_pd(width));
    const __m512d sy = _mm512_mul_pd(
        _mm512_sub_pd(half, _mm512_mul_pd(_mm512_mul_pd(y, invW), half)), _mm512_set1_pd(height));
    const __m512d sz = _mm512_add_pd(
        _mm512_mul_pd(_mm512_mul_pd(_mm512_add_pd(z, _mm512_set1_pd(clipZOffset)), invW), half),
        half);
    // x - x is 0 exactly when x is finite.
    auto finite = [](__m512d v) {
        return _mm512_cmp_pd_mask(_mm512_sub_pd(v, v), _mm512_setzero_pd(), _CMP_EQ_OQ);
    };
    if ((finite(sx) & finite(sy) & finite(sz)) != 0xff) return false;
    lo[0] = _mm512_reduce_min_pd(sx);
    hi[0] = _mm512_reduce_max_pd(sx);
    lo[1] = _mm512_reduce_min_pd(sy);
    hi[1] = _mm512_reduce_max_pd(sy);
    nearest = _mm512_reduce_min_pd(sz);
    return true;
#pragma GCC diagnostic pop
#else
    return cornerBoundsOneByOne(base, edge, clipZOffset, width, height, lo, hi, nearest);
#endif
}

}  // namespace toonkit::binning

namespace toonkit {

bool Rasterizer::CoarseDepth::hidesRun(const ClusterSpheres& spheres,
                                       const TriangleCluster& cluster, int width,
                                       int height) const {
    if (!(cluster.radius > 0)) return false;  // no bounds (a vertex is not finite)
    const glm::dvec3 c(cluster.center);
    // The run's vertices, moved by at most `growth`, within the sphere's cube and the box both,
    // each grown by what the float vertices may stray past them by their rounding.
    const double g = std::abs(double(spheres.growth));
    const double slack = 1e-5 * (cluster.radius + g) + 1e-6 * (glm::length(c) + 1);
    const double r = cluster.radius + g + slack;
    const glm::dvec3 boxLo = glm::max(c - r, glm::dvec3(cluster.boxMin) - (g + slack)),
                     boxHi = glm::min(c + r, glm::dvec3(cluster.boxMax) + (g + slack));
    // The corners' clip positions from the low one and the box's three edges (a few ulps
    // of a double from M × corner, far inside the slack below).
    const glm::dmat4 M(spheres.clipFromPosition);
    const glm::dvec4 base = M * glm::dvec4(boxLo, 1.0);
    const glm::dvec4 edge[3] = {M[0] * (boxHi.x - boxLo.x), M[1] * (boxHi.y - boxLo.y),
                                M[2] * (boxHi.z - boxLo.z)};
    double lo[2], hi[2], nearest;
    if (!binning::cornerBounds(base, edge, spheres.clipZOffset, width, height, lo, hi, nearest))
        return false;
    // Pixel centres (i + 0.5) within the box, a pixel wider on each side, clamped to the image
    // (before the conversion, which the box of a far-off run would overflow).
    auto pixel = [](double v, int size) {
        return static_cast<int>(std::clamp(v, -2.0, double(size) + 2.0));
    };
    const int x0 = std::max(0, pixel(std::floor(lo[0]), width) - 1),
              x1 = std::min(width - 1, pixel(std::ceil(hi[0]), width) + 1);
    const int y0 = std::max(0, pixel(std::floor(lo[1]), height) - 1),
              y1 = std::min(height - 1, pixel(std::ceil(hi[1]), height) + 1);
    if (x0 > x1 || y0 > y1) return false;
    // A run this large is cheaper to test triangle by triangle than tile by tile.
    if (((x1 >> kTileShift) - (x0 >> kTileShift) + 1) *
            ((y1 >> kTileShift) - (y0 >> kTileShift) + 1) >
        256)
        return false;
    // The float projection of a vertex may come out nearer than this exact bound.
    return hides(static_cast<float>(nearest - 1e-5), x0, y0, x1, y1);
}

}  // namespace toonkit

namespace toonkit::binning {

void binTriangle(BinContext& ctx, size_t t) {
    const uint32_t* idx = &ctx.draw.indices[t * 3];
    const ScreenVertex &a = ctx.screen[idx[0]], &b = ctx.screen[idx[1]], &c = ctx.screen[idx[2]];
    const uint32_t any = a.code | b.code | c.code;
    if (any == 0) {
        binInside(ctx, t, a, b, c);
        return;
    }
    if ((any & kNonFinite) || (a.code & b.code & c.code))
        return;  // nothing to draw, or wholly outside one plane
    binClipped(ctx, t, any);
}

// Culls, clips and lists every surviving triangle under each band it touches. A triangle
// whose bounds hold at most 2 × 2 pixel centres of one band (3 × 3 in binEight()), most of a
// dense mesh, is scanned here instead, with the edge values and depth arithmetic of
// scanSmall(), and listed as the fragments it covers: the band then only depth-tests them.
void binChunk(Rasterizer::Chunk& chunk, Rasterizer::BinScratch& scratch, int width, int height,
              int bands, const Rasterizer::CoarseDepth* coarse) {
    chunk.clipped.clear();
    chunk.binOffsets.assign(static_cast<size_t>(bands) + 1, 0);
    if (scratch.bandWords.size() < static_cast<size_t>(bands)) scratch.bandWords.resize(bands);
    const bool fragments =
        static_cast<size_t>(Rasterizer::kBandHeight) * width <= size_t(1) << kFragmentPixelBits;
    BinContext ctx{*chunk.draw, chunk.screen, chunk,
                   scratch,     width,        height,
                   bands,       fragments,    chunk.binOffsets.data() + 1};
    ctx.coarse = coarse;
    const uint64_t clusterCulled = binRuns(ctx);
    gatherBands(ctx);
    chunk.stats.trianglesIn = chunk.triangleCount;
    chunk.stats.trianglesSetUp = ctx.survivors;
    chunk.stats.trianglesClusterCulled = clusterCulled;
    chunk.stats.trianglesOccluded = ctx.occluded;
    chunk.stats.trianglesOccludedWhole = ctx.occludedWhole;
}

}  // namespace toonkit::binning
