#include "toonkit/raster/rasterizer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace toonkit {

void DepthTarget::reset(int w, int h, bool ids) {
    width = w;
    height = h;
    writeIds = ids;
    depth.resize(static_cast<size_t>(w) * h);
    if (ids)
        id.resize(static_cast<size_t>(w) * h);
    else
        id.clear();
}

namespace {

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

// Where a band's pixels go: rows from y0, `width` pixels apart (ids may be null).
struct BandBuffer {
    float* depth;
    uint32_t* ids;
    int width, y0;
};

}  // namespace

// A vertex as the setup sees it, computed once per vertex rather than once per triangle.
struct Rasterizer::ScreenVertex {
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
        const double planeSigns[6][2] = {{1, 1},      {1, -1},      {kGuard, -1},
                                         {kGuard, 1}, {kGuard, -1}, {kGuard, 1}};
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
        const glm::dvec3 axis(cluster.axis);
        const glm::dvec3 v = s * c + q;
        const double along = cullDetSign * glm::dot(v, axis),
                     across = glm::length(glm::cross(v, axis));
        const double margin =
            along * cluster.cosSpread - across * cluster.sinSpread - std::abs(s) * r;
        if (!(margin > 0)) return false;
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
        // sphere (at most the guard band's kGuard).
        const double ndcX = std::min<double>(
            kGuard, (std::abs(glm::dot(row[0], c) + offset[0]) + r * rowLength[0]) / wMin);
        const double ndcY = std::min<double>(
            kGuard, (std::abs(glm::dot(row[1], c) + offset[1]) + r * rowLength[1]) / wMin);
        const double bx =
            128 * width * (rowLength[0] + ndcX * rowLength[3]) * cluster.maxEdge / wMin;
        const double by =
            128 * height * (rowLength[1] + ndcY * rowLength[3]) * cluster.maxEdge / wMin;
        return area > 2 * (4 * delta * (bx + by) + 8 * delta * delta);
    }
};

// What binChunk() needs only while it runs: one per thread, so it stays small and in cache.
struct Rasterizer::BinScratch {
    NoInitVector<uint32_t> words;      // references in order
    NoInitVector<uint32_t> wordBands;  // first | last << 16, the bands of each word
    std::vector<uint32_t> cursor;      // per band, the next free slot in binned
};

struct Rasterizer::Chunk {
    const DrawCall* draw = nullptr;
    const ClusterCuller* culler = nullptr;
    const ScreenVertex* screen = nullptr;
    size_t firstTriangle = 0, triangleCount = 0;
    std::vector<uint32_t> binOffsets;  // per band, into binned
    NoInitVector<uint32_t> binned;     // references grouped by band: triangle - firstTriangle, or
                                       // kClipped | clipped index
    std::vector<SetupTriangle>
        clipped;  // pieces of triangles cut by the clip planes, set up in phase one
    RasterStats stats;
};

Rasterizer::Rasterizer(ThreadPool& pool) : pool_(pool) {}
Rasterizer::~Rasterizer() = default;

namespace {

using ScreenVertex = Rasterizer::ScreenVertex;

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
        for (size_t i = 0; i < n; ++i) out[start + i] = ScreenVertex{sx[i], sy[i], sz[i], code[i]};
    }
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
#if defined(__AVX2__)
// binEight() lists the fragments of triangles whose bounds hold up to kEightSide ×
// kEightSide pixel centres (at 1080p most of a 1M-triangle sphere's are 3 × 3).
constexpr int kEightSide = 3;
#endif

// Phase one for a chunk: culls, clips, and lists every surviving triangle under each band
// it touches. A triangle whose bounds hold at most 2 × 2 pixel centres of one band (3 × 3
// in binEight()), most of a dense mesh, is scanned here instead, with the edge values and
// depth arithmetic of scanSmall(), and listed as the fragments it covers: the band then
// only depth-tests them.
void binChunk(Rasterizer::Chunk& chunk, Rasterizer::BinScratch& scratch, int width, int height,
              int bands) {
    const DrawCall& draw = *chunk.draw;
    const ScreenVertex* sv = chunk.screen;
    chunk.clipped.clear();
    chunk.binOffsets.assign(static_cast<size_t>(bands) + 1, 0);
    uint32_t* count = chunk.binOffsets.data() + 1;
    // The chunk's words in order, each with the bands it goes to (first | last << 16).
    size_t n = 0;
    auto reserve = [&](size_t more) {
        if (scratch.words.size() < n + more) {
            scratch.words.resize(2 * (n + more));
            scratch.wordBands.resize(2 * (n + more));
        }
    };
    auto keep = [&](uint32_t ref, const PixelBounds& px) {
        const int b0 = px.y0 >> kBandShift, b1 = px.y1 >> kBandShift;
        reserve(1);
        scratch.words[n] = ref;
        scratch.wordBands[n++] = static_cast<uint32_t>(b0) | static_cast<uint32_t>(b1) << 16;
        for (int b = b0; b <= b1; ++b) ++count[b];
    };
    const bool fragments =
        static_cast<size_t>(Rasterizer::kBandHeight) * width <= size_t(1) << kFragmentPixelBits;
    uint64_t survivors = 0;
    const size_t end = chunk.firstTriangle + chunk.triangleCount;
    uint64_t clusterCulled = 0;
    // One triangle, as the rules say: culled, clipped, binned whole or as its fragments.
    auto binTriangle = [&](size_t t) {
        const uint32_t* idx = &draw.indices[t * 3];
        const ScreenVertex &a = sv[idx[0]], &b = sv[idx[1]], &c = sv[idx[2]];
        const uint32_t any = a.code | b.code | c.code;
        if (any == 0) {
            int32_t X[3] = {a.x, b.x, c.x}, Y[3] = {a.y, b.y, c.y};
            const int64_t area = signedArea(X, Y);
            if (culled(area, draw)) return;
            const PixelBounds px = pixelBounds(X, Y, width, height);
            if (px.empty()) return;
            ++survivors;
            const uint32_t tri = static_cast<uint32_t>(t - chunk.firstTriangle);
            const int band = px.y0 >> kBandShift;
            if (!fragments || px.x1 - px.x0 > 1 || px.y1 - px.y0 > 1 ||
                (px.y1 >> kBandShift) != band) {
                keep(tri, px);
                return;
            }
            // The four candidate centres without a branch each (coverage is a coin toss).
            float Z[3] = {a.z, b.z, c.z};
            const SetupTriangle st = setUp(X, Y, Z, area, px, 0);
            int32_t row[3], stepX[3], stepY[3];
            edgeFunctions(st, px.x0, px.y0, row, stepX, stepY);
            reserve(8);
            uint32_t* out = scratch.words.data() + n;
            uint32_t* outBands = scratch.wordBands.data() + n;
            const uint32_t word =
                kFragment | tri << kFragmentPixelBits |
                static_cast<uint32_t>((px.y0 & (Rasterizer::kBandHeight - 1)) * width + px.x0);
            const uint32_t bandPair = static_cast<uint32_t>(band) * 0x10001u;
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
                    outBands[m] = outBands[m + 1] = bandPair;
                    m += inside ? 2 : 0;
                }
            n += m;
            count[band] += static_cast<uint32_t>(m);
            return;
        }
        if ((any & kNonFinite) || (a.code & b.code & c.code))
            return;  // nothing to draw, or wholly outside one plane
        std::array<glm::vec4, 12> poly{clipPosition(draw, idx[0]), clipPosition(draw, idx[1]),
                                       clipPosition(draw, idx[2])};
        const int np = clipPolygon(poly, 3, any);
        std::array<int32_t, 12> px, py;
        std::array<float, 12> pz;
        for (int i = 0; i < np; ++i) projectInside(poly[i], width, height, px[i], py[i], pz[i]);
        const uint32_t id = draw.idBase + static_cast<uint32_t>(t) + 1;
        for (int i = 1; i + 1 < np; ++i) {
            int32_t X[3] = {px[0], px[i], px[i + 1]}, Y[3] = {py[0], py[i], py[i + 1]};
            float Z[3] = {pz[0], pz[i], pz[i + 1]};
            const int64_t area = signedArea(X, Y);
            if (culled(area, draw)) continue;
            const PixelBounds bounds = pixelBounds(X, Y, width, height);
            if (bounds.empty()) continue;
            ++survivors;
            keep(kClipped | static_cast<uint32_t>(chunk.clipped.size()), bounds);
            chunk.clipped.push_back(setUp(X, Y, Z, area, bounds, id));
        }
    };
    auto prefetch = [&](size_t t) {
        if (t + 4 * kPrefetchAhead < end && t % 16 == 0) {
            __builtin_prefetch(&draw.indices[(t + 4 * kPrefetchAhead) * 3]);
            __builtin_prefetch(&draw.indices[(t + 4 * kPrefetchAhead) * 3 + 16]);
            __builtin_prefetch(&draw.indices[(t + 4 * kPrefetchAhead) * 3 + 32]);
        }
        if (t + kPrefetchAhead < end) {
            const uint32_t* ahead = &draw.indices[(t + kPrefetchAhead) * 3];
            __builtin_prefetch(&sv[ahead[0]]);
            __builtin_prefetch(&sv[ahead[1]]);
            __builtin_prefetch(&sv[ahead[2]]);
        }
    };
#if defined(__AVX2__)
    // binTriangle() for triangles [t, t + 8) at once, for the common case: all three vertices
    // inside the clip planes, under 64 px (so the area fits 32 bits), not culled, and its
    // bounds 2 × 2 pixel centres at most in one band. The same integer and float operations
    // lane by lane, so the same fragments and depth bits; any other lane goes through
    // binTriangle(), in order.
    auto binEight = [&](size_t t) {
        // Each vertex as one 16-byte load, transposed to x, y, z and code across the lanes
        // (cheaper than four gathers on the CPUs we measure on).
        const uint32_t* idx = &draw.indices[t * 3];
        static_assert(sizeof(ScreenVertex) == 16);
        __m256i X[3], Y[3], code = _mm256_setzero_si256(), codeAnd = _mm256_set1_epi32(-1);
        __m256 Z[3];
        for (int k = 0; k < 3; ++k) {
            auto load = [&](int l) {
                return _mm_loadu_si128(reinterpret_cast<const __m128i*>(&sv[idx[3 * l + k]]));
            };
            const __m256i a0 = _mm256_set_m128i(load(4), load(0)),
                          a1 = _mm256_set_m128i(load(5), load(1));
            const __m256i a2 = _mm256_set_m128i(load(6), load(2)),
                          a3 = _mm256_set_m128i(load(7), load(3));
            const __m256i t0 = _mm256_unpacklo_epi32(a0, a1), t1 = _mm256_unpacklo_epi32(a2, a3);
            const __m256i t2 = _mm256_unpackhi_epi32(a0, a1), t3 = _mm256_unpackhi_epi32(a2, a3);
            X[k] = _mm256_unpacklo_epi64(t0, t1);
            Y[k] = _mm256_unpackhi_epi64(t0, t1);
            Z[k] = _mm256_castsi256_ps(_mm256_unpacklo_epi64(t2, t3));
            const __m256i c = _mm256_unpackhi_epi64(t2, t3);
            code = _mm256_or_si256(code, c);
            codeAnd = _mm256_and_si256(codeAnd, c);
        }
        const __m256i zero = _mm256_setzero_si256();
        auto minmax = [](const __m256i* v, __m256i& lo, __m256i& hi) {
            lo = _mm256_min_epi32(_mm256_min_epi32(v[0], v[1]), v[2]);
            hi = _mm256_max_epi32(_mm256_max_epi32(v[0], v[1]), v[2]);
        };
        __m256i minX, maxX, minY, maxY;
        minmax(X, minX, maxX);
        minmax(Y, minY, maxY);
        const __m256i small = _mm256_and_si256(
            _mm256_cmpgt_epi32(_mm256_set1_epi32(1 << 14), _mm256_sub_epi32(maxX, minX)),
            _mm256_cmpgt_epi32(_mm256_set1_epi32(1 << 14), _mm256_sub_epi32(maxY, minY)));
        // signedArea() in 32 bits (exact for small lanes).
        const __m256i area = _mm256_sub_epi32(
            _mm256_mullo_epi32(_mm256_sub_epi32(X[1], X[0]), _mm256_sub_epi32(Y[2], Y[0])),
            _mm256_mullo_epi32(_mm256_sub_epi32(Y[1], Y[0]), _mm256_sub_epi32(X[2], X[0])));
        // culled(): zero, or the culled winding.
        const __m256i negative = _mm256_cmpgt_epi32(zero, area);
        const __m256i front =
            draw.mirrored ? _mm256_xor_si256(negative, _mm256_set1_epi32(-1)) : negative;
        __m256i culledMask = _mm256_cmpeq_epi32(area, zero);
        if (draw.cull == Cull::Back)
            culledMask =
                _mm256_or_si256(culledMask, _mm256_xor_si256(front, _mm256_set1_epi32(-1)));
        if (draw.cull == Cull::Front) culledMask = _mm256_or_si256(culledMask, front);
        // pixelBounds().
        const __m256i x0 = _mm256_max_epi32(
            zero, _mm256_srai_epi32(_mm256_add_epi32(minX, _mm256_set1_epi32(kSub / 2 - 1)), 8));
        const __m256i y0 = _mm256_max_epi32(
            zero, _mm256_srai_epi32(_mm256_add_epi32(minY, _mm256_set1_epi32(kSub / 2 - 1)), 8));
        const __m256i x1 = _mm256_min_epi32(
            _mm256_set1_epi32(width - 1),
            _mm256_srai_epi32(_mm256_sub_epi32(maxX, _mm256_set1_epi32(kSub / 2)), 8));
        const __m256i y1 = _mm256_min_epi32(
            _mm256_set1_epi32(height - 1),
            _mm256_srai_epi32(_mm256_sub_epi32(maxY, _mm256_set1_epi32(kSub / 2)), 8));
        const __m256i lastX = _mm256_sub_epi32(x1, x0), lastY = _mm256_sub_epi32(y1, y0);
        const __m256i empty =
            _mm256_or_si256(_mm256_cmpgt_epi32(zero, lastX), _mm256_cmpgt_epi32(zero, lastY));
        const __m256i one = _mm256_set1_epi32(1);
        const __m256i inside = _mm256_cmpeq_epi32(code, zero);
        const __m256i fast = _mm256_andnot_si256(
            _mm256_or_si256(
                _mm256_or_si256(_mm256_cmpgt_epi32(lastX, _mm256_set1_epi32(kEightSide - 1)),
                                _mm256_cmpgt_epi32(lastY, _mm256_set1_epi32(kEightSide - 1))),
                _mm256_cmpgt_epi32(_mm256_srai_epi32(y1, kBandShift),
                                   _mm256_srai_epi32(y0, kBandShift))),
            _mm256_and_si256(
                _mm256_and_si256(inside, small),
                _mm256_andnot_si256(_mm256_or_si256(culledMask, empty), _mm256_set1_epi32(-1))));
        // Dropped without a look: culled or empty small lanes inside the planes, and lanes
        // wholly outside one plane (or not finite).
        const __m256i dropped = _mm256_or_si256(
            _mm256_and_si256(_mm256_and_si256(inside, small), _mm256_or_si256(culledMask, empty)),
            _mm256_or_si256(
                _mm256_cmpgt_epi32(codeAnd, zero),
                _mm256_cmpgt_epi32(_mm256_and_si256(code, _mm256_set1_epi32(kNonFinite)), zero)));
        const int fastBits = _mm256_movemask_ps(_mm256_castsi256_ps(fast));
        const int otherBits = ~(fastBits | _mm256_movemask_ps(_mm256_castsi256_ps(dropped))) & 0xff;
        if (fastBits == 0) {
            for (int l = 0; l < 8; ++l)
                if (otherBits & (1 << l)) binTriangle(t + l);
            return;
        }
        // setUp(): counter-clockwise on screen (positive area), depth planes.
        const __m256 swapF = _mm256_castsi256_ps(negative);
        const __m256i X1 = _mm256_blendv_epi8(X[1], X[2], negative),
                      X2 = _mm256_blendv_epi8(X[2], X[1], negative);
        const __m256i Y1 = _mm256_blendv_epi8(Y[1], Y[2], negative),
                      Y2 = _mm256_blendv_epi8(Y[2], Y[1], negative);
        const __m256 Z1 = _mm256_blendv_ps(Z[1], Z[2], swapF),
                     Z2 = _mm256_blendv_ps(Z[2], Z[1], swapF);
        const __m256 invArea =
            _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_cvtepi32_ps(_mm256_abs_epi32(area)));
        const __m256 dz1 = _mm256_mul_ps(_mm256_sub_ps(Z1, Z[0]), invArea),
                     dz2 = _mm256_mul_ps(_mm256_sub_ps(Z2, Z[0]), invArea);
        // edgeFunctions() at the centre of (x0, y0).
        const __m256i px = _mm256_add_epi32(_mm256_slli_epi32(x0, 8), _mm256_set1_epi32(kSub / 2));
        const __m256i py = _mm256_add_epi32(_mm256_slli_epi32(y0, 8), _mm256_set1_epi32(kSub / 2));
        const __m256i VX[3] = {X[0], X1, X2}, VY[3] = {Y[0], Y1, Y2};
        __m256i row[3], stepX[3], stepY[3];
        for (int e = 0; e < 3; ++e) {
            const int a = e, b = (e + 1) % 3;
            const __m256i dx = _mm256_sub_epi32(VX[b], VX[a]), dy = _mm256_sub_epi32(VY[b], VY[a]);
            const __m256i topLeft = _mm256_or_si256(
                _mm256_cmpgt_epi32(zero, dy),
                _mm256_and_si256(_mm256_cmpeq_epi32(dy, zero), _mm256_cmpgt_epi32(dx, zero)));
            row[e] = _mm256_sub_epi32(_mm256_mullo_epi32(dx, _mm256_sub_epi32(py, VY[a])),
                                      _mm256_mullo_epi32(dy, _mm256_sub_epi32(px, VX[a])));
            row[e] = _mm256_sub_epi32(row[e], _mm256_andnot_si256(topLeft, one));
            stepX[e] = _mm256_slli_epi32(_mm256_sub_epi32(zero, dy), 8);
            stepY[e] = _mm256_slli_epi32(dx, 8);
        }
        constexpr int kCandidates = kEightSide * kEightSide;
        alignas(32) uint32_t words[kCandidates][8], depths[kCandidates][8], inBits[kCandidates][8];
        const __m256i word = _mm256_add_epi32(
            _mm256_set1_epi32(static_cast<int>(
                kFragment | static_cast<uint32_t>(t - chunk.firstTriangle) << kFragmentPixelBits)),
            _mm256_add_epi32(
                _mm256_slli_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), kFragmentPixelBits),
                _mm256_add_epi32(
                    _mm256_mullo_epi32(
                        _mm256_and_si256(y0, _mm256_set1_epi32(Rasterizer::kBandHeight - 1)),
                        _mm256_set1_epi32(width)),
                    x0)));
        // 2 × 2 candidates unless a lane needs 3 × 3 (most shadow-map triangles do not).
        const __m256i wide = _mm256_and_si256(
            fast, _mm256_or_si256(_mm256_cmpgt_epi32(lastX, one), _mm256_cmpgt_epi32(lastY, one)));
        const int side = _mm256_movemask_ps(_mm256_castsi256_ps(wide)) ? kEightSide : 2;
        const int candidates = side * side;
        for (int dy = 0; dy < side; ++dy)
            for (int dx = 0; dx < side; ++dx) {
                const int c = dy * side + dx;
                __m256i e[3];
                for (int k = 0; k < 3; ++k) {
                    e[k] = row[k];
                    for (int i = 0; i < dx; ++i) e[k] = _mm256_add_epi32(e[k], stepX[k]);
                    for (int i = 0; i < dy; ++i) e[k] = _mm256_add_epi32(e[k], stepY[k]);
                }
                __m256i in = _mm256_cmpgt_epi32(_mm256_or_si256(_mm256_or_si256(e[0], e[1]), e[2]),
                                                _mm256_set1_epi32(-1));
                if (dx)
                    in = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(dx), lastX), in);
                if (dy)
                    in = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(dy), lastY), in);
                const __m256 z =
                    _mm256_add_ps(_mm256_add_ps(Z[0], _mm256_mul_ps(_mm256_cvtepi32_ps(e[2]), dz1)),
                                  _mm256_mul_ps(_mm256_cvtepi32_ps(e[0]), dz2));
                _mm256_store_si256(reinterpret_cast<__m256i*>(words[c]),
                                   _mm256_add_epi32(word, _mm256_set1_epi32(dy * width + dx)));
                _mm256_store_ps(reinterpret_cast<float*>(depths[c]), z);
                _mm256_store_si256(reinterpret_cast<__m256i*>(inBits[c]),
                                   _mm256_and_si256(in, one));
            }
        // Lanes not on the fast path list nothing (their band is clamped into range: an empty
        // one may lie below the image).
        alignas(32) int32_t bandOf[8];
        _mm256_store_si256(
            reinterpret_cast<__m256i*>(bandOf),
            _mm256_min_epi32(_mm256_srai_epi32(y0, kBandShift), _mm256_set1_epi32(bands - 1)));
        for (int c = 0; c < candidates; ++c) {
            const __m256i bits = _mm256_load_si256(reinterpret_cast<const __m256i*>(inBits[c]));
            _mm256_store_si256(reinterpret_cast<__m256i*>(inBits[c]), _mm256_and_si256(bits, fast));
        }
        survivors += static_cast<unsigned>(__builtin_popcount(fastBits));
        auto emit = [&](int l) {
            uint32_t* out = scratch.words.data() + n;
            uint32_t* outBands = scratch.wordBands.data() + n;
            const uint32_t bandPair = static_cast<uint32_t>(bandOf[l]) * 0x10001u;
            size_t m = 0;
            for (int c = 0; c < candidates; ++c) {
                out[m] = words[c][l];
                out[m + 1] = depths[c][l];
                outBands[m] = outBands[m + 1] = bandPair;
                m += 2 * inBits[c][l];
            }
            n += m;
            count[bandOf[l]] += static_cast<uint32_t>(m);
        };
        reserve(16 * kCandidates);
        if (otherBits == 0) {
            // Without a branch per lane: which lanes list fragments is a coin toss too.
            for (int l = 0; l < 8; ++l) emit(l);
            return;
        }
        for (int l = 0; l < 8; ++l) {
            if (otherBits & (1 << l)) {
                binTriangle(t + l);
                reserve(16 * kCandidates);
            } else {
                emit(l);
            }
        }
    };
#endif
    // Triangles [t, runEnd): returns runEnd.
    auto binRun = [&](size_t t, size_t runEnd) {
#if defined(__AVX2__)
        if (fragments)
            for (; t + 8 <= runEnd; t += 8) {
                for (size_t l = 0; l < 8; ++l) prefetch(t + l);
                binEight(t);
            }
#endif
        for (; t < runEnd; ++t) {
            prefetch(t);
            binTriangle(t);
        }
        return runEnd;
    };
    for (size_t t = chunk.firstTriangle; t < end;) {
        size_t runEnd = end;
        if (!draw.clusters.empty()) {
            const size_t k = t / kClusterTriangles;
            runEnd = std::min(end, (k + 1) * kClusterTriangles);
            if (chunk.culler->culls(draw.clusters[k])) {
                clusterCulled += runEnd - t;
                t = runEnd;
                continue;
            }
        }
        t = binRun(t, runEnd);
    }
    for (int b = 0; b < bands; ++b) chunk.binOffsets[b + 1] += chunk.binOffsets[b];
    chunk.binned.resize(chunk.binOffsets[bands]);
    std::vector<uint32_t>& next = scratch.cursor;
    next.assign(chunk.binOffsets.begin(), chunk.binOffsets.end() - 1);
    for (size_t i = 0; i < n; ++i) {
        const uint32_t range = scratch.wordBands[i];
        for (uint32_t b = range & 0xffff; b <= range >> 16; ++b)
            chunk.binned[next[b]++] = scratch.words[i];
    }
    chunk.stats.trianglesIn = chunk.triangleCount;
    chunk.stats.trianglesSetUp = survivors;
    chunk.stats.trianglesClusterCulled = clusterCulled;
}

// Scans [minX, maxX] × [minY, maxY] of a small triangle (no edge value can overflow 32
// bits) a pixel at a time: the fallback of scanSmallAvx2() where AVX2 is not built in.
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
                if (z < depth[base + x] && z >= 0.0f) {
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
                const __m256 pass = _mm256_and_ps(
                    _mm256_castsi256_ps(inside), _mm256_and_ps(_mm256_cmp_ps(z, stored, _CMP_LT_OQ),
                                                               _mm256_cmp_ps(z, zero, _CMP_GE_OQ)));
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
template <bool WriteIds>
inline uint64_t fillSpan(float* __restrict depth, uint32_t* __restrict ids, int k0, int k1,
                         float zRow, float dzdx, uint32_t id) {
    uint64_t written = 0;
    for (int k = k0; k <= k1; ++k) {
        const float z = zRow + dzdx * static_cast<float>(k);
        const bool pass = (z < depth[k]) & (z >= 0.0f);
        depth[k] = pass ? z : depth[k];
        if constexpr (WriteIds) ids[k] = pass ? id : ids[k];
        written += pass;
    }
    return written;
}

// Triangles of 64 px and more: per row, the span where all three edge functions pass,
// solved exactly in 64-bit integers, then a vectorized depth test along it.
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
            written +=
                ids ? fillSpan<true>(depth + base, ids + base, int(k0), int(k1), zRow, dzdx, t.id)
                    : fillSpan<false>(depth + base, nullptr, int(k0), int(k1), zRow, dzdx, t.id);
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
inline void scanRows(const SetupTriangle& t, int y0, int y1, const BandBuffer& target,
                     RasterStats& stats) {
    const int minY = std::max<int>(t.minY, y0), maxY = std::min<int>(t.maxY, y1);
    if (minY > maxY) return;
#if defined(__AVX2__)
    if (t.small) scanSmallAvx2(t, t.minX, minY, t.maxX, maxY, target, stats);
#else
    if (t.small) scanSmall(t, t.minX, minY, t.maxX, maxY, target, stats);
#endif
    else
        scanLarge(t, t.minX, minY, t.maxX, maxY, target, stats);
}

// Phase two for one band of rows: every chunk's triangles in order.
void rasterBand(std::span<const Rasterizer::Chunk> chunks, int band, int width, int height,
                const BandBuffer& target, RasterStats& stats) {
    const int y0 = band * Rasterizer::kBandHeight,
              y1 = std::min(height, y0 + Rasterizer::kBandHeight) - 1;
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
                const bool pass = (z < stored) & (z >= 0.0f);
                target.depth[pixel] = pass ? z : stored;
                if (target.ids) {
                    const uint32_t id = draw.idBase + static_cast<uint32_t>(c.firstTriangle) +
                                        ((ref & ~kFragment) >> kFragmentPixelBits) + 1;
                    target.ids[pixel] = pass ? id : target.ids[pixel];
                }
                ++stats.fragmentsTested;
                stats.fragmentsWritten += pass;
                continue;
            }
            if (ref & kClipped) {
                scanRows(c.clipped[ref & ~kClipped], y0, y1, target, stats);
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
            scanRows(t, y0, y1, target, stats);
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
    return run(draws, target.width, target.height, &target, nullptr);
}

RasterStats Rasterizer::drawBands(std::span<const DrawCall> draws, int width, int height,
                                  const BandSink& sink) {
    return run(draws, width, height, nullptr, &sink);
}

RasterStats Rasterizer::run(std::span<const DrawCall> draws, int width, int height,
                            DepthTarget* target, const BandSink* sink) {
    const int bands = (height + kBandHeight - 1) / kBandHeight;

    using Clock = std::chrono::steady_clock;
    auto ms = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double, std::milli>(b - a).count();
    };
    const auto t0 = Clock::now();
    // Every vertex projected once, in blocks across the threads.
    screen_.resize(draws.size());
    struct Block {
        size_t draw, first, count;
    };
    constexpr size_t kBlock = 16384;
    std::vector<Block> blocks;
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
        for (size_t first = 0; first < n; first += kBlock)
            blocks.push_back({d, first, std::min(kBlock, n - first)});
    }
    pool_.parallelFor(blocks.size(), [&](size_t i, unsigned) {
        const Block& b = blocks[i];
        projectVertices(draws[b.draw], b.first, b.count, width, height, screen_[b.draw].data());
    });

    // Small chunks keep each chunk's bands few, so a band skips most references quickly.
    const auto t1 = Clock::now();
    size_t chunkCount = 0;
    for (const auto& d : draws)
        chunkCount += (d.indices.size() / 3 + kChunkTriangles - 1) / kChunkTriangles;
    if (chunks_.size() < chunkCount) chunks_.resize(chunkCount);
    cullers_.clear();
    for (const auto& d : draws) cullers_.emplace_back(d, width, height);
    size_t ci = 0;
    for (size_t d = 0; d < draws.size(); ++d) {
        size_t n = draws[d].indices.size() / 3;
        for (size_t first = 0; first < n; first += kChunkTriangles) {
            Chunk& c = chunks_[ci++];
            c.draw = &draws[d];
            c.culler = &cullers_[d];
            c.screen = screen_[d].data();
            c.firstTriangle = first;
            c.triangleCount = std::min(kChunkTriangles, n - first);
            c.stats = {};
        }
    }
    std::span<Chunk> chunks(chunks_.data(), chunkCount);
    binScratch_.resize(pool_.threadCount());
    pool_.parallelFor(chunks.size(), [&](size_t i, unsigned thread) {
        binChunk(chunks[i], binScratch_[thread], width, height, bands);
    });

    const auto t2 = Clock::now();
    std::vector<RasterStats> bandStats(static_cast<size_t>(bands));
    const size_t bandPixels = static_cast<size_t>(kBandHeight) * width;
    if (sink) {
        scratch_.resize(pool_.threadCount());
        for (auto& sc : scratch_) {
            sc.depth.resize(bandPixels);
            sc.ids.resize(bandPixels);
        }
    }
    pool_.parallelFor(bandStats.size(), [&](size_t band, unsigned thread) {
        RasterStats local;  // neighbouring bands' counters share cache lines
        const int y0 = static_cast<int>(band) * kBandHeight,
                  rows = std::min(kBandHeight, height - y0);
        if (target) {
            const size_t offset = static_cast<size_t>(y0) * width,
                         pixels = static_cast<size_t>(rows) * width;
            std::fill_n(target->depth.begin() + offset, pixels, 1.0f);
            if (target->writeIds) std::fill_n(target->id.begin() + offset, pixels, 0u);
            const BandBuffer out{target->depth.data() + offset,
                                 target->writeIds ? target->id.data() + offset : nullptr, width,
                                 y0};
            rasterBand(chunks, static_cast<int>(band), width, height, out, local);
        } else {
            // A band-sized buffer per thread, cleared per band and kept in cache: no
            // full-frame visibility buffer is ever allocated.
            Scratch& sc = scratch_[thread];
            std::fill_n(sc.depth.begin(), static_cast<size_t>(rows) * width, 1.0f);
            std::fill_n(sc.ids.begin(), static_cast<size_t>(rows) * width, 0u);
            rasterBand(chunks, static_cast<int>(band), width, height,
                       BandBuffer{sc.depth.data(), sc.ids.data(), width, y0}, local);
            (*sink)(BandView{y0, rows, width, sc.depth.data(), sc.ids.data()}, thread);
        }
        bandStats[band] = local;
    });

    const auto t3 = Clock::now();
    RasterStats total;
    total.projectMs = ms(t0, t1);
    total.binMs = ms(t1, t2);
    total.rasterMs = ms(t2, t3);
    for (const auto& c : chunks) {
        total.trianglesIn += c.stats.trianglesIn;
        total.trianglesSetUp += c.stats.trianglesSetUp;
        total.trianglesClusterCulled += c.stats.trianglesClusterCulled;
    }
    for (const auto& s : bandStats) {
        total.fragmentsTested += s.fragmentsTested;
        total.fragmentsWritten += s.fragmentsWritten;
    }
    return total;
}

}  // namespace toonkit
