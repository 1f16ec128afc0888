#pragma once
// Writes simple glTF 2.0 scenes: the bundled assets, benchmark scenes and test inputs are
// generated with it, so none of them is an opaque binary in the repository.

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "toonkit/material/material.h"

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
// A square in XY facing +Z, side 2·half, TEXCOORD_0 from uv0 (bottom left) to uv1 (top right)
// in glTF's convention (v downward: the top edge has the smaller v when uv0.y > uv1.y).
MeshData makeQuad(float half, glm::vec2 uv0, glm::vec2 uv1);
MeshData makeIcosahedron(float radius);  // flat-shaded, 60 vertices
MeshData makeTorus(float major, float minor, int segments, int sides);
// `indices`' triangles in a random order (std::mt19937 from `seed`), each with its corners in
// their order: a mesh scattered as Blender's glTF exporter writes even its own UV sphere.
std::vector<uint32_t> shuffledTriangles(std::span<const uint32_t> indices, uint32_t seed);

// A material's baseColorTexture: its image (an external file, a data URI or a bufferView),
// sampler and KHR_texture_transform.
struct GltfTexture {
    enum class Storage { External, DataUri, BufferView };
    Storage storage = Storage::External;
    std::string uri;    // External: written as is (relative to the glTF file)
    std::string bytes;  // DataUri, BufferView: the encoded image file
    std::string mimeType = "image/png";
    int texCoord = 0;
    bool withSampler = true;  // false: no sampler (repeat, the spec's default)
    TextureWrap wrapS = TextureWrap::Repeat, wrapT = TextureWrap::Repeat;
    struct Transform {
        glm::vec2 offset{0}, scale{1};
        float rotation = 0;
        std::optional<int> texCoord;
    };
    std::optional<Transform> transform;  // KHR_texture_transform
};

struct GltfNode {
    std::string name;
    int mesh = -1;  // index into GltfDoc::meshes
    std::string material;
    glm::vec4 baseColor{1};
    glm::vec3 translation{0};
    glm::quat rotation{1, 0, 0, 0};
    glm::vec3 scale{1};
    std::optional<GltfTexture> baseColorTexture;  // per material (the first node's counts)
    std::string alphaMode;                        // "" writes none (OPAQUE)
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

// A .glb file's bytes: the JSON chunk (`jsonText`, padded with spaces) and the BIN chunk
// (`bin`, padded with zeros), as writeGltf() writes them.
std::string glbBytes(std::string jsonText, std::vector<unsigned char> bin);

}  // namespace toonkit
