#pragma once
// Phase one of the rasterizer, binning: what rasterizer.cpp (projection, bands), binning.cpp
// (the scalar path, one triangle at a time) and bin_avx2.cpp (eight at a time) share. Internal
// to raster/: nothing outside it includes this.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

#include "toonkit/raster/rasterizer.h"

namespace toonkit {
namespace binning {

constexpr int kSub = 1 << Rasterizer::kSubpixelBits;
// Clip-space guard band: geometry is clipped to |x|, |y| <= kGuard * w, which keeps the
// fixed-point coordinates well inside 32 bits for any image size toonkit accepts.
constexpr float kGuard = 4.0f;

struct SetupTriangle {
    int32_t x[3], y[3];  // raster position in 1/256 pixel, y down, counter-clockwise on screen
    // Window depth as z0 + E2 · dz1 + E0 · dz2, from the edge functions: E0 / area and
    // E2 / area are the barycentric weights of vertices 2 and 1.
    float z0, dz1, dz2;
    int32_t minX, minY, maxX, maxY;  // inclusive pixel bounds
    uint32_t id;
    bool small;  // extents under 64 px: edge functions fit in 32 bits
};

constexpr uint32_t kNonFinite = 1u << 6;

}  // namespace binning

// A vertex as the setup sees it, computed once per vertex rather than once per triangle.
struct alignas(16) Rasterizer::ScreenVertex {
    int32_t x, y;   // raster position in 1/256 pixel (only when code == 0)
    float z;        // window depth (only when code == 0)
    uint32_t code;  // outcode against the clip planes, or kNonFinite
};

// Proves that every face of a TriangleCluster is culled by binChunk()'s own test (the sign
// of its area after projection and rounding to 1/256 pixel), so that the run can be skipped
// unread. What it cannot prove it leaves to that test: it only ever skips work.
//
// With clip (x, y, w) = A p + b, the determinant of a triangle's three (x, y, w) is
// dot(det(A) p0 + adj(A) b, (p1 - p0) × (p2 - p0)) and equals w0 w1 w2 times twice its area
// in NDC; the raster area is -(128 W)(128 H) times that area (y down), so with every w > 0
// the sign of the determinant decides. Over the cluster's bounding sphere and normal cone
// the determinant is bounded away from zero; carried to raster units that bound must
// exceed, twice over, what the rounding of the vertices can change the integer area by:
// 4 δ (Bx + By) + 8 δ², where Bx and By bound an edge's raster extent and δ a coordinate's
// error (half a unit of rounding plus the float arithmetic of the projection). A cluster
// that reaches any clip plane, whose triangles would be clipped, is never skipped.
struct Rasterizer::ClusterCuller {
    bool enabled = false;
    double cullDetSign = 0;  // the determinant sign of a culled face
    glm::dvec3 row[4];       // linear parts of clip x, y, z, w
    double offset[4] = {};
    double rowLength[4] = {};
    double s = 0;     // det(A)
    glm::dvec3 q{0};  // adj(A) b
    struct Plane {
        glm::dvec3 gradient;
        double offset, gradientLength;
    } planes[6];
    double width = 0, height = 0;

    ClusterCuller() = default;
    ClusterCuller(const DrawCall& draw, int w, int h) {
        if (draw.clusters.empty() || draw.vertexSource() != VertexSource::Positions ||
            draw.cull == Cull::None)
            return;
        // culled(): Back culls a positive raster area unless mirrored, Front the other sign;
        // the raster area has the opposite sign of the determinant.
        const double rasterSign = (draw.cull == Cull::Back) != draw.mirrored ? 1.0 : -1.0;
        cullDetSign = -rasterSign;
        const glm::mat4& M = draw.clipFromPosition;
        for (int k = 0; k < 4; ++k) {
            row[k] = glm::dvec3(M[0][k], M[1][k], M[2][k]);
            offset[k] = M[3][k];
            rowLength[k] = glm::length(row[k]);
        }
        const glm::dvec3 &rx = row[0], &ry = row[1], &rw = row[3];
        s = glm::dot(rx, glm::cross(ry, rw));
        q = offset[0] * glm::cross(ry, rw) + offset[1] * glm::cross(rw, rx) +
            offset[3] * glm::cross(rx, ry);
        // planeDistance()'s six planes: near, far, and the guard band.
        const int planeRows[6][2] = {{2, 3}, {3, 2}, {3, 0}, {3, 0}, {3, 1}, {3, 1}};
        const double planeSigns[6][2] = {{1, 1},
                                         {1, -1},
                                         {binning::kGuard, -1},
                                         {binning::kGuard, 1},
                                         {binning::kGuard, -1},
                                         {binning::kGuard, 1}};
        for (int p = 0; p < 6; ++p) {
            const int a = planeRows[p][0], b = planeRows[p][1];
            planes[p].gradient = planeSigns[p][0] * row[a] + planeSigns[p][1] * row[b];
            planes[p].offset = planeSigns[p][0] * offset[a] + planeSigns[p][1] * offset[b];
            planes[p].gradientLength = glm::length(planes[p].gradient);
        }
        width = w;
        height = h;
        enabled =
            std::isfinite(s) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
    }

    bool culls(const TriangleCluster& cluster) const {
        if (!enabled || !(cluster.cosSpread > 0) || !(cluster.minDoubleArea > 0)) return false;
        const glm::dvec3 c(cluster.center);
        const double r = cluster.radius, extent = glm::length(c) + r;
        // Every test must pass: the cone's first, which a run facing the camera fails.
        const glm::dvec3 axis(cluster.axis);
        const glm::dvec3 v = s * c + q;
        const double along = cullDetSign * glm::dot(v, axis),
                     across = glm::length(glm::cross(v, axis));
        const double margin =
            along * cluster.cosSpread - across * cluster.sinSpread - std::abs(s) * r;
        if (!(margin > 0)) return false;
        for (const Plane& p : planes) {
            const double d = glm::dot(p.gradient, c) + p.offset;
            // Well inside, by more than the float error of a vertex's clip coordinates.
            if (!(d - r * p.gradientLength >
                  1e-5 * (p.gradientLength * extent + std::abs(p.offset))))
                return false;
        }
        const double w = glm::dot(row[3], c) + offset[3];
        const double wMin = w - r * rowLength[3], wMax = w + r * rowLength[3];
        if (!(wMin > 0)) return false;
        const double area =
            16384.0 * width * height * cluster.minDoubleArea * margin / (wMax * wMax * wMax);
        constexpr double eps = 1.0 / (1 << 24);
        const double side = std::max(width, height);
        const double tXY = std::max(rowLength[0], rowLength[1]) * extent +
                           std::max(std::abs(offset[0]), std::abs(offset[1]));
        const double tW = rowLength[3] * extent + std::abs(offset[3]);
        const double delta = 0.5 + 128 * side * ((4 * eps * tXY + 16 * eps * tW) / wMin + 8 * eps) +
                             1280 * side * eps;
        // An edge's NDC extent: |Δ(x / w)| <= (|Δx| + |x / w| |Δw|) / w, with |x / w| over the
        // sphere (at most the guard band's binning::kGuard).
        const double ndcX = std::min<double>(
            binning::kGuard, (std::abs(glm::dot(row[0], c) + offset[0]) + r * rowLength[0]) / wMin);
        const double ndcY = std::min<double>(
            binning::kGuard, (std::abs(glm::dot(row[1], c) + offset[1]) + r * rowLength[1]) / wMin);
        const double bx =
            128 * width * (rowLength[0] + ndcX * rowLength[3]) * cluster.maxEdge / wMin;
        const double by =
            128 * height * (rowLength[1] + ndcY * rowLength[3]) * cluster.maxEdge / wMin;
        return area > 2 * (4 * delta * (bx + by) + 8 * delta * delta);
    }
};

// What binChunk() needs only while it runs: one per thread, so it stays small and in cache.
struct Rasterizer::BinScratch {
    std::vector<NoInitVector<uint32_t>> bandWords;  // per band, its words in order
};

struct Rasterizer::Chunk {
    const DrawCall* draw = nullptr;
    const uint8_t* runCulled = nullptr;  // the draw's Rasterizer::runCulled_, or null
    const ScreenVertex* screen = nullptr;
    size_t firstTriangle = 0, triangleCount = 0;
    std::vector<uint32_t> binOffsets;  // per band, into binned
    NoInitVector<uint32_t> binned;     // references grouped by band: triangle - firstTriangle, or
                                       // kClipped | clipped index
    std::vector<binning::SetupTriangle>
        clipped;  // pieces of triangles cut by the clip planes, set up in phase one
    RasterStats stats;
};

// The farthest depth of each 8 × 8 pixel tile after the draws that come first
// (DrawCall::occludedByOthers), for rejecting what lies wholly behind it.
struct Rasterizer::CoarseDepth {
    static constexpr int kTileShift = 3;
    // Below the nearest of a triangle's vertex depths, how far an interpolated depth
    // z0 + E2 dz1 + E0 dz2 may fall by float rounding: a few units of 2^-24 per term, with
    // every term at most 1 in [0, 1] depth; this is five times that.
    static constexpr float kSlack = 4e-6f;
    const float* farthest = nullptr;  // per tile, row by row
    int tilesX = 0;

    // Every pixel centre in [x0, x1] × [y0, y1] holds something nearer than minZ, by more
    // than any fragment of a triangle whose vertices' nearest depth is minZ can fall below it:
    // no fragment of that triangle passes the depth test there, ties included.
    bool hides(float minZ, int x0, int y0, int x1, int y1) const {
        const float z = minZ - kSlack;
        for (int ty = y0 >> kTileShift; ty <= y1 >> kTileShift; ++ty)
            for (int tx = x0 >> kTileShift; tx <= x1 >> kTileShift; ++tx)
                if (!(z > farthest[static_cast<size_t>(ty) * tilesX + tx])) return false;
        return true;
    }

    // The same for a whole run of a draw's triangles (binning.cpp): its vertices lie within
    // the grown sphere and box of `cluster`, so its triangles cover pixel centres only inside
    // the projected bounding box of where those meet, at window depths no nearer than its
    // nearest corner (z / w over a box is least at a corner).
    bool hidesRun(const ClusterSpheres& spheres, const TriangleCluster& cluster, int width,
                  int height) const;
};

namespace binning {

using ScreenVertex = Rasterizer::ScreenVertex;

// CoarseDepth::hidesRun()'s bounds on a box's eight corners, the corners base + the edges its
// number has (bit k: edge k), in clip space: their window-space x and y extents and nearest
// depth (clip z moved by clipZOffset). False when a corner is not in front of the eye or a
// bound is not finite. cornerBounds() computes the eight at once where AVX-512 is built in,
// with cornerBoundsOneByOne()'s results (tested).
bool cornerBounds(const glm::dvec4& base, const glm::dvec4 edge[3], double clipZOffset, int width,
                  int height, double lo[2], double hi[2], double& nearest);
bool cornerBoundsOneByOne(const glm::dvec4& base, const glm::dvec4 edge[3], double clipZOffset,
                          int width, int height, double lo[2], double hi[2], double& nearest);

// Round half away from zero, as std::lround, without its libm call and errno handling.
inline int32_t roundToInt(float v) { return static_cast<int32_t>(v + (v >= 0 ? 0.5f : -0.5f)); }

// Projects a vertex inside the guard band to raster space.
inline void projectInside(const glm::vec4& p, int width, int height, int32_t& x, int32_t& y,
                          float& z) {
    float invW = 1.0f / p.w;
    float sx = (p.x * invW * 0.5f + 0.5f) * width;
    float sy = (0.5f - p.y * invW * 0.5f) * height;
    x = roundToInt(sx * kSub);
    y = roundToInt(sy * kSub);
    z = p.z * invW * 0.5f + 0.5f;
}

inline glm::vec4 clipPosition(const DrawCall& draw, uint32_t v) {
    switch (draw.vertexSource()) {
        case VertexSource::ClipPositions:
            return draw.clipPositions[v];
        case VertexSource::ClipPositionsOf: {
            glm::vec4 c;
            (*draw.clipPositionsOf)(v, 1, &c);
            return c;
        }
        case VertexSource::Positions:
            break;
    }
    return draw.clipFromPosition * glm::vec4(draw.positions[v], 1.0f);
}

// A band's references: a triangle of the chunk (< kChunkTriangles), kClipped | a clipped
// piece, or kFragment | triangle << kFragmentPixelBits | pixel of the band followed by one
// more word, the fragment's depth bits.
constexpr uint32_t kClipped = 1u << 31;
constexpr uint32_t kFragment = 3u << 30;
constexpr int kFragmentPixelBits = 18;
constexpr size_t kChunkTriangles = 4096;
static_assert(kChunkTriangles <= size_t(1) << (30 - kFragmentPixelBits));
static_assert(kChunkTriangles % kClusterTriangles == 0);
constexpr int kBandShift = 5;
static_assert(Rasterizer::kBandHeight == 1 << kBandShift);

// Pixel centres at (i + 0.5) inside a triangle's bounds: the first centre >= min and the
// last <= max, clamped to the target. Empty (x0 > x1 or y0 > y1) for most sub-pixel triangles.
struct PixelBounds {
    int x0, y0, x1, y1;
    bool small;  // extents under 64 px: edge functions fit in 32 bits
    bool empty() const { return x0 > x1 || y0 > y1; }
};
inline PixelBounds pixelBounds(const int32_t X[3], const int32_t Y[3], int width, int height) {
    const int32_t minX = std::min({X[0], X[1], X[2]}), maxX = std::max({X[0], X[1], X[2]});
    const int32_t minY = std::min({Y[0], Y[1], Y[2]}), maxY = std::max({Y[0], Y[1], Y[2]});
    constexpr int s = Rasterizer::kSubpixelBits;
    constexpr int32_t kSmall = 1 << 14;
    return {
        std::max(0, (minX - kSub / 2 + kSub - 1) >> s),
        std::max(0, (minY - kSub / 2 + kSub - 1) >> s), std::min(width - 1, (maxX - kSub / 2) >> s),
        std::min(height - 1, (maxY - kSub / 2) >> s), maxX - minX < kSmall && maxY - minY < kSmall};
}

inline int64_t signedArea(const int32_t X[3], const int32_t Y[3]) {
    return int64_t(X[1] - X[0]) * (Y[2] - Y[0]) - int64_t(Y[1] - Y[0]) * (X[2] - X[0]);
}

// glTF's front faces are counter-clockwise in NDC (y up), so negative area here (y down).
inline bool culled(int64_t area, const DrawCall& draw) {
    if (area == 0) return true;
    const bool front = (area < 0) != draw.mirrored;
    return (draw.cull == Cull::Back && !front) || (draw.cull == Cull::Front && front);
}

// The edge and depth set-up of a triangle that passed culling. Swaps it to a consistent
// winding first.
inline SetupTriangle setUp(int32_t X[3], int32_t Y[3], float Z[3], int64_t area,
                           const PixelBounds& px, uint32_t id) {
    if (area < 0) {
        std::swap(X[1], X[2]);
        std::swap(Y[1], Y[2]);
        std::swap(Z[1], Z[2]);
        area = -area;
    }
    SetupTriangle t;
    std::copy(X, X + 3, t.x);
    std::copy(Y, Y + 3, t.y);
    const float invArea = 1.0f / static_cast<float>(area);
    t.z0 = Z[0];
    t.dz1 = (Z[1] - Z[0]) * invArea;
    t.dz2 = (Z[2] - Z[0]) * invArea;
    t.minX = px.x0;
    t.minY = px.y0;
    t.maxX = px.x1;
    t.maxY = px.y1;
    t.id = id;
    t.small = px.small;
    return t;
}

// The three edge functions of a set-up triangle at the pixel centre (minX, minY) and their
// steps per pixel in x and y. E(p) = dx * (py - ay) - dy * (px - ax): inside where E >= 0
// on top-left edges, > 0 elsewhere (the -1 below).
template <typename Int>
inline void edgeFunctions(const SetupTriangle& t, int minX, int minY, Int row[3], Int stepX[3],
                          Int stepY[3]) {
    const Int px = Int(minX) * kSub + kSub / 2, py = Int(minY) * kSub + kSub / 2;
    for (int e = 0; e < 3; ++e) {
        const int a = e, b = (e + 1) % 3;
        const Int dx = Int(t.x[b]) - t.x[a], dy = Int(t.y[b]) - t.y[a];
        const bool topLeft = dy < 0 || (dy == 0 && dx > 0);
        row[e] = dx * (py - t.y[a]) - dy * (px - t.x[a]) - (topLeft ? 0 : 1);
        stepX[e] = -dy * kSub;
        stepY[e] = dx * kSub;
    }
}

constexpr size_t kPrefetchAhead = 48;  // triangles: the vertex loads are the binning's stalls
// binEight() lists the fragments of triangles whose bounds hold up to kEightSide ×
// kEightSide pixel centres (at 1080p most of a 1M-triangle sphere's are 3 × 3).
constexpr int kEightSide = 3;

// One chunk's binning in progress: per band, the words listed so far, in order
// (BinScratch::bandWords), and how many.
struct BinContext {
    const DrawCall& draw;
    const ScreenVertex* screen;
    Rasterizer::Chunk& chunk;
    Rasterizer::BinScratch& scratch;
    int width, height, bands;
    bool fragments;   // a band's pixels fit kFragmentPixelBits: small triangles as fragments
    uint32_t* count;  // per band, the words it gets (chunk.binOffsets + 1)
    uint64_t survivors = 0;
    const Rasterizer::CoarseDepth* coarse = nullptr;  // set: drop what lies behind it
    uint64_t occluded = 0, occludedWhole = 0;

    // Where band b's next `more` words go (count[b] moves on as they are listed).
    uint32_t* room(int b, size_t more) {
        NoInitVector<uint32_t>& words = scratch.bandWords[b];
        if (words.size() < count[b] + more) words.resize(2 * (count[b] + more));
        return words.data() + count[b];
    }
    // Lists `ref` under every band px touches.
    void keep(uint32_t ref, const PixelBounds& px) {
        const int b0 = px.y0 >> kBandShift, b1 = px.y1 >> kBandShift;
        for (int b = b0; b <= b1; ++b) {
            *room(b, 1) = ref;
            ++count[b];
        }
    }
};

// One triangle of the chunk, as the rules say: culled, clipped, binned whole or as its
// fragments (binning.cpp).
void binTriangle(BinContext& ctx, size_t t);

// What binEight() and binSixteen() share: per candidate pixel centre (kEightSide ×
// kEightSide of them at most) and lane, the fragment word and its depth bits, and per
// candidate the fast lanes that cover it (a bit each); and each lane's band.
template <int Lanes>
struct Candidates {
    static constexpr int kMax = kEightSide * kEightSide;
    alignas(64) uint32_t words[kMax][Lanes], depths[kMax][Lanes];
    alignas(64) int32_t bandOf[Lanes];
    unsigned covered[kMax];
    int count;

    // Lane l's covered candidates, as fragment words and their depths, under its band.
    void emit(BinContext& ctx, int l) const {
        const int band = bandOf[l];
        uint32_t* out = ctx.room(band, 2 * kMax);
        size_t m = 0;
        for (int k = 0; k < count; ++k) {
            out[m] = words[k][l];
            out[m + 1] = depths[k][l];
            m += 2 * ((covered[k] >> l) & 1);
        }
        ctx.count[band] += static_cast<uint32_t>(m);
    }
};

// A wide batch's end: the lanes off the fast path (bits of `other`) through binTriangle(),
// and, when `cand` is given, the fast lanes' fragments lane by lane, all in triangle order
// (null: no fast lane is left to list, or they are listed already).
template <int Lanes>
void finishBatch(BinContext& ctx, size_t t, unsigned other, const Candidates<Lanes>* cand) {
    if (!cand) {
        for (; other; other &= other - 1)
            binTriangle(ctx, t + static_cast<size_t>(std::countr_zero(other)));
        return;
    }
    if (other == 0) {
        // Without a branch per lane: which lanes list fragments is a coin toss too.
        for (int l = 0; l < Lanes; ++l) cand->emit(ctx, l);
        return;
    }
    for (int l = 0; l < Lanes; ++l) {
        if (other & (1u << l))
            binTriangle(ctx, t + l);
        else
            cand->emit(ctx, l);
    }
}

// Phase one for a chunk (binning.cpp): culls, clips, and lists every surviving triangle;
// with `coarse`, not those it hides.
void binChunk(Rasterizer::Chunk& chunk, Rasterizer::BinScratch& scratch, int width, int height,
              int bands, const Rasterizer::CoarseDepth* coarse = nullptr);

#if defined(__AVX2__)
// binTriangle() for triangles [t, t + 8) at once (bin_avx2.cpp): the same words, those of a
// batch whose fragments lie in one band listed candidate by candidate (rasterizer.h: a band's
// order does not change the result).
void binEight(BinContext& ctx, size_t t);
#endif
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
#define TOONKIT_BIN_SIXTEEN 1
// The same for [t, t + 16) (bin_avx512.cpp).
void binSixteen(BinContext& ctx, size_t t);
#endif

}  // namespace binning
}  // namespace toonkit
