// The one translation unit that compiles tinygltf.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>

#include "toonkit/material/io.h"
#include "toonkit/scene/scene.h"
#include "toonkit/scene/topology.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"

namespace toonkit {

namespace {

// Textures are not part of the HBToon model; images are not decoded.
bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
               void*) {
    return true;
}

std::string oneLine(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    for (auto& c : s)
        if (c == '\n') c = ';';
    return s;
}

class Loader {
public:
    Loader(const tinygltf::Model& model, const std::string& path, Diagnostics& diag)
        : model_(model), path_(path), diag_(diag) {}

    glm::mat4 localMatrix(const tinygltf::Node& node) {
        if (node.matrix.size() == 16) {
            glm::dmat4 m = glm::make_mat4(node.matrix.data());
            return glm::mat4(m);
        }
        glm::dvec3 t(0), s(1);
        glm::dquat r(1, 0, 0, 0);
        if (node.translation.size() == 3) t = glm::make_vec3(node.translation.data());
        if (node.scale.size() == 3) s = glm::make_vec3(node.scale.data());
        if (node.rotation.size() == 4)
            r = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
        glm::dmat4 m = glm::translate(glm::dmat4(1), t) * glm::mat4_cast(glm::normalize(r)) *
                       glm::scale(glm::dmat4(1), s);
        return glm::mat4(m);
    }

    // Checks an accessor against its buffer and returns a pointer to element 0 and the stride.
    const unsigned char* accessorData(int index, int expectType, std::initializer_list<int> componentTypes,
                                      const std::string& what, size_t& stride, size_t& count, int& componentType) {
        if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
            fail(path_, what + " refers to accessor " + std::to_string(index) + ", which does not exist");
        const auto& acc = model_.accessors[index];
        std::string name = what + " (accessor " + std::to_string(index) + ")";
        if (acc.sparse.isSparse) fail(path_, name + ": sparse accessors are not supported");
        if (acc.type != expectType) fail(path_, name + " has the wrong type");
        bool okType = false;
        for (int ct : componentTypes) okType |= acc.componentType == ct;
        if (!okType) fail(path_, name + " has an unsupported component type " + std::to_string(acc.componentType));
        if (acc.normalized) fail(path_, name + ": normalized integer attributes are not supported");
        if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model_.bufferViews.size()))
            fail(path_, name + " has no valid bufferView");
        const auto& view = model_.bufferViews[acc.bufferView];
        if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size()))
            fail(path_, name + ": bufferView " + std::to_string(acc.bufferView) + " has no valid buffer");
        const auto& buffer = model_.buffers[view.buffer];
        size_t elemSize = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(acc.componentType)) *
                          tinygltf::GetNumComponentsInType(acc.type);
        stride = view.byteStride ? view.byteStride : elemSize;
        count = acc.count;
        componentType = acc.componentType;
        if (stride < elemSize) fail(path_, name + ": byteStride " + std::to_string(stride) + " is smaller than an element");
        if (view.byteOffset + view.byteLength > buffer.data.size())
            fail(path_, name + ": bufferView " + std::to_string(acc.bufferView) + " reaches past the end of buffer " +
                            std::to_string(view.buffer) + " (" + std::to_string(buffer.data.size()) + " bytes)");
        if (count == 0) return nullptr;
        size_t end = acc.byteOffset + stride * (count - 1) + elemSize;
        if (end > view.byteLength)
            fail(path_, name + " reaches past the end of its bufferView (" + std::to_string(end) + " > " +
                            std::to_string(view.byteLength) + " bytes)");
        return buffer.data.data() + view.byteOffset + acc.byteOffset;
    }

    std::vector<glm::vec3> readVec3(int index, const std::string& what) {
        size_t stride, count;
        int ct;
        const unsigned char* p = accessorData(index, TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT}, what,
                                              stride, count, ct);
        std::vector<glm::vec3> out(count);
        for (size_t i = 0; i < count; ++i) {
            std::memcpy(&out[i], p + i * stride, sizeof(glm::vec3));
            if (!std::isfinite(out[i].x) || !std::isfinite(out[i].y) || !std::isfinite(out[i].z))
                fail(path_, what + " (accessor " + std::to_string(index) + ") element " + std::to_string(i) +
                                " is not finite");
        }
        return out;
    }

    std::vector<uint32_t> readIndices(int index, const std::string& what) {
        size_t stride, count;
        int ct;
        const unsigned char* p = accessorData(
            index, TINYGLTF_TYPE_SCALAR,
            {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
             TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
            what, stride, count, ct);
        std::vector<uint32_t> out(count);
        for (size_t i = 0; i < count; ++i) {
            const unsigned char* e = p + i * stride;
            if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) out[i] = *e;
            else if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
                uint16_t v;
                std::memcpy(&v, e, 2);
                out[i] = v;
            } else {
                std::memcpy(&out[i], e, 4);
            }
        }
        return out;
    }

    void addPrimitive(Scene& scene, const tinygltf::Node& node, int meshIndex, int primIndex,
                      const glm::mat4& worldFromObject) {
        const auto& mesh = model_.meshes[meshIndex];
        const auto& prim = mesh.primitives[primIndex];
        std::string label = "mesh " + std::to_string(meshIndex) + (mesh.name.empty() ? "" : " '" + mesh.name + "'") +
                            " primitive " + std::to_string(primIndex);
        int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            mode != TINYGLTF_MODE_TRIANGLE_FAN) {
            diag_.warn(path_ + ": " + label + " draws points or lines; skipped");
            return;
        }
        auto posIt = prim.attributes.find("POSITION");
        if (posIt == prim.attributes.end()) fail(path_, label + " has no POSITION");
        // Every instance holds its own copy, so the cap counts instanced vertices.
        if (posIt->second >= 0 && posIt->second < static_cast<int>(model_.accessors.size())) {
            instancedVertices_ += model_.accessors[posIt->second].count;
            if (instancedVertices_ > kMaxSceneVertices)
                fail(path_, "the scene instances more than " + std::to_string(kMaxSceneVertices) +
                                " vertices, the cap on what one render may take");
        }
        MeshInstance inst;
        inst.name = node.name.empty() ? (mesh.name.empty() ? label : mesh.name) : node.name;
        inst.worldFromObject = worldFromObject;
        inst.objectPositions = readVec3(posIt->second, label + " POSITION");
        const size_t vertexCount = inst.objectPositions.size();

        std::vector<uint32_t> raw;
        if (prim.indices >= 0) {
            raw = readIndices(prim.indices, label + " indices");
            for (size_t i = 0; i < raw.size(); ++i)
                if (raw[i] >= vertexCount)
                    fail(path_, label + " index " + std::to_string(i) + " is " + std::to_string(raw[i]) +
                                    ", but there are only " + std::to_string(vertexCount) + " vertices");
        } else {
            raw.resize(vertexCount);
            for (uint32_t i = 0; i < vertexCount; ++i) raw[i] = i;
        }
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (raw.size() % 3) diag_.warn(path_ + ": " + label + " has a vertex count that is not a multiple of 3; the rest is ignored");
            raw.resize(raw.size() / 3 * 3);
            inst.indices = std::move(raw);
        } else {
            for (size_t i = 2; i < raw.size(); ++i) {
                if (mode == TINYGLTF_MODE_TRIANGLE_FAN) inst.indices.insert(inst.indices.end(), {raw[0], raw[i - 1], raw[i]});
                else if (i % 2 == 0) inst.indices.insert(inst.indices.end(), {raw[i - 2], raw[i - 1], raw[i]});
                else inst.indices.insert(inst.indices.end(), {raw[i - 1], raw[i - 2], raw[i]});
            }
        }

        auto nIt = prim.attributes.find("NORMAL");
        if (nIt != prim.attributes.end()) {
            inst.objectNormals = readVec3(nIt->second, label + " NORMAL");
            if (inst.objectNormals.size() != vertexCount)
                fail(path_, label + ": NORMAL has " + std::to_string(inst.objectNormals.size()) + " elements, POSITION " +
                                std::to_string(vertexCount));
        }
        repairNormals(inst, label);

        size_t degenerate = 0;
        for (size_t t = 0; t < inst.indices.size(); t += 3) {
            const auto& a = inst.objectPositions[inst.indices[t]];
            const auto& b = inst.objectPositions[inst.indices[t + 1]];
            const auto& c = inst.objectPositions[inst.indices[t + 2]];
            degenerate += glm::length(glm::cross(b - a, c - a)) == 0;
        }
        if (degenerate)
            diag_.note(path_ + ": " + label + " has " + std::to_string(degenerate) + " degenerate triangle(s); they draw nothing");

        std::string slotName;
        glm::vec4 baseColor(1);
        if (prim.material >= 0) {
            if (prim.material >= static_cast<int>(model_.materials.size()))
                fail(path_, label + " refers to material " + std::to_string(prim.material) + ", which does not exist");
            const auto& gm = model_.materials[prim.material];
            slotName = gm.name.empty() ? "material" + std::to_string(prim.material) : gm.name;
            const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
            if (f.size() == 4) baseColor = glm::vec4(f[0], f[1], f[2], f[3]);
        }
        inst.materialSlot = -1;
        for (size_t s = 0; s < scene.materialSlots.size(); ++s)
            if (scene.materialSlots[s].name == slotName) inst.materialSlot = static_cast<int>(s);
        if (inst.materialSlot < 0) {
            inst.materialSlot = static_cast<int>(scene.materialSlots.size());
            scene.materialSlots.push_back({slotName, baseColor});
        }
        inst.closed = isClosedSurface(inst.objectPositions, inst.indices);
        inst.clusters = buildTriangleClusters(inst.objectPositions, inst.indices);
        if (!inst.indices.empty()) scene.meshes.push_back(std::move(inst));
    }

    // Computes missing normals (area-weighted over shared vertices) and repairs zero or
    // non-finite ones the same way, saying so.
    void repairNormals(MeshInstance& inst, const std::string& label) {
        const size_t n = inst.objectPositions.size();
        std::vector<glm::vec3> computed(n, glm::vec3(0));
        for (size_t t = 0; t < inst.indices.size(); t += 3) {
            uint32_t i0 = inst.indices[t], i1 = inst.indices[t + 1], i2 = inst.indices[t + 2];
            glm::vec3 face = glm::cross(inst.objectPositions[i1] - inst.objectPositions[i0],
                                        inst.objectPositions[i2] - inst.objectPositions[i0]);
            computed[i0] += face;
            computed[i1] += face;
            computed[i2] += face;
        }
        for (auto& c : computed) {
            float len = glm::length(c);
            c = len > 0 ? c / len : glm::vec3(0, 0, 1);
        }
        if (inst.objectNormals.empty()) {
            inst.objectNormals = std::move(computed);
            diag_.note(path_ + ": " + label + " has no NORMAL; computed smooth vertex normals");
            return;
        }
        size_t repaired = 0;
        for (size_t i = 0; i < n; ++i) {
            float len = glm::length(inst.objectNormals[i]);
            if (!(len > 1e-12f)) {
                inst.objectNormals[i] = computed[i];
                ++repaired;
            } else {
                inst.objectNormals[i] /= len;
            }
        }
        if (repaired)
            diag_.warn(path_ + ": " + label + " has " + std::to_string(repaired) +
                       " zero-length normal(s); replaced by computed ones");
    }

    void visit(Scene& scene, int nodeIndex, const glm::mat4& parent, int depth) {
        if (nodeIndex < 0 || nodeIndex >= static_cast<int>(model_.nodes.size()))
            fail(path_, "node " + std::to_string(nodeIndex) + " does not exist");
        if (depth > 1000) fail(path_, "the node hierarchy is deeper than 1000 or has a cycle");
        if (++visits_ > kMaxNodeVisits)
            fail(path_, "the node hierarchy instances more than " + std::to_string(kMaxNodeVisits) +
                            " nodes (shared children nested too deep); refused");
        const auto& node = model_.nodes[nodeIndex];
        glm::mat4 world = parent * localMatrix(node);
        bool finite = true;
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) finite &= std::isfinite(world[c][r]);
        if (!finite) fail(path_, "node " + std::to_string(nodeIndex) + " has a transform that is not finite");
        if (node.mesh >= 0 && std::abs(glm::determinant(glm::mat3(world))) < 1e-30f) {
            diag_.warn(path_ + ": node " + std::to_string(nodeIndex) + (node.name.empty() ? "" : " '" + node.name + "'") +
                       " has a degenerate transform (a scale of 0); its mesh is skipped");
        } else if (node.mesh >= 0) {
            if (node.mesh >= static_cast<int>(model_.meshes.size()))
                fail(path_, "node " + std::to_string(nodeIndex) + " refers to mesh " + std::to_string(node.mesh) +
                                ", which does not exist");
            for (size_t p = 0; p < model_.meshes[node.mesh].primitives.size(); ++p)
                addPrimitive(scene, node, node.mesh, static_cast<int>(p), world);
        }
        if (node.camera >= 0 && node.camera < static_cast<int>(model_.cameras.size()) &&
            model_.cameras[node.camera].type == "perspective" && (cameraIndex_ < 0 || node.camera < cameraIndex_)) {
            cameraIndex_ = node.camera;
            cameraWorld_ = world;
        }
        auto ext = node.extensions.find("KHR_lights_punctual");
        if (ext != node.extensions.end() && ext->second.Has("light")) {
            int li = ext->second.Get("light").GetNumberAsInt();
            if (li >= 0 && li < static_cast<int>(model_.lights.size()) && model_.lights[li].type == "directional" &&
                (lightIndex_ < 0 || li < lightIndex_)) {
                lightIndex_ = li;
                lightWorld_ = world;
            }
        }
        for (int child : node.children) visit(scene, child, world, depth + 1);
    }

    static constexpr size_t kMaxNodeVisits = 1000000;
    static constexpr size_t kMaxSceneVertices = 60000000;
    size_t instancedVertices_ = 0;
    size_t visits_ = 0;
    int cameraIndex_ = -1, lightIndex_ = -1;
    glm::mat4 cameraWorld_{1}, lightWorld_{1};

private:
    const tinygltf::Model& model_;
    std::string path_;
    Diagnostics& diag_;
};

glm::mat4 withoutScale(const glm::mat4& m) {
    glm::mat4 r(1);
    for (int c = 0; c < 3; ++c) r[c] = glm::vec4(glm::normalize(glm::vec3(m[c])), 0);
    r[3] = m[3];
    return r;
}

}  // namespace

Scene loadGltfScene(const std::string& path, const SceneLoadOptions& options, Diagnostics& diag) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
    if (std::filesystem::is_directory(path, ec)) fail(path, "is a folder, not a glTF file");
    std::string ext = fileExtensionLower(path);
    if (ext != ".gltf" && ext != ".glb") fail(path, "not a glTF file (expected .gltf or .glb)");
    std::string bytes = readTextFile(path);
    std::string baseDir = std::filesystem::path(path).parent_path().string();
    return loadGltfSceneFromMemory(bytes, path, baseDir, ext == ".glb", options, diag);
}

Scene loadGltfSceneFromMemory(const std::string& bytes, const std::string& path, const std::string& baseDir, bool binary,
                              const SceneLoadOptions& options, Diagnostics& diag) {
    if (bytes.empty()) fail(path, "empty file, not a glTF scene");
    tinygltf::TinyGLTF gltf;
    gltf.SetImageLoader(skipImage, nullptr);
    tinygltf::Model model;
    std::string err, warn;
    bool ok = false;
    try {
        const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
        ok = binary ? gltf.LoadBinaryFromMemory(&model, &err, &warn, data, static_cast<unsigned int>(bytes.size()), baseDir)
                    : gltf.LoadASCIIFromString(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                               baseDir);
    } catch (const std::exception& e) {
        fail(path, std::string("not a valid glTF file: ") + e.what());
    }
    if (!warn.empty()) diag.warn(path + ": " + oneLine(warn));
    if (!ok) fail(path, "cannot load glTF: " + oneLine(err.empty() ? "unknown error" : err));

    Scene scene;
    scene.path = path;
    scene.generator = model.asset.generator;
    Loader loader(model, path, diag);
    std::vector<int> roots;
    int sceneIndex = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (sceneIndex < static_cast<int>(model.scenes.size())) {
        roots = model.scenes[sceneIndex].nodes;
    } else {
        std::vector<bool> isChild(model.nodes.size());
        for (const auto& n : model.nodes)
            for (int c : n.children)
                if (c >= 0 && c < static_cast<int>(isChild.size())) isChild[c] = true;
        for (size_t i = 0; i < model.nodes.size(); ++i)
            if (!isChild[i]) roots.push_back(static_cast<int>(i));
    }
    for (int r : roots) loader.visit(scene, r, glm::mat4(1), 0);
    if (scene.meshes.empty()) fail(path, "the scene has no triangle meshes to draw");

    if (loader.cameraIndex_ >= 0) {
        const auto& p = model.cameras[loader.cameraIndex_].perspective;
        scene.camera.fromFile = true;
        for (int c = 0; c < 3; ++c)
            if (!(glm::length(glm::vec3(loader.cameraWorld_[c])) > 1e-12f))
                fail(path, "the camera's node has a degenerate transform (a scale of 0)");
        scene.camera.worldFromCamera = withoutScale(loader.cameraWorld_);
        scene.camera.yfov = static_cast<float>(p.yfov);
        scene.camera.znear = static_cast<float>(p.znear);
        scene.camera.zfar = static_cast<float>(p.zfar);
        if (!(scene.camera.yfov > 0 && scene.camera.yfov < glm::pi<float>()))
            fail(path, "camera " + std::to_string(loader.cameraIndex_) + " has yfov " + std::to_string(p.yfov) +
                           "; it must be between 0 and pi");
        if (!(scene.camera.znear > 0)) fail(path, "camera " + std::to_string(loader.cameraIndex_) + " has znear <= 0");
        if (scene.camera.zfar != 0 && !(scene.camera.zfar > scene.camera.znear))
            fail(path, "camera " + std::to_string(loader.cameraIndex_) + " has zfar <= znear");
    }

    if (loader.lightIndex_ >= 0) {
        const auto& l = model.lights[loader.lightIndex_];
        DirectionalLight& light = scene.light;
        glm::vec3 z = glm::vec3(loader.lightWorld_[2]);
        if (!(glm::length(z) > 0)) fail(path, "light " + std::to_string(loader.lightIndex_) + " has a degenerate transform");
        light.towardsLight = glm::normalize(z);
        light.color = l.color.size() == 3 ? glm::vec3(l.color[0], l.color[1], l.color[2]) : glm::vec3(1);
        if (!std::isfinite(l.intensity) || l.intensity < 0)
            fail(path, "light " + std::to_string(loader.lightIndex_) + " has an invalid intensity");
        std::string name = "light " + std::to_string(loader.lightIndex_) + (l.name.empty() ? "" : " '" + l.name + "'");
        if (scene.generator.find("Khronos glTF Blender I/O") != std::string::npos) {
            light.intensity = static_cast<float>(l.intensity / 683.0);
            light.rule = name + ": written by Blender's glTF exporter, so intensity " + std::to_string(l.intensity) +
                         " lux / 683 = " + std::to_string(light.intensity);
        } else {
            light.intensity = static_cast<float>(l.intensity);
            light.rule = name + ": intensity " + std::to_string(light.intensity) + " read as Unity's unitless intensity";
        }
    } else {
        scene.light = unityDefaultLight();
    }
    if (options.lightIntensity) {
        scene.light.intensity = *options.lightIntensity;
        scene.light.rule += "; overridden by --light-intensity " + std::to_string(*options.lightIntensity);
    }
    return scene;
}

}  // namespace toonkit
