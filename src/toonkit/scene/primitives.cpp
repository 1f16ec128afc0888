#include <algorithm>
#include <cmath>
#include <glm/gtc/constants.hpp>
#include <numeric>
#include <random>

#include "toonkit/scene/gltf_writer.h"

namespace toonkit {

MeshData makeUvSphere(float radius, int segments, int rings) {
    MeshData m;
    const float pi = glm::pi<float>();
    for (int r = 0; r <= rings; ++r) {
        float v = float(r) / rings, theta = v * pi;
        for (int s = 0; s <= segments; ++s) {
            // The seam column repeats the first and the poles are exact, so shared positions
            // are the same bits and the surface is closed (isClosedSurface).
            float u = float(s % segments) / segments, phi = u * 2 * pi;
            glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta),
                        -std::sin(theta) * std::sin(phi));
            if (r == 0 || r == rings) n = glm::vec3(0, r == 0 ? 1.0f : -1.0f, 0);
            m.normals.push_back(n);
            m.positions.push_back(n * radius);
        }
    }
    const int row = segments + 1;
    for (int r = 0; r < rings; ++r)
        for (int s = 0; s < segments; ++s) {
            uint32_t a = r * row + s, b = a + 1, c = a + row, d = c + 1;
            if (r != 0) m.indices.insert(m.indices.end(), {a, c, b});
            if (r != rings - 1) m.indices.insert(m.indices.end(), {b, c, d});
        }
    return m;
}

namespace {

// One vertex of a UV sphere at texture coordinate uv (glTF convention: v = 0 at the +Y pole).
void pushSphereVertex(MeshData& m, float radius, glm::vec2 uv, glm::vec3 normal) {
    m.normals.push_back(normal);
    m.positions.push_back(normal * radius);
    m.texcoords[0].push_back(uv);
}

glm::vec3 sphereNormal(glm::vec2 uv) {
    const float pi = glm::pi<float>();
    float theta = uv.y * pi, phi = uv.x * 2 * pi;
    return {std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
}

}  // namespace

MeshData makeUvSphereSeamed(float radius, int segments, int rings) {
    MeshData m;
    m.texcoords.resize(1);
    const glm::vec3 north(0, 1, 0), south(0, -1, 0);
    // Vertex layout: `segments` north pole copies, rings 1 … rings-1 of segments+1 vertices
    // each (the last column computed from u = 1, not copied from u = 0), `segments` south
    // pole copies. Each pole copy carries its triangle's middle u, as exporters split them.
    for (int s = 0; s < segments; ++s)
        pushSphereVertex(m, radius, {(s + 0.5f) / segments, 0.0f}, north);
    for (int r = 1; r < rings; ++r)
        for (int s = 0; s <= segments; ++s) {
            glm::vec2 uv(float(s) / segments, float(r) / rings);
            pushSphereVertex(m, radius, uv, sphereNormal(uv));
        }
    for (int s = 0; s < segments; ++s)
        pushSphereVertex(m, radius, {(s + 0.5f) / segments, 1.0f}, south);

    const uint32_t row = segments + 1, firstRing = segments;
    const uint32_t lastRing = firstRing + (rings - 2) * row, southPole = lastRing + row;
    for (uint32_t s = 0; s < uint32_t(segments); ++s)
        m.indices.insert(m.indices.end(), {s, firstRing + s, firstRing + s + 1});
    for (uint32_t r = 0; r + 2 < uint32_t(rings); ++r)
        for (uint32_t s = 0; s < uint32_t(segments); ++s) {
            uint32_t a = firstRing + r * row + s, b = a + 1, c = a + row, d = c + 1;
            m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
        }
    for (uint32_t s = 0; s < uint32_t(segments); ++s)
        m.indices.insert(m.indices.end(), {lastRing + s, southPole + s, lastRing + s + 1});
    return m;
}

MeshData makeQuad(float half, glm::vec2 uv0, glm::vec2 uv1) {
    MeshData m;
    m.positions = {{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}};
    m.normals.assign(4, glm::vec3(0, 0, 1));
    m.indices = {0, 1, 2, 0, 2, 3};
    m.texcoords = {{{uv0.x, uv0.y}, {uv1.x, uv0.y}, {uv1.x, uv1.y}, {uv0.x, uv1.y}}};
    return m;
}

MeshData makeBox(glm::vec3 h) {
    MeshData m;
    const glm::vec3 normals[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                  {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    for (const auto& n : normals) {
        glm::vec3 u = std::abs(n.y) > 0.5f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
        glm::vec3 v = glm::cross(n, u);
        uint32_t base = static_cast<uint32_t>(m.positions.size());
        const float sgn[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
        for (auto& sg : sgn) {
            m.positions.push_back((n + sg[0] * u + sg[1] * v) * h);
            m.normals.push_back(n);
        }
        // u × v = n, so (−u−v) → (u−v) → (u+v) is counter-clockwise seen from outside.
        m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
    return m;
}

MeshData makePlane(float s) {
    MeshData m;
    m.positions = {{-s, 0, -s}, {-s, 0, s}, {s, 0, s}, {s, 0, -s}};
    m.normals.assign(4, glm::vec3(0, 1, 0));
    m.indices = {0, 1, 2, 0, 2, 3};
    return m;
}

MeshData makeIcosahedron(float radius) {
    const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
    std::vector<glm::vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (auto& p : v) p = glm::normalize(p) * radius;
    const uint32_t f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    MeshData m;
    for (const auto& tri : f) {
        glm::vec3 a = v[tri[0]], b = v[tri[1]], c = v[tri[2]];
        glm::vec3 n = glm::normalize(glm::cross(b - a, c - a));
        uint32_t base = static_cast<uint32_t>(m.positions.size());
        m.positions.insert(m.positions.end(), {a, b, c});
        m.normals.insert(m.normals.end(), {n, n, n});
        m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
    }
    return m;
}

MeshData makeTorus(float R, float r, int segments, int sides) {
    MeshData m;
    const float pi = glm::pi<float>();
    for (int i = 0; i <= segments; ++i) {
        float u = 2 * pi * i / segments;
        glm::vec3 center(R * std::cos(u), 0, -R * std::sin(u));
        for (int j = 0; j <= sides; ++j) {
            float w = 2 * pi * j / sides;
            glm::vec3 n(std::cos(w) * std::cos(u), std::sin(w), -std::cos(w) * std::sin(u));
            m.positions.push_back(center + r * n);
            m.normals.push_back(n);
        }
    }
    const int row = sides + 1;
    for (int i = 0; i < segments; ++i)
        for (int j = 0; j < sides; ++j) {
            uint32_t a = i * row + j, b = a + 1, c = a + row, d = c + 1;
            m.indices.insert(m.indices.end(), {a, c, d, a, d, b});
        }
    return m;
}

std::vector<uint32_t> shuffledTriangles(std::span<const uint32_t> indices, uint32_t seed) {
    std::vector<uint32_t> order(indices.size() / 3);
    std::iota(order.begin(), order.end(), 0u);
    std::shuffle(order.begin(), order.end(), std::mt19937(seed));
    std::vector<uint32_t> out;
    out.reserve(order.size() * 3);
    for (const uint32_t t : order) out.insert(out.end(), &indices[3 * t], &indices[3 * t + 3]);
    return out;
}

}  // namespace toonkit
