#include "toonkit/model/outline.h"

#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace toonkit {

namespace {
glm::vec3 safeNormalize(const glm::vec3& v) {
    float len = glm::length(v);
    return len > 0 ? v / len : glm::vec3(0);
}
}  // namespace

glm::vec4 outlineClipPosition(const Material& m, const OutlineTransform& xf, const glm::vec3& objectPosition,
                              const glm::vec3& objectNormal) {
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

std::vector<glm::vec3> smoothOutlineNormals(std::span<const glm::vec3> positions,
                                            std::span<const glm::vec3> normals) {
    constexpr double kTolerance = 1e-6;
    constexpr double kCell = 1e-5;  // cells larger than the tolerance: only neighbours can match
    auto cellOf = [](const glm::vec3& p) {
        return glm::i64vec3(std::floor(p.x / kCell), std::floor(p.y / kCell), std::floor(p.z / kCell));
    };
    auto key = [](const glm::i64vec3& c) {
        uint64_t h = static_cast<uint64_t>(c.x) * 0x9E3779B97F4A7C15ull;
        h ^= static_cast<uint64_t>(c.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
        h ^= static_cast<uint64_t>(c.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
        return h;
    };
    std::unordered_multimap<uint64_t, uint32_t> grid;
    grid.reserve(positions.size());
    for (uint32_t i = 0; i < positions.size(); ++i) grid.emplace(key(cellOf(positions[i])), i);

    std::vector<glm::vec3> out(positions.size());
    for (uint32_t i = 0; i < positions.size(); ++i) {
        glm::dvec3 sum(0);
        glm::i64vec3 c = cellOf(positions[i]);
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    glm::i64vec3 cell = c + glm::i64vec3(dx, dy, dz);
                    auto range = grid.equal_range(key(cell));
                    for (auto it = range.first; it != range.second; ++it) {
                        if (cellOf(positions[it->second]) != cell) continue;  // a hash collision
                        glm::dvec3 d = glm::abs(glm::dvec3(positions[it->second]) - glm::dvec3(positions[i]));
                        if (d.x <= kTolerance && d.y <= kTolerance && d.z <= kTolerance)
                            sum += glm::dvec3(normals[it->second]);
                    }
                }
        double len = glm::length(sum);
        out[i] = len > 1e-12 ? glm::vec3(sum / len) : normals[i];
    }
    return out;
}

}  // namespace toonkit
