#include "toonkit/scene/topology.h"

#include <bit>
#include <vector>

namespace toonkit {

namespace {

// SplitMix64's finaliser: a bijective 64-bit mix.
inline uint64_t mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

inline uint64_t positionHash(const glm::vec3& p) {
    // + 0.0f turns -0 into +0: the same point.
    const uint64_t x = std::bit_cast<uint32_t>(p.x + 0.0f), y = std::bit_cast<uint32_t>(p.y + 0.0f),
                   z = std::bit_cast<uint32_t>(p.z + 0.0f);
    return mix(mix(mix(x) ^ y) ^ z);
}

inline uint64_t edgeHash(uint64_t from, uint64_t to) { return mix(from * 0x9e3779b97f4a7c15ull + mix(to)); }

}  // namespace

bool isClosedSurface(std::span<const glm::vec3> positions, std::span<const uint32_t> indices) {
    if (indices.size() < 12) return false;  // fewer than 4 triangles close nothing
    std::vector<uint64_t> vertexHash(positions.size());
    for (size_t v = 0; v < positions.size(); ++v) vertexHash[v] = positionHash(positions[v]);
    uint64_t forward = 0, backward = 0;
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const uint32_t i[3] = {indices[t], indices[t + 1], indices[t + 2]};
        if (i[0] >= positions.size() || i[1] >= positions.size() || i[2] >= positions.size()) return false;
        for (int e = 0; e < 3; ++e) {
            const uint64_t a = vertexHash[i[e]], b = vertexHash[i[(e + 1) % 3]];
            forward += edgeHash(a, b);
            backward += edgeHash(b, a);
        }
    }
    return forward == backward;
}

}  // namespace toonkit
