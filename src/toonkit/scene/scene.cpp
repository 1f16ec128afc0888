#include "toonkit/scene/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>

#include "toonkit/material/io.h"
#include "toonkit/util/text.h"
#include "toonkit/util/threadpool.h"

namespace toonkit {

Bounds Scene::worldBounds() const {
    Bounds b;
    for (const auto& m : meshes)
        for (const auto& p : m.objectPositions)
            b.extend(glm::vec3(m.worldFromObject * glm::vec4(p, 1)));
    return b;
}

namespace {

// Each vertex's value at its new number; vertices no triangle reads are dropped.
template <typename T>
void renumber(std::vector<T>& values, const LocalOrder& order, ThreadPool* pool) {
    if (values.size() != order.newVertexOf.size()) return;
    std::vector<T> out(order.vertexCount);
    forBlocks(values.size(), size_t{1} << 16, pool, [&](size_t first, size_t count) {
        for (size_t v = first; v < first + count; ++v)
            if (order.newVertexOf[v] != LocalOrder::kUnused) out[order.newVertexOf[v]] = values[v];
    });
    values = std::move(out);
}

// The mesh in localOrder(): every per-vertex array renumbered.
bool reorderLocally(MeshInstance& m, ThreadPool* pool) {
    LocalOrder order = localOrder(m.objectPositions, m.indices, pool);
    if (order.indices.size() != m.indices.size()) return false;
    m.indices = std::move(order.indices);
    renumber(m.objectPositions, order, pool);
    renumber(m.objectNormals, order, pool);
    for (auto& set : m.texcoords) renumber(set, order, pool);
    return true;
}

// The box of `positions`, in blocks across the pool: min and max are exact, so the same box
// whatever the blocks.
Bounds vertexBounds(const std::vector<glm::vec3>& positions, ThreadPool* pool) {
    constexpr size_t kBlock = size_t{1} << 16;
    std::vector<Bounds> partial((positions.size() + kBlock - 1) / kBlock);
    forBlocks(positions.size(), kBlock, pool, [&](size_t first, size_t count) {
        Bounds& b = partial[first / kBlock];
        for (size_t i = first; i < first + count; ++i) b.extend(positions[i]);
    });
    Bounds all;
    for (const Bounds& b : partial) all.extend(b);
    return all;
}

}  // namespace

void deriveTopology(MeshInstance& m, ThreadPool* pool) {
    m.reordered = runsAreScattered(m.objectPositions, m.indices, pool) && reorderLocally(m, pool);
    m.closed = isClosedSurface(m.objectPositions, m.indices, pool);
    m.shadowIndices =
        m.closed ? std::vector<uint32_t>{} : shadowIndices(m.objectPositions, m.indices, pool);
    m.clusters = buildTriangleClusters(m.objectPositions, m.indices, pool);
    m.runVertices = runVertexStretches(m.indices, pool);
    m.shadowRunVertices = m.shadowIndices.empty() ? std::vector<RunVertices>{}
                                                  : runVertexStretches(m.shadowIndices, pool);
    m.objectBounds = boundsOfRuns(m.clusters);
    m.objectVertexBounds = vertexBounds(m.objectPositions, pool);
    m.objectPlane = supportingPlane(m.objectPositions, m.indices, m.objectBounds);
}

size_t Scene::triangleCount() const {
    size_t n = 0;
    for (const auto& m : meshes) n += m.triangleCount();
    return n;
}

DirectionalLight unityDefaultLight() {
    // Unity applies Euler angles Z, then X, then Y; a light shines along its local +Z.
    const float rx = glm::radians(50.0f), ry = glm::radians(-30.0f);
    glm::vec3 forwardUnity(std::cos(rx) * std::sin(ry), -std::sin(rx), std::cos(rx) * std::cos(ry));
    glm::vec3 forwardGltf(forwardUnity.x, forwardUnity.y, -forwardUnity.z);
    DirectionalLight l;
    l.towardsLight = -glm::normalize(forwardGltf);
    l.color = glm::vec3(1.0f, 0.957f, 0.839f);
    l.intensity = 1;
    l.rule =
        "no directional light in the scene: Unity's default (rotation 50, -30, 0; colour 1, 0.957, "
        "0.839; intensity 1)";
    return l;
}

Camera defaultCameraFraming(const Bounds& bounds, float aspect) {
    Camera cam;
    glm::vec3 center = bounds.empty() ? glm::vec3(0) : bounds.center();
    float radius =
        bounds.empty() ? 1.0f : std::max(bounds.radius(), 1e-30f);  // any scale (issue 15)
    cam.yfov = glm::radians(40.0f);
    float halfFov = 0.5f * std::min(cam.yfov, 2 * std::atan(std::tan(cam.yfov / 2) * aspect));
    float distance = radius / std::sin(halfFov) * 1.05f;
    glm::vec3 dir = glm::normalize(glm::vec3(0.45f, 0.35f, 1.0f));
    glm::vec3 eye = center + dir * distance;
    cam.worldFromCamera = glm::inverse(glm::lookAt(eye, center, glm::vec3(0, 1, 0)));
    cam.znear = std::max(distance - radius * 1.5f, distance * 0.01f);
    cam.zfar = distance + radius * 1.5f;
    return cam;
}

std::vector<MaterialBinding> parseMaterialBindings(const std::vector<std::string>& args) {
    std::vector<MaterialBinding> out;
    for (const auto& a : args) {
        auto eq = a.find('=');
        // A path may contain '=', so an argument that names an existing file is a FILE. A
        // material name may be anything glTF allows (300 bytes, line breaks): a string that
        // cannot be a path is a NAME=FILE without asking the file system about it.
        std::error_code ec;
        if (eq != std::string::npos && eq > 0 &&
            !(couldBeFilePath(a) && std::filesystem::exists(a, ec)))
            out.push_back({a.substr(0, eq), a.substr(eq + 1)});
        else
            out.push_back({"", a});
    }
    return out;
}

std::vector<Material> bindMaterials(const Scene& scene,
                                    const std::vector<MaterialBinding>& bindings,
                                    Diagnostics& diag) {
    std::vector<Material> out;
    for (const auto& slot : scene.materialSlots)
        out.push_back(
            defaultMaterialWithColor(slot.name.empty() ? "default" : slot.name, slot.baseColor));
    std::vector<bool> named(out.size(), false);
    for (const auto& b : bindings) {
        if (b.slotName.empty()) continue;
        size_t s = 0;
        while (s < scene.materialSlots.size() && scene.materialSlots[s].name != b.slotName) ++s;
        // A name with '=' in it: NAME=FILE splits where the part before is a material's name.
        std::string file = b.file;
        const std::string arg = b.slotName + "=" + b.file;
        for (size_t t = 0; s == scene.materialSlots.size() && t < scene.materialSlots.size(); ++t) {
            const std::string& name = scene.materialSlots[t].name;
            if (!name.empty() && arg.size() > name.size() + 1 &&
                arg.compare(0, name.size(), name) == 0 && arg[name.size()] == '=') {
                s = t;
                file = arg.substr(name.size() + 1);
            }
        }
        if (s == scene.materialSlots.size()) {
            std::string names;
            for (const auto& slot : scene.materialSlots)
                if (!slot.name.empty())
                    names += (names.empty() ? "" : ", ") + commentText(slot.name);
            usageError("--material " + commentText(arg) + ": the scene " + scene.path +
                       " has no material named " + commentText(b.slotName) +
                       " (it has: " + (names.empty() ? "none" : names) + ")");
        }
        auto mats = loadMaterialFile(file, diag);
        out[s] = mats.front();
        named[s] = true;
    }
    for (const auto& b : bindings) {
        if (!b.slotName.empty()) continue;
        auto mats = loadMaterialFile(b.file, diag);
        // A library file binds by name where it can, a single material binds everywhere.
        for (size_t s = 0; s < out.size(); ++s) {
            if (named[s]) continue;
            if (mats.size() == 1) {
                out[s] = mats.front();
                continue;
            }
            for (const auto& m : mats)
                if (m.name == scene.materialSlots[s].name) out[s] = m;
        }
    }
    // The glTF's base colour texture, unless the bound material names its own _MainTex; a
    // bound material's _Color is used as it is (baseColorFactor is not multiplied in).
    for (size_t s = 0; s < out.size(); ++s)
        if (!out[s].mainTex && scene.materialSlots[s].baseColorTexture)
            out[s].mainTex = scene.materialSlots[s].baseColorTexture;
    return out;
}

}  // namespace toonkit
