#pragma once
// The camera and light of one frame, as every renderer sees it: toonkit's passes use it, and
// the exporters write it out, so that Blender and POV-Ray see exactly what toonkit sees.

#include <glm/glm.hpp>

#include "toonkit/scene/scene.h"

namespace toonkit {

class ThreadPool;

// The shadow map's side unless --shadow-map-size says otherwise.
constexpr int kDefaultShadowMapSize = 2048;

// Everything about the camera and light that the passes share; exporters use it too, so
// that Blender and POV-Ray see exactly what toonkit sees.
struct FrameSetup {
    glm::mat4 viewFromWorld, clipFromView, clipFromWorld;
    glm::vec3 cameraPosition;
    float aspect, znear, zfar, yfov;
    // An orthographic camera: half the view's width and height (ymag from the file, xmag =
    // ymag × aspect). Its view direction is the same everywhere, so shading takes V from
    // shadingEye, a point far behind the camera along its axis (the camera itself otherwise).
    bool orthographic = false;
    float xmag = 0, ymag = 0;
    glm::vec3 shadingEye;
    glm::mat4 lightClipFromWorld;  // orthographic, fitted to what the camera sees
    float shadowTexelWorld;        // world size of one shadow-map texel
    float shadowDepthRange;        // world depth the shadow map's [0, 1] spans
};
// `bounds`: scene.worldBounds() when the caller has it already.
FrameSetup computeFrameSetup(const Scene& scene, int width, int height, int shadowMapSize,
                             const Bounds* bounds = nullptr);

// Scene::worldBounds() in blocks across the pool's threads: min and max are exact, so the
// same bounds whatever the blocks.
Bounds parallelWorldBounds(const Scene& scene, ThreadPool& pool);

}  // namespace toonkit
