#pragma once
// A scene as toonkit renders it: triangle meshes placed in the world, one perspective
// camera, one directional light, and named material slots that HBToon materials bind to.

#include <glm/glm.hpp>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/bounds.h"
#include "toonkit/scene/topology.h"
#include "toonkit/util/error.h"

namespace toonkit {

// One glTF primitive under one node.
struct MeshInstance {
    std::string name;  // node name / mesh name, for messages
    int materialSlot;  // index into Scene::materialSlots
    std::vector<glm::vec3> objectPositions;
    std::vector<glm::vec3> objectNormals;  // unit length
    std::vector<uint32_t> indices;         // three per triangle
    // TEXCOORD_0, TEXCOORD_1, … as floats in glTF's convention (origin top-left, V
    // downward), one per vertex each; empty sets where the file has none.
    std::vector<std::vector<glm::vec2>> texcoords;
    glm::mat4 worldFromObject{1};
    // A closed, consistently wound surface (isClosedSurface): the shadow pass culls its
    // faces away from the light. False is always safe.
    bool closed = false;
    // When not closed: shadowIndices() of the mesh, its indices with the seams' two sides
    // welded, when that closes it; the shadow pass then draws these and culls as if closed.
    // Empty is always safe.
    std::vector<uint32_t> shadowIndices;
    // buildTriangleClusters() of the mesh (empty: the rasterizer culls triangle by triangle).
    std::vector<TriangleCluster> clusters;
    // runVertexStretches() of `indices`, and of `shadowIndices` when there are any (empty: a
    // draw projects every vertex).
    std::vector<RunVertices> runVertices, shadowRunVertices;
    // supportingPlane() of the mesh, when it is flat: the shadow pass leaves out a flat mesh
    // that every other mesh lies on the light's side of (drawShadowMap()). boundsOfRuns() of
    // `clusters`, a box of every vertex a triangle reads (empty: unknown). Both from
    // deriveTopology().
    std::optional<glm::dvec4> objectPlane;
    Bounds objectBounds;
    // Every vertex's box, those no triangle reads included, from deriveTopology() (empty:
    // unknown): a frame's world bounds come from it under a transform that only scales (by
    // positive factors) and moves (parallelWorldBounds()).
    Bounds objectVertexBounds;
    // deriveTopology() found the triangles' order scattered (runsAreScattered()) and put the
    // triangles and vertices in a local order (localOrder()).
    bool reordered = false;
    size_t triangleCount() const { return indices.size() / 3; }
    // Closed, or closed once its seams are welded (shadowIndices): the shadow pass culls its
    // faces away from the light, and its back faces are never seen.
    bool closedForShadows() const { return closed || !shadowIndices.empty(); }
};

// What drawing derives from a mesh's positions and indices, once, at load: `closed`,
// `shadowIndices`, `clusters`, `runVertices` and `shadowRunVertices`; with a `pool`, across its
// threads. First, a mesh whose triangle order is scattered is put in a local order: the same
// triangles, each with its corners in their order, and the same vertices, numbered anew (those
// no triangle reads are dropped). Only which of two triangles of the mesh at exactly the same
// depth wins a pixel can then change.
void deriveTopology(MeshInstance& mesh, ThreadPool* pool = nullptr);

struct MaterialSlot {
    std::string name;  // the glTF material's name ("" for primitives without one)
    glm::vec4 baseColor{1};
    // pbrMetallicRoughness.baseColorTexture with its sampler's wrap modes, texCoord and
    // KHR_texture_transform; used unless the bound HBToon material names its own _MainTex.
    std::optional<TextureRef> baseColorTexture;
    std::string alphaMode = "OPAQUE";  // the glTF material's; MASK/BLEND get a warning
};

// An image of the glTF file (images[i]), for renderers and exporters to read or copy.
struct SceneImage {
    std::string name;      // the image's name or "image N", for messages
    std::string path;      // an external file (resolved against the glTF's folder), or ""
    std::string mimeType;  // of embedded data ("image/png", "image/jpeg")
    std::string bytes;     // the encoded file when embedded (data URI or bufferView)
};

struct Camera {
    glm::mat4 worldFromCamera{1};  // camera looks along its -Z, +Y up (glTF)
    float yfov = glm::radians(45.0f);
    float znear = 0.1f;
    float zfar = 0;  // 0: infinite in the file, chosen from the scene bounds when rendering
    bool fromFile = false;
    // glTF orthographic cameras: half the view's width and height in world units (toonkit
    // keeps ymag and fits the width to the image's aspect, as yfov is kept for perspective).
    bool orthographic = false;
    float xmag = 1, ymag = 1;
    std::string rule;  // which camera was used and why, for a person to read
    glm::vec3 position() const { return glm::vec3(worldFromCamera[3]); }
};

struct DirectionalLight {
    glm::vec3 towardsLight{0, 1, 0};  // unit, world space
    glm::vec3 color{1};
    float intensity = 1;  // Unity's unitless intensity
    std::string rule;     // how colour and intensity were chosen, for a person to read
    glm::vec3 radiance() const { return color * intensity; }
};

struct Scene {
    std::string path;
    std::string generator;
    std::vector<MeshInstance> meshes;
    std::vector<MaterialSlot> materialSlots;
    std::vector<SceneImage> images;
    Camera camera;
    DirectionalLight light;
    // A scene far from the origin is rebased (in double, before anything becomes float):
    // the file's world position of a point is its position here plus worldOrigin.
    glm::dvec3 worldOrigin{0};
    // How the meshes were posed (animation sampled, skins, morph targets), for exporters to
    // say in a comment that the posed mesh is baked; empty when nothing was.
    std::string pose;
    Bounds worldBounds() const;
    size_t triangleCount() const;
};

struct SceneLoadOptions {
    // Overrides the light's intensity whatever the file says (--light-intensity).
    std::optional<float> lightIntensity;
    // --camera NAME|INDEX: a camera's name, the name of a node holding it, or its index in
    // `cameras`. Empty: the lowest-index camera a node uses.
    std::string camera;
    // --animation NAME|INDEX and --time SECONDS (none: the pose the nodes store).
    std::string animation;
    std::optional<double> time;
    // When given, what a mesh's topology costs at load (isClosedSurface(), the clusters) is
    // spread over its threads.
    ThreadPool* pool = nullptr;
};

// glTF 2.0 (.gltf with embedded or external buffers, .glb) through tinygltf.
Scene loadGltfScene(const std::string& path, const SceneLoadOptions& options, Diagnostics& diag);
// The same from bytes already read; `path` names the file in messages, `baseDir` is where
// external buffers are looked up.
Scene loadGltfSceneFromMemory(const std::string& bytes, const std::string& path,
                              const std::string& baseDir, bool binary,
                              const SceneLoadOptions& options, Diagnostics& diag);

// Unity's default directional light: rotation (50°, -30°, 0) in Unity's left-handed frame,
// brought to glTF's right-handed one by negating z; colour (1, 0.957, 0.839), intensity 1.
DirectionalLight unityDefaultLight();
// With no camera in the file: looks at the bounds' centre from the +Z, +Y, +X side.
Camera defaultCameraFraming(const Bounds& bounds, float aspect);

// Resolves --material bindings: NAME=FILE binds one glTF material by name, a FILE alone
// binds every material not named otherwise. Unbound slots get HBToon's defaults with
// _Color = baseColorFactor. Throws on names not in the scene.
struct MaterialBinding {
    std::string slotName;  // empty: every slot
    std::string file;
};
std::vector<MaterialBinding> parseMaterialBindings(const std::vector<std::string>& args);
std::vector<Material> bindMaterials(const Scene& scene,
                                    const std::vector<MaterialBinding>& bindings,
                                    Diagnostics& diag);

}  // namespace toonkit
