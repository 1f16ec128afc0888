#pragma once
// What turns a glTF file's stored meshes into the posed ones a frame shows: node
// transforms in double precision, animation sampling (which rewrites node TRS and morph
// weights), morph targets and linear blend skinning. Each is a pure step over the
// tinygltf model, used by the loader.

// gltf_loader.cpp includes tiny_gltf.h first, with its implementation; a second inclusion
// there would repeat the implementation part, which its include guard does not cover.
#ifndef TINY_GLTF_H_
#include <tiny_gltf.h>
#endif

#include <glm/glm.hpp>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/scene/accessor.h"
#include "toonkit/util/error.h"

namespace toonkit {

// A node's local matrix (matrix, else T × R × S) in double precision.
glm::dmat4 nodeLocalMatrix(const tinygltf::Node& node);

// World matrices of every node, through its parents (a node no scene reaches gets its own
// chain all the same: joints may sit outside the scene's tree). Refuses cycles.
std::vector<glm::dmat4> nodeWorldMatrices(const tinygltf::Model& model, const std::string& path);

// Morph targets: position += Σ w_i · target_i.POSITION, normal += Σ w_i · target_i.NORMAL
// (when the primitive has normals). `weights` are the node's, else the mesh's, else 0.
// Returns how many targets had a non-zero weight.
size_t applyMorphTargets(const AccessorReader& reader, const tinygltf::Primitive& prim,
                         const std::vector<double>& weights, const std::string& label,
                         std::vector<glm::dvec3>& positions, std::vector<glm::dvec3>* normals);

// Linear blend skinning into world space: joint matrix j = world(joint j) ×
// inverseBindMatrix j, every JOINTS_n / WEIGHTS_n set, the skinned node's own transform not
// applied (the glTF spec). Normals by the inverse transpose of the blended matrix.
void applySkin(const AccessorReader& reader, const tinygltf::Model& model,
               const tinygltf::Primitive& prim, int skinIndex,
               const std::vector<glm::dmat4>& nodeWorld, const std::string& path,
               const std::string& label, std::vector<glm::dvec3>& positions,
               std::vector<glm::dvec3>* normals);

// --animation NAME|INDEX and --time SECONDS.
struct AnimationChoice {
    std::string animation;       // empty: the first
    std::optional<double> time;  // none: the pose the nodes store (no sampling)
};
// Samples the chosen animation at `time` into the model's node translation, rotation, scale
// and weights (STEP, LINEAR with slerp for rotations, CUBICSPLINE). Returns a line for a
// person saying what was sampled (empty when nothing was).
std::string applyAnimation(tinygltf::Model& model, const AnimationChoice& choice,
                           const std::string& path, Diagnostics& diag);

}  // namespace toonkit
