#pragma once
// The scene the shadow tests share: a ball of radius 1 over a ground, one material slot.
#include <glm/gtc/matrix_transform.hpp>

#include "toonkit/raster/renderer.h"
#include "toonkit/scene/gltf_writer.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

// Mesh `d` as an instance of material slot 0, placed by worldFromObject (derived as a loaded
// mesh is when `derive`).
inline MeshInstance meshInstance(const MeshData& d, const char* name,
                                 const glm::mat4& worldFromObject, bool derive = false) {
    MeshInstance m;
    m.name = name;
    m.materialSlot = 0;
    m.objectPositions = d.positions;
    m.objectNormals = d.normals;
    m.indices = d.indices;
    m.worldFromObject = worldFromObject;
    if (derive) deriveTopology(m);
    return m;
}

// One material slot, and a camera that sees a ball of radius 1 over a ground at y = 0.
inline void viewBallOverGround(Scene& s, const glm::vec3& towardsLight) {
    s.materialSlots = {{"m", glm::vec4(1)}};
    s.camera.fromFile = true;
    s.camera.worldFromCamera =
        glm::inverse(glm::lookAt(glm::vec3(3, 2.5f, 4), glm::vec3(0, 0.8f, 0), glm::vec3(0, 1, 0)));
    s.camera.yfov = 0.8f;
    s.camera.znear = 0.1f;
    s.camera.zfar = 30;
    s.light.towardsLight = glm::normalize(towardsLight);
}

// A material whose shadows show (dark, against a little ambient), and a small frame.
inline Material shadowTestMaterial() {
    Material m;
    m.shadowThreshold = 0.2f;
    m.ambientColor = glm::vec4(0.1f, 0.1f, 0.1f, 1);
    return m;
}
inline RenderOptions shadowTestOptions() {
    RenderOptions o;
    o.width = 240;
    o.height = 180;
    o.shadowMapSize = 512;
    return o;
}

}  // namespace toonkit
