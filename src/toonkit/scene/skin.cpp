#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "toonkit/scene/deform.h"

namespace toonkit {

glm::dmat4 nodeLocalMatrix(const tinygltf::Node& node) {
    if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());
    glm::dvec3 t(0), s(1);
    glm::dquat r(1, 0, 0, 0);
    if (node.translation.size() == 3) t = glm::make_vec3(node.translation.data());
    if (node.scale.size() == 3) s = glm::make_vec3(node.scale.data());
    if (node.rotation.size() == 4)
        r = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    return glm::translate(glm::dmat4(1), t) * glm::mat4_cast(glm::normalize(r)) *
           glm::scale(glm::dmat4(1), s);
}

std::vector<glm::dmat4> nodeWorldMatrices(const tinygltf::Model& model, const std::string& path) {
    const size_t n = model.nodes.size();
    std::vector<int> parent(n, -1);
    for (size_t i = 0; i < n; ++i)
        for (int c : model.nodes[i].children)
            if (c >= 0 && static_cast<size_t>(c) < n && parent[c] < 0)
                parent[c] = static_cast<int>(i);
    std::vector<glm::dmat4> world(n);
    std::vector<char> state(n, 0);  // 0 not done, 1 done
    std::vector<int> chain;
    for (size_t i = 0; i < n; ++i) {
        if (state[i]) continue;
        chain.clear();
        int at = static_cast<int>(i);
        while (at >= 0 && !state[at]) {
            chain.push_back(at);
            if (chain.size() > n)
                fail(path,
                     "the node hierarchy has a cycle (through node " + std::to_string(i) + ")");
            at = parent[at];
        }
        glm::dmat4 m = at >= 0 ? world[at] : glm::dmat4(1);
        for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
            m = m * nodeLocalMatrix(model.nodes[*it]);
            world[*it] = m;
            state[*it] = 1;
        }
    }
    return world;
}

void applySkin(const AccessorReader& reader, const tinygltf::Model& model,
               const tinygltf::Primitive& prim, int skinIndex,
               const std::vector<glm::dmat4>& nodeWorld, const std::string& path,
               const std::string& label, std::vector<glm::dvec3>& positions,
               std::vector<glm::dvec3>* normals) {
    using namespace gltf_ct;
    if (skinIndex < 0 || skinIndex >= static_cast<int>(model.skins.size()))
        fail(path, label + ": the node refers to skin " + std::to_string(skinIndex) +
                       ", which does not exist");
    const auto& skin = model.skins[skinIndex];
    const std::string skinLabel =
        "skin " + std::to_string(skinIndex) + (skin.name.empty() ? "" : " '" + skin.name + "'");
    const size_t jointCount = skin.joints.size();
    if (jointCount == 0) fail(path, skinLabel + " has no joints");
    std::vector<glm::dmat4> inverseBind(jointCount, glm::dmat4(1));
    if (skin.inverseBindMatrices >= 0) {
        std::vector<float> m = reader.readFloats(skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4,
                                                 {kFloat}, skinLabel + " inverseBindMatrices");
        if (m.size() / 16 < jointCount)
            fail(path, skinLabel + " has " + std::to_string(m.size() / 16) +
                           " inverseBindMatrices for " + std::to_string(jointCount) + " joints");
        for (size_t j = 0; j < jointCount; ++j)
            for (int c = 0; c < 4; ++c)
                for (int r = 0; r < 4; ++r) inverseBind[j][c][r] = m[j * 16 + c * 4 + r];
    }
    std::vector<glm::dmat4> jointMatrix(jointCount);
    for (size_t j = 0; j < jointCount; ++j) {
        const int node = skin.joints[j];
        if (node < 0 || node >= static_cast<int>(nodeWorld.size()))
            fail(path, skinLabel + " joint " + std::to_string(j) + " is node " +
                           std::to_string(node) + ", which does not exist");
        jointMatrix[j] = nodeWorld[node] * inverseBind[j];
    }

    const size_t vertexCount = positions.size();
    std::vector<glm::dmat4> blended(vertexCount, glm::dmat4(0));
    std::vector<double> weightSum(vertexCount, 0);
    int sets = 0;
    for (int set = 0;; ++set) {
        auto jIt = prim.attributes.find("JOINTS_" + std::to_string(set));
        auto wIt = prim.attributes.find("WEIGHTS_" + std::to_string(set));
        if (jIt == prim.attributes.end() && wIt == prim.attributes.end()) break;
        if (jIt == prim.attributes.end() || wIt == prim.attributes.end())
            fail(path, label + " has " + (jIt == prim.attributes.end() ? "WEIGHTS_" : "JOINTS_") +
                           std::to_string(set) + " without its " +
                           (jIt == prim.attributes.end() ? "JOINTS_" : "WEIGHTS_") +
                           std::to_string(set));
        const std::string js = label + " JOINTS_" + std::to_string(set),
                          ws = label + " WEIGHTS_" + std::to_string(set);
        std::vector<uint32_t> joints =
            reader.readUints(jIt->second, TINYGLTF_TYPE_VEC4, {kUByte, kUShort}, js);
        std::vector<float> weights =
            reader.readFloats(wIt->second, TINYGLTF_TYPE_VEC4, {kFloat, kUByte, kUShort}, ws);
        if (joints.size() != vertexCount * 4 || weights.size() != vertexCount * 4)
            fail(path, label + ": JOINTS_" + std::to_string(set) + "/WEIGHTS_" +
                           std::to_string(set) + " do not have one element per vertex (" +
                           std::to_string(vertexCount) + ")");
        for (size_t v = 0; v < vertexCount; ++v)
            for (int k = 0; k < 4; ++k) {
                const double w = weights[v * 4 + k];
                if (w == 0) continue;
                const uint32_t j = joints[v * 4 + k];
                if (j >= jointCount)
                    fail(path, js + " vertex " + std::to_string(v) + " names joint " +
                                   std::to_string(j) + ", but " + skinLabel + " has " +
                                   std::to_string(jointCount));
                blended[v] += w * jointMatrix[j];
                weightSum[v] += w;
            }
        ++sets;
    }
    if (sets == 0)
        fail(path, label + " is on a node with " + skinLabel + " but has no JOINTS_0/WEIGHTS_0");
    for (size_t v = 0; v < vertexCount; ++v) {
        // Unnormalised weights (the validator only warns) are normalised, as engines do; a
        // vertex with no weight at all stays where the bind pose puts it.
        glm::dmat4 m = weightSum[v] > 0 ? blended[v] / weightSum[v] : glm::dmat4(1);
        positions[v] = glm::dvec3(m * glm::dvec4(positions[v], 1));
        if (normals) (*normals)[v] = glm::inverseTranspose(glm::dmat3(m)) * (*normals)[v];
    }
}

}  // namespace toonkit
