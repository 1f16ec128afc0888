#pragma once
// Facts about a mesh's surface that let the renderer skip work without changing a pixel.

#include <cstdint>
#include <glm/glm.hpp>
#include <span>

namespace toonkit {

// True when every edge has a twin running the other way between the same two positions
// (vertices that share a position count as one, as across a UV seam): a closed,
// consistently wound surface. Along any light ray such a surface is entered through a
// face towards the light before any face away from it, so the shadow pass may cull the
// faces away from the light. O(n), no allocation: the directed edges and their reverses
// are compared as multisets through a 64-bit hash sum, so a false "closed" needs a hash
// collision (about 2^-64 for a mesh that is not).
bool isClosedSurface(std::span<const glm::vec3> positions, std::span<const uint32_t> indices);

}  // namespace toonkit
