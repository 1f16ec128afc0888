#include "toonkit/raster/rasterizer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>

namespace toonkit {

void DepthTarget::reset(int w, int h, bool ids) {
    width = w;
    height = h;
    writeIds = ids;
    depth.assign(static_cast<size_t>(w) * h, 1.0f);
    if (ids) id.assign(static_cast<size_t>(w) * h, 0u);
    else id.clear();
}

namespace {

constexpr int kSub = 1 << Rasterizer::kSubpixelBits;
// Clip-space guard band: geometry is clipped to |x|, |y| <= kGuard * w, which keeps the
// fixed-point coordinates well inside 32 bits for any image size toonkit accepts.
constexpr float kGuard = 4.0f;

struct SetupTriangle {
    int32_t x[3], y[3];  // raster position in 1/256 pixel, y down
    float z0, dzdx, dzdy;  // window depth at vertex 0 and its gradient per pixel
    float fx0, fy0;        // vertex 0 in pixels
    int16_t minX, minY, maxX, maxY;  // inclusive pixel bounds
    uint32_t id;
};

struct Chunk {
    const DrawCall* draw;
    size_t firstTriangle, triangleCount;
    std::vector<SetupTriangle> tris;
    std::vector<uint32_t> binOffsets;  // per tile, into binned
    std::vector<uint32_t> binned;      // triangle indices into tris, grouped by tile
    RasterStats stats;
};

// Signed distance to the clip planes: >= 0 inside.
inline float planeDistance(const glm::vec4& p, int plane) {
    switch (plane) {
        case 0: return p.z + p.w;            // near
        case 1: return p.w - p.z;            // far
        case 2: return kGuard * p.w - p.x;   // right guard
        case 3: return kGuard * p.w + p.x;   // left guard
        case 4: return kGuard * p.w - p.y;   // top guard
        default: return kGuard * p.w + p.y;  // bottom guard
    }
}

inline unsigned outcode(const glm::vec4& p) {
    unsigned c = 0;
    for (int i = 0; i < 6; ++i) c |= (planeDistance(p, i) < 0 ? 1u : 0u) << i;
    return c;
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

class Setup {
public:
    Setup(int width, int height) : width_(width), height_(height) {}

    // Projects, culls and appends one (already clipped) triangle.
    void emit(const glm::vec4& a, const glm::vec4& b, const glm::vec4& c, const DrawCall& draw, uint32_t id,
              Chunk& out) {
        const glm::vec4* v[3] = {&a, &b, &c};
        int32_t X[3], Y[3];
        float Z[3];
        for (int i = 0; i < 3; ++i) {
            float invW = 1.0f / v[i]->w;
            float sx = (v[i]->x * invW * 0.5f + 0.5f) * width_;
            float sy = (0.5f - v[i]->y * invW * 0.5f) * height_;
            X[i] = roundToInt(sx * kSub);
            Y[i] = roundToInt(sy * kSub);
            Z[i] = v[i]->z * invW * 0.5f + 0.5f;
        }
        int64_t area = int64_t(X[1] - X[0]) * (Y[2] - Y[0]) - int64_t(Y[1] - Y[0]) * (X[2] - X[0]);
        if (area == 0) return;
        // glTF's front faces are counter-clockwise in NDC (y up), so negative area here (y down).
        bool front = (area < 0) != draw.mirrored;
        if ((draw.cull == Cull::Back && !front) || (draw.cull == Cull::Front && front)) return;
        if (area < 0) {
            std::swap(X[1], X[2]);
            std::swap(Y[1], Y[2]);
            std::swap(Z[1], Z[2]);
        }
        int32_t minX = std::min({X[0], X[1], X[2]}), maxX = std::max({X[0], X[1], X[2]});
        int32_t minY = std::min({Y[0], Y[1], Y[2]}), maxY = std::max({Y[0], Y[1], Y[2]});
        // Pixel centres at (i + 0.5): the first centre >= min and the last <= max.
        int px0 = std::max(0, (minX - kSub / 2 + kSub - 1) >> Rasterizer::kSubpixelBits);
        int py0 = std::max(0, (minY - kSub / 2 + kSub - 1) >> Rasterizer::kSubpixelBits);
        int px1 = std::min(width_ - 1, (maxX - kSub / 2) >> Rasterizer::kSubpixelBits);
        int py1 = std::min(height_ - 1, (maxY - kSub / 2) >> Rasterizer::kSubpixelBits);
        if (px0 > px1 || py0 > py1) return;

        SetupTriangle t;
        std::copy(X, X + 3, t.x);
        std::copy(Y, Y + 3, t.y);
        float fx[3], fy[3];
        for (int i = 0; i < 3; ++i) {
            fx[i] = X[i] / float(kSub);
            fy[i] = Y[i] / float(kSub);
        }
        double det = double(fx[1] - fx[0]) * (fy[2] - fy[0]) - double(fy[1] - fy[0]) * (fx[2] - fx[0]);
        double dz1 = Z[1] - Z[0], dz2 = Z[2] - Z[0];
        t.dzdx = static_cast<float>((dz1 * (fy[2] - fy[0]) - dz2 * (fy[1] - fy[0])) / det);
        t.dzdy = static_cast<float>((dz2 * (fx[1] - fx[0]) - dz1 * (fx[2] - fx[0])) / det);
        t.z0 = Z[0];
        t.fx0 = fx[0];
        t.fy0 = fy[0];
        t.minX = static_cast<int16_t>(px0);
        t.minY = static_cast<int16_t>(py0);
        t.maxX = static_cast<int16_t>(px1);
        t.maxY = static_cast<int16_t>(py1);
        t.id = id;
        out.tris.push_back(t);
    }

private:
    int width_, height_;
};

void setupChunk(Chunk& chunk, int width, int height) {
    Setup setup(width, height);
    const DrawCall& draw = *chunk.draw;
    chunk.tris.clear();
    chunk.tris.reserve(chunk.triangleCount);
    for (size_t t = chunk.firstTriangle; t < chunk.firstTriangle + chunk.triangleCount; ++t) {
        const uint32_t* idx = &draw.indices[t * 3];
        glm::vec4 v0 = draw.clipPositions[idx[0]], v1 = draw.clipPositions[idx[1]], v2 = draw.clipPositions[idx[2]];
        uint32_t id = draw.idBase + static_cast<uint32_t>(t) + 1;
        if (!std::isfinite(v0.x + v0.y + v0.z + v0.w + v1.x + v1.y + v1.z + v1.w + v2.x + v2.y + v2.z + v2.w))
            continue;  // overflowed geometry draws nothing rather than undefined pixels
        unsigned c0 = outcode(v0), c1 = outcode(v1), c2 = outcode(v2);
        if (c0 & c1 & c2) continue;  // wholly outside one plane
        if ((c0 | c1 | c2) == 0) {
            setup.emit(v0, v1, v2, draw, id, chunk);
            continue;
        }
        std::array<glm::vec4, 12> poly{v0, v1, v2};
        int n = clipPolygon(poly, 3, c0 | c1 | c2);
        for (int i = 1; i + 1 < n; ++i) setup.emit(poly[0], poly[i], poly[i + 1], draw, id, chunk);
    }
    chunk.stats.trianglesIn = chunk.triangleCount;
    chunk.stats.trianglesSetUp = chunk.tris.size();
}

void binChunk(Chunk& chunk, int tilesX, int tilesY) {
    const int shift = 6;  // kTileSize == 64
    static_assert(Rasterizer::kTileSize == 64);
    const size_t tileCount = static_cast<size_t>(tilesX) * tilesY;
    chunk.binOffsets.assign(tileCount + 1, 0);
    for (const auto& t : chunk.tris)
        for (int ty = t.minY >> shift; ty <= t.maxY >> shift; ++ty)
            for (int tx = t.minX >> shift; tx <= t.maxX >> shift; ++tx) ++chunk.binOffsets[ty * tilesX + tx + 1];
    for (size_t i = 0; i < tileCount; ++i) chunk.binOffsets[i + 1] += chunk.binOffsets[i];
    chunk.binned.resize(chunk.binOffsets[tileCount]);
    std::vector<uint32_t> cursor(chunk.binOffsets.begin(), chunk.binOffsets.end() - 1);
    for (uint32_t i = 0; i < chunk.tris.size(); ++i) {
        const auto& t = chunk.tris[i];
        for (int ty = t.minY >> shift; ty <= t.maxY >> shift; ++ty)
            for (int tx = t.minX >> shift; tx <= t.maxX >> shift; ++tx) chunk.binned[cursor[ty * tilesX + tx]++] = i;
    }
}

// Rasterizes one triangle inside the tile's pixel rectangle [x0, x1] × [y0, y1].
inline void rasterTriangle(const SetupTriangle& t, int x0, int y0, int x1, int y1, DepthTarget& target,
                           RasterStats& stats) {
    const int minX = std::max<int>(t.minX, x0), maxX = std::min<int>(t.maxX, x1);
    const int minY = std::max<int>(t.minY, y0), maxY = std::min<int>(t.maxY, y1);
    if (minX > maxX || minY > maxY) return;
    int64_t A[3], B[3], C[3];
    for (int e = 0; e < 3; ++e) {
        int a = e, b = (e + 1) % 3;
        int64_t dx = t.x[b] - t.x[a], dy = t.y[b] - t.y[a];
        // E(p) = dx * (py - ay) - dy * (px - ax); inside where E >= 0 on top-left edges, > 0 elsewhere.
        A[e] = -dy;
        B[e] = dx;
        bool topLeft = dy < 0 || (dy == 0 && dx > 0);
        C[e] = dy * t.x[a] - dx * t.y[a] - (topLeft ? 0 : 1);
    }
    const int64_t px = int64_t(minX) * kSub + kSub / 2, py = int64_t(minY) * kSub + kSub / 2;
    int64_t row[3];
    for (int e = 0; e < 3; ++e) row[e] = A[e] * px + B[e] * py + C[e];
    const int64_t stepX[3] = {A[0] * kSub, A[1] * kSub, A[2] * kSub};
    const int64_t stepY[3] = {B[0] * kSub, B[1] * kSub, B[2] * kSub};
    const int W = target.width;
    float* depth = target.depth.data();
    uint32_t* ids = target.writeIds ? target.id.data() : nullptr;
    uint64_t tested = 0, written = 0;
    for (int y = minY; y <= maxY; ++y) {
        int64_t e0 = row[0], e1 = row[1], e2 = row[2];
        float zRow = t.z0 + t.dzdx * (minX + 0.5f - t.fx0) + t.dzdy * (y + 0.5f - t.fy0);
        size_t base = static_cast<size_t>(y) * W;
        for (int x = minX; x <= maxX; ++x) {
            if ((e0 | e1 | e2) >= 0) {
                float z = zRow + t.dzdx * (x - minX);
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

}  // namespace

RasterStats Rasterizer::draw(std::span<const DrawCall> draws, DepthTarget& target) {
    constexpr size_t kChunkTriangles = 8192;
    std::vector<Chunk> chunks;
    for (const auto& d : draws) {
        size_t n = d.indices.size() / 3;
        for (size_t first = 0; first < n; first += kChunkTriangles)
            chunks.push_back(Chunk{&d, first, std::min(kChunkTriangles, n - first), {}, {}, {}, {}});
    }
    const int tilesX = (target.width + kTileSize - 1) / kTileSize;
    const int tilesY = (target.height + kTileSize - 1) / kTileSize;
    pool_.parallelFor(chunks.size(), [&](size_t i, unsigned) {
        setupChunk(chunks[i], target.width, target.height);
        binChunk(chunks[i], tilesX, tilesY);
    });

    std::vector<RasterStats> tileStats(static_cast<size_t>(tilesX) * tilesY);
    pool_.parallelFor(tileStats.size(), [&](size_t tile, unsigned) {
        const int tx = static_cast<int>(tile % tilesX), ty = static_cast<int>(tile / tilesX);
        const int x0 = tx * kTileSize, y0 = ty * kTileSize;
        const int x1 = std::min(target.width, x0 + kTileSize) - 1, y1 = std::min(target.height, y0 + kTileSize) - 1;
        for (const auto& c : chunks)
            for (uint32_t k = c.binOffsets[tile]; k < c.binOffsets[tile + 1]; ++k)
                rasterTriangle(c.tris[c.binned[k]], x0, y0, x1, y1, target, tileStats[tile]);
    });

    RasterStats total;
    for (const auto& c : chunks) {
        total.trianglesIn += c.stats.trianglesIn;
        total.trianglesSetUp += c.stats.trianglesSetUp;
    }
    for (const auto& s : tileStats) {
        total.fragmentsTested += s.fragmentsTested;
        total.fragmentsWritten += s.fragmentsWritten;
    }
    return total;
}

}  // namespace toonkit
