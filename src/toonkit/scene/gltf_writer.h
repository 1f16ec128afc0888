#pragma once
// Writes simple glTF 2.0 scenes: the bundled assets, benchmark scenes and test inputs are
// generated with it, so none of them is an opaque binary in the repository.

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <optional>
#include <string>
#include <vector>

namespace toonkit {

struct MeshData {
    std::vector<glm::vec3> positions, normals;
    std::vector<uint32_t> indices;
    std::vector<std::vector<glm::vec2>> texcoords;  // TEXCOORD_0, _1, … (glTF convention)
};

// Primitives, outward normals, counter-clockwise front faces.
MeshData makeUvSphere(float radius, int segments, int rings);
// The same sphere as exporters write it: the seam column is split (computed from u = 1, so its
// positions are not the same bits as u = 0), every pole triangle has its own pole vertex, and
// TEXCOORD_0 is filled. Not a closed surface by positions; same triangle count as makeUvSphere.
MeshData makeUvSphereSeamed(float radius, int segments, int rings);
MeshData makeBox(glm::vec3 halfExtent);  // hard edges: 24 vertices, split normals
MeshData makePlane(float halfSize);      // in XZ, facing +Y
MeshData makeIcosahedron(float radius);  // flat-shaded, 60 vertices
MeshData makeTorus(float major, float minor, int segments, int sides);

struct GltfNode {
    std::string name;
    int mesh = -1;  // index into GltfDoc::meshes
    std::string material;
    glm::vec4 baseColor{1};
    glm::vec3 translation{0};
    glm::quat rotation{1, 0, 0, 0};
    glm::vec3 scale{1};
};

struct GltfDoc {
    std::string generator = "toonkit gltf_writer";
    std::vector<MeshData> meshes;
    std::vector<GltfNode> nodes;
    struct CameraNode {
        glm::vec3 position;
        glm::vec3 target;
        float yfov = 0.7f, znear = 0.1f;
        std::optional<float> zfar;
    };
    std::optional<CameraNode> camera;
    struct LightNode {
        glm::vec3 towardsLight;  // the node's +Z
        glm::vec3 color{1};
        float intensity = 1;
    };
    std::optional<LightNode> light;
    bool withNormals = true;
    bool indexed = true;
};

enum class GltfContainer { Embedded, ExternalBin, Glb };
// For ExternalBin the buffer goes beside `path` as <stem>.bin.
void writeGltf(const std::string& path, const GltfDoc& doc, GltfContainer container);

}  // namespace toonkit
