#include "toonkit/model/outline.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <glm/gtc/matrix_inverse.hpp>
#include <span>
#include <vector>

#include "toonkit/util/threadpool.h"

namespace toonkit {

namespace {
glm::vec3 safeNormalize(const glm::vec3& v) {
    float len = glm::length(v);
    return len > 0 ? v / len : glm::vec3(0);
}
}  // namespace

glm::vec4 outlineClipPosition(const Material& m, const OutlineTransform& xf,
                              const glm::vec3& objectPosition, const glm::vec3& objectNormal) {
    glm::vec4 clip;
    switch (m.outlineSpace) {
        case OutlineSpace::Object: {
            glm::vec3 p = objectPosition + m.outlineSize * safeNormalize(objectNormal);
            clip = xf.clipFromWorld * (xf.worldFromObject * glm::vec4(p, 1));
            break;
        }
        case OutlineSpace::World: {
            glm::vec3 world = glm::vec3(xf.worldFromObject * glm::vec4(objectPosition, 1));
            glm::vec3 n = safeNormalize(xf.worldNormalFromObject * objectNormal);
            clip = xf.clipFromWorld * glm::vec4(world + m.outlineSize * n, 1);
            break;
        }
        case OutlineSpace::Screen: {
            glm::vec3 world = glm::vec3(xf.worldFromObject * glm::vec4(objectPosition, 1));
            clip = xf.clipFromWorld * glm::vec4(world, 1);
            glm::vec3 n = safeNormalize(xf.worldNormalFromObject * objectNormal);
            glm::vec2 projected = glm::vec2(xf.clipFromWorld * glm::vec4(n, 0));
            // Measured in an isotropic frame (x scaled by the aspect), then back to NDC.
            glm::vec2 iso(projected.x * xf.aspect, projected.y);
            float len = glm::length(iso);
            if (len > 0) {
                glm::vec2 d = iso / len;
                d.x /= xf.aspect;
                clip.x += d.x * 2.0f * m.outlineSize * clip.w;
                clip.y += d.y * 2.0f * m.outlineSize * clip.w;
            }
            break;
        }
    }
    clip.z += m.depthOffset;
    return clip;
}

void outlineClipPositions(const Material& m, const OutlineTransform& xf,
                          std::span<const glm::vec3> objectPositions,
                          std::span<const glm::vec3> objectNormals, std::span<glm::vec4> clipOut) {
    const size_t count = objectPositions.size();
    if (m.outlineSpace != OutlineSpace::Object) {
        for (size_t i = 0; i < count; ++i)
            clipOut[i] = outlineClipPosition(m, xf, objectPositions[i], objectNormals[i]);
        return;
    }
    // p + size · safeNormalize(n), then clipFromWorld × (worldFromObject × (p, 1)), each in
    // glm's order of operations.
    const glm::mat4& W = xf.worldFromObject;
    const glm::mat4& C = xf.clipFromWorld;
    const float size = m.outlineSize, offset = m.depthOffset;
    constexpr size_t kLanes = 64;
    for (size_t first = 0; first < count; first += kLanes) {
        const size_t k = std::min(kLanes, count - first);
        float in[6][kLanes], res[4][kLanes];
        for (size_t i = 0; i < k; ++i)
            for (int j = 0; j < 3; ++j) {
                in[j][i] = objectPositions[first + i][j];
                in[3 + j][i] = objectNormals[first + i][j];
            }
        for (size_t i = 0; i < k; ++i) {
            const float a = in[3][i], b = in[4][i], c = in[5][i];
            const float len = std::sqrt(a * a + b * b + c * c);
            const bool ok = len > 0;
            const float x = in[0][i] + size * (ok ? a / len : 0.0f);
            const float y = in[1][i] + size * (ok ? b / len : 0.0f);
            const float z = in[2][i] + size * (ok ? c / len : 0.0f);
            const float wx = (W[0][0] * x + W[1][0] * y) + (W[2][0] * z + W[3][0] * 1.0f);
            const float wy = (W[0][1] * x + W[1][1] * y) + (W[2][1] * z + W[3][1] * 1.0f);
            const float wz = (W[0][2] * x + W[1][2] * y) + (W[2][2] * z + W[3][2] * 1.0f);
            const float ww = (W[0][3] * x + W[1][3] * y) + (W[2][3] * z + W[3][3] * 1.0f);
            res[0][i] = (C[0][0] * wx + C[1][0] * wy) + (C[2][0] * wz + C[3][0] * ww);
            res[1][i] = (C[0][1] * wx + C[1][1] * wy) + (C[2][1] * wz + C[3][1] * ww);
            res[2][i] = (C[0][2] * wx + C[1][2] * wy) + (C[2][2] * wz + C[3][2] * ww) + offset;
            res[3][i] = (C[0][3] * wx + C[1][3] * wy) + (C[2][3] * wz + C[3][3] * ww);
        }
        for (size_t i = 0; i < k; ++i)
            clipOut[first + i] = glm::vec4(res[0][i], res[1][i], res[2][i], res[3][i]);
    }
}

namespace {

// The grid of smoothOutlineNormals(): cells of kCell (a power of two, so that a cell's
// bounds are exact in double), far larger than the tolerance, so that a vertex's matches lie
// in its own cell or across a face it is near. Cells are hashed into 2^k buckets, at least
// twice the vertex count, and the vertices sorted by bucket (in index order within one), with
// their positions and normals: a bucket is then read as one stretch.
struct VertexGrid {
    static constexpr double kCell = 1.0 / 1024;
    struct Entry {
        glm::vec3 position, normal;
        uint32_t vertex;
    };
    std::vector<Entry> sorted;
    std::vector<uint32_t> bucketStart;  // bucket b holds sorted[bucketStart[b], bucketStart[b + 1])
    uint64_t mask = 0;

    static glm::i64vec3 cellOf(const glm::vec3& p) {
        auto axis = [](float v) {
            constexpr double kLimit = 4e18;  // within int64: far-off vertices share end cells
            return static_cast<int64_t>(std::clamp(std::floor(double(v) / kCell), -kLimit, kLimit));
        };
        return {axis(p.x), axis(p.y), axis(p.z)};
    }
    uint64_t bucketOf(const glm::i64vec3& c) const {
        uint64_t h = static_cast<uint64_t>(c.x) * 0x9E3779B97F4A7C15ull;
        h ^= static_cast<uint64_t>(c.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
        h ^= static_cast<uint64_t>(c.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
        return (h ^ (h >> 29)) & mask;
    }

    // Only finite positions are placed.
    VertexGrid(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals) {
        const size_t n = positions.size();
        size_t buckets = 16;
        while (buckets < 2 * n) buckets *= 2;
        mask = buckets - 1;
        constexpr uint32_t kNotPlaced = UINT32_MAX;  // above every bucket (at most 2^32 - 1)
        std::vector<uint32_t> bucket(n, kNotPlaced);
        bucketStart.assign(buckets + 1, 0);
        for (size_t i = 0; i < n; ++i) {
            const glm::vec3& p = positions[i];
            if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
            bucket[i] = static_cast<uint32_t>(bucketOf(cellOf(p)));
            ++bucketStart[bucket[i] + 1];
        }
        for (size_t b = 0; b < buckets; ++b) bucketStart[b + 1] += bucketStart[b];
        sorted.resize(bucketStart[buckets]);
        std::vector<uint32_t> next(bucketStart.begin(), bucketStart.end() - 1);
        for (size_t i = 0; i < n; ++i)
            if (bucket[i] != kNotPlaced)
                sorted[next[bucket[i]]++] = {positions[i], normals[i], static_cast<uint32_t>(i)};
    }

    // Adds to `sum`, in order, the normals of the vertices in `cell` within `tolerance` of p,
    // each coordinate (the bucket's other cells skipped).
    void addNormalsNear(const glm::i64vec3& cell, const glm::dvec3& p, double tolerance,
                        glm::dvec3& sum) const {
        const uint64_t b = bucketOf(cell);
        for (uint32_t k = bucketStart[b]; k < bucketStart[b + 1]; ++k) {
            const glm::dvec3 d = glm::abs(glm::dvec3(sorted[k].position) - p);
            if (d.x <= tolerance && d.y <= tolerance && d.z <= tolerance &&
                cellOf(sorted[k].position) == cell)
                sum += glm::dvec3(sorted[k].normal);
        }
    }
};

}  // namespace

std::vector<glm::vec3> smoothOutlineNormals(std::span<const glm::vec3> positions,
                                            std::span<const glm::vec3> normals, ThreadPool* pool) {
    constexpr double kTolerance = 1e-6;
    // A neighbour cell is searched from within twice the tolerance of the face between them:
    // the float-to-double differences below are exact, and so are the cells' bounds.
    constexpr double kReach = 2 * kTolerance;
    const VertexGrid grid(positions, normals);
    std::vector<glm::vec3> out(normals.begin(), normals.end());  // a vertex that is not finite
                                                                 // matches nothing, itself included
    // Bucket by bucket, so that a vertex's own cell is the stretch being read; in blocks
    // across the pool's threads (each vertex's sum is its own).
    auto smooth = [&](const VertexGrid::Entry& e) {
        const glm::dvec3 p(e.position);
        const glm::i64vec3 c = VertexGrid::cellOf(e.position);
        // Per axis, the neighbours worth searching: from lo to hi of -1, 0, +1.
        int lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            const double low = double(c[a]) * VertexGrid::kCell;
            lo[a] = p[a] - low <= kReach ? -1 : 0;
            hi[a] = low + VertexGrid::kCell - p[a] <= kReach ? 1 : 0;
        }
        glm::dvec3 sum(0);
        for (int dz = lo[2]; dz <= hi[2]; ++dz)
            for (int dy = lo[1]; dy <= hi[1]; ++dy)
                for (int dx = lo[0]; dx <= hi[0]; ++dx)
                    grid.addNormalsNear(c + glm::i64vec3(dx, dy, dz), p, kTolerance, sum);
        const double len = glm::length(sum);
        if (len > 1e-12) out[e.vertex] = glm::vec3(sum / len);
    };
    forBlocks(grid.sorted.size(), size_t(1) << 14, pool, [&](size_t first, size_t count) {
        for (size_t k = first; k < first + count; ++k) smooth(grid.sorted[k]);
    });
    return out;
}

std::span<const glm::vec3> SmoothNormalsCache::get(size_t mesh,
                                                   std::span<const glm::vec3> positions,
                                                   std::span<const glm::vec3> normals,
                                                   ThreadPool* pool) {
    if (entries_.size() <= mesh) entries_.resize(mesh + 1);
    Entry& e = entries_[mesh];
    auto same = [](const std::vector<glm::vec3>& kept, std::span<const glm::vec3> now) {
        return kept.size() == now.size() &&
               std::memcmp(kept.data(), now.data(), now.size_bytes()) == 0;
    };
    if (e.smooth.empty() || !same(e.positions, positions) || !same(e.normals, normals)) {
        e.positions.assign(positions.begin(), positions.end());
        e.normals.assign(normals.begin(), normals.end());
        e.smooth = smoothOutlineNormals(positions, normals, pool);
        ++computed_;
    }
    e.used = true;
    return e.smooth;
}

void SmoothNormalsCache::endFrame() {
    for (Entry& e : entries_) {
        if (!e.used) e = Entry{};
        e.used = false;
    }
}

std::vector<glm::vec3> outlineHullWorldPositions(const MeshInstance& mesh, const Material& m,
                                                 const glm::mat4& clipFromWorld, float aspect) {
    OutlineTransform xf{mesh.worldFromObject,
                        glm::inverseTranspose(glm::mat3(mesh.worldFromObject)), clipFromWorld,
                        aspect};
    std::vector<glm::vec3> smooth;
    if (m.outlineNormals == OutlineNormals::Smooth)
        smooth = smoothOutlineNormals(mesh.objectPositions, mesh.objectNormals);
    const auto& normals = smooth.empty() ? mesh.objectNormals : smooth;
    const glm::mat4 worldFromClip = glm::inverse(clipFromWorld);
    std::vector<glm::vec3> out(mesh.objectPositions.size());
    for (size_t v = 0; v < out.size(); ++v) {
        // Unprojecting the hull's clip position keeps its pixel and moves it along the camera
        // ray to the offset depth: what a depth test sees of z_clip += _DepthOffset.
        glm::vec4 c = outlineClipPosition(m, xf, mesh.objectPositions[v], normals[v]);
        glm::vec4 w = worldFromClip * c;
        out[v] = glm::vec3(w) / w.w;
    }
    return out;
}

}  // namespace toonkit
