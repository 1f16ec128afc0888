#pragma once
// The inverted-hull outline: where each hull vertex lands in clip space, for the seed's
// object-space hull and toonkit's world- and screen-space variants, and the "smooth"
// outline normals that close hulls of hard-edged meshes.

#include <glm/glm.hpp>
#include <span>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

class ThreadPool;

struct OutlineTransform {
    glm::mat4 worldFromObject;
    glm::mat3 worldNormalFromObject;  // inverse transpose of worldFromObject's 3×3
    glm::mat4 clipFromWorld;          // OpenGL clip space: z from -w (near) to +w (far)
    float aspect;                     // image width / height
};

// outlineClipPosition() for a run of vertices, the same bits (object-space hulls, the
// seed's and the default, in loops the compiler vectorizes).
void outlineClipPositions(const Material& m, const OutlineTransform& xf,
                          std::span<const glm::vec3> objectPositions,
                          std::span<const glm::vec3> objectNormals, std::span<glm::vec4> clipOut);

// The clip position of a hull vertex, depth offset included (z_clip += _DepthOffset).
// `objectNormal` is the vertex's outline normal (its own, or the smoothed one).
glm::vec4 outlineClipPosition(const Material& m, const OutlineTransform& xf,
                              const glm::vec3& objectPosition, const glm::vec3& objectNormal);

// For every vertex, the normalised sum of the normals of all vertices at the same position
// (each coordinate within 1e-6). Zero-length sums fall back to the vertex's own normal. With
// a `pool`, spread over its threads (the same results).
std::vector<glm::vec3> smoothOutlineNormals(std::span<const glm::vec3> positions,
                                            std::span<const glm::vec3> normals,
                                            ThreadPool* pool = nullptr);

// smoothOutlineNormals() kept from one frame to the next (a Renderer's): computed again only
// when a mesh's positions or normals are not byte for byte those of the last frame. Keeps a
// copy of them to compare, per mesh; a frame's meshes that do not ask are dropped at its end.
class SmoothNormalsCache {
  public:
    std::span<const glm::vec3> get(size_t mesh, std::span<const glm::vec3> positions,
                                   std::span<const glm::vec3> normals, ThreadPool* pool);
    void endFrame();
    size_t computed() const { return computed_; }  // calls that had to compute

  private:
    struct Entry {
        std::vector<glm::vec3> positions, normals, smooth;
        bool used = false;
    };
    std::vector<Entry> entries_;  // per mesh index
    size_t computed_ = 0;
};

// World-space hull vertices exactly where toonkit's outline pass puts them (inflation in the
// material's outline space, then the clip-z depth offset as a move along the camera ray).
std::vector<glm::vec3> outlineHullWorldPositions(const MeshInstance& mesh, const Material& m,
                                                 const glm::mat4& clipFromWorld, float aspect);

}  // namespace toonkit
