#include "toonkit/scene/frame.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <vector>

#include "toonkit/util/threadpool.h"

namespace toonkit {

FrameSetup computeFrameSetup(const Scene& scene, int width, int height, int shadowMapSize,
                             const Bounds* knownBounds) {
    FrameSetup f;
    f.aspect = float(width) / float(height);
    const Bounds bounds = knownBounds ? *knownBounds : scene.worldBounds();
    Camera cam = scene.camera.fromFile ? scene.camera : defaultCameraFraming(bounds, f.aspect);
    f.cameraPosition = cam.position();
    f.viewFromWorld = glm::inverse(cam.worldFromCamera);
    f.yfov = cam.yfov;
    f.znear = cam.znear;
    f.zfar = cam.zfar;
    if (f.zfar <= 0) {
        // Infinite in the file: the farthest corner of the scene bounds is far enough.
        float far = 0;
        for (int i = 0; i < 8; ++i) {
            glm::vec3 c((i & 1) ? bounds.hi.x : bounds.lo.x, (i & 2) ? bounds.hi.y : bounds.lo.y,
                        (i & 4) ? bounds.hi.z : bounds.lo.z);
            far = std::max(far, -glm::vec3(f.viewFromWorld * glm::vec4(c, 1)).z);
        }
        f.zfar = std::max(far * 1.01f, f.znear * 2);
    }
    f.shadingEye = f.cameraPosition;
    if (cam.orthographic) {
        f.orthographic = true;
        f.ymag = cam.ymag;
        f.xmag = cam.ymag * f.aspect;
        f.clipFromView = glm::ortho(-f.xmag, f.xmag, -f.ymag, f.ymag, f.znear, f.zfar);
        const float reach = std::max(
            {bounds.empty() ? 0.0f
                            : bounds.radius() + glm::distance(bounds.center(), f.cameraPosition),
             f.ymag, f.zfar, 1e-30f});
        f.shadingEye =
            f.cameraPosition + glm::normalize(glm::vec3(cam.worldFromCamera[2])) * (reach * 1e5f);
    } else {
        f.clipFromView = glm::perspective(f.yfov, f.aspect, f.znear, f.zfar);
    }
    f.clipFromWorld = f.clipFromView * f.viewFromWorld;

    // Light space: looking along -L. The map covers the part of the scene the camera sees
    // (frustum ∩ scene bounds, across the light), and every caster along the light.
    const glm::vec3 L = scene.light.towardsLight;
    glm::vec3 up = std::abs(L.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    glm::mat4 lightFromWorld = glm::lookAt(glm::vec3(0), -L, up);
    Bounds sceneLs, frustumLs;
    for (int i = 0; i < 8; ++i) {
        glm::vec3 c((i & 1) ? bounds.hi.x : bounds.lo.x, (i & 2) ? bounds.hi.y : bounds.lo.y,
                    (i & 4) ? bounds.hi.z : bounds.lo.z);
        sceneLs.extend(glm::vec3(lightFromWorld * glm::vec4(c, 1)));
    }
    glm::mat4 worldFromClip = glm::inverse(f.clipFromWorld);
    for (int i = 0; i < 8; ++i) {
        glm::vec4 ndc((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1, 1);
        glm::vec4 w = worldFromClip * ndc;
        frustumLs.extend(glm::vec3(lightFromWorld * (w / w.w)));
    }
    glm::vec3 lo = sceneLs.lo, hi = sceneLs.hi;
    glm::vec2 flo = glm::max(glm::vec2(lo), glm::vec2(frustumLs.lo)),
              fhi = glm::min(glm::vec2(hi), glm::vec2(frustumLs.hi));
    if (flo.x < fhi.x && flo.y < fhi.y) {
        lo.x = flo.x;
        lo.y = flo.y;
        hi.x = fhi.x;
        hi.y = fhi.y;
    }
    // The floor keeps a flat extent padded; it shrinks with scenes smaller than 1 (scale 1e-4).
    const float extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    glm::vec3 pad = glm::max(hi - lo, glm::vec3(1e-3f * std::clamp(extent, 1e-30f, 1.0f))) * 0.01f;
    lo -= pad;
    hi += pad;
    // lookAt's view space looks along -z: near = -hi.z, far = -lo.z.
    glm::mat4 lightClipFromLight = glm::ortho(lo.x, hi.x, lo.y, hi.y, -hi.z, -lo.z);
    f.lightClipFromWorld = lightClipFromLight * lightFromWorld;
    f.shadowTexelWorld = std::max(hi.x - lo.x, hi.y - lo.y) / float(shadowMapSize);
    f.shadowDepthRange = hi.z - lo.z;
    return f;
}

namespace {

// Whether W only scales x, y and z by positive factors and moves them: each world coordinate
// is then (W[a][a] × x + 0) + (0 + W[3][a]) in glm's order, which rounding keeps monotonic in
// the object coordinate, so the world box is W of the object box's two corners.
bool scalesAndMoves(const glm::mat4& W) {
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 4; ++r)
            if (r != c && W[c][r] != 0) return false;
    return W[0][0] > 0 && W[1][1] > 0 && W[2][2] > 0 && W[3][3] == 1 &&
           std::isfinite(W[3][0] + W[3][1] + W[3][2] + W[0][0] + W[1][1] + W[2][2]);
}

}  // namespace

// Scene::worldBounds() in blocks across the threads: min and max are exact, so the same
// bounds whatever the blocks. A mesh that is only scaled and moved, with its vertices' box
// known, takes it from that box's corners, transformed as its vertices are.
Bounds parallelWorldBounds(const Scene& scene, ThreadPool& pool) {
    struct Block {
        size_t mesh, first, count;
    };
    std::vector<Block> blocks;
    Bounds boxed;  // of the meshes taken from their boxes, then of every block
    constexpr size_t kBlock = 65536;
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        const MeshInstance& m = scene.meshes[i];
        if (!m.objectVertexBounds.empty() && scalesAndMoves(m.worldFromObject)) {
            for (const glm::vec3& p : {m.objectVertexBounds.lo, m.objectVertexBounds.hi})
                boxed.extend(glm::vec3(m.worldFromObject * glm::vec4(p, 1)));
            continue;
        }
        for (size_t first = 0, n = m.objectPositions.size(); first < n; first += kBlock)
            blocks.push_back({i, first, std::min(kBlock, n - first)});
    }
    std::vector<Bounds> partial(blocks.size());
    pool.parallelFor(blocks.size(), [&](size_t b, unsigned) {
        const MeshInstance& m = scene.meshes[blocks[b].mesh];
        const glm::mat4& W = m.worldFromObject;
        // worldFromObject × (p, 1) in glm's order of operations, 64 at a time so that it
        // vectorizes.
        constexpr size_t kLanes = 64;
        float lo[3][kLanes], hi[3][kLanes];
        for (int k = 0; k < 3; ++k)
            for (size_t i = 0; i < kLanes; ++i) {
                lo[k][i] = std::numeric_limits<float>::max();
                hi[k][i] = -std::numeric_limits<float>::max();
            }
        const size_t end = blocks[b].first + blocks[b].count;
        for (size_t start = blocks[b].first; start < end; start += kLanes) {
            const size_t n = std::min(kLanes, end - start);
            float px[kLanes], py[kLanes], pz[kLanes];
            for (size_t i = 0; i < n; ++i) {
                px[i] = m.objectPositions[start + i].x;
                py[i] = m.objectPositions[start + i].y;
                pz[i] = m.objectPositions[start + i].z;
            }
            for (size_t i = 0; i < n; ++i) {
                const float x = px[i], y = py[i], z = pz[i];
                const float wx = (W[0][0] * x + W[1][0] * y) + (W[2][0] * z + W[3][0] * 1.0f);
                const float wy = (W[0][1] * x + W[1][1] * y) + (W[2][1] * z + W[3][1] * 1.0f);
                const float wz = (W[0][2] * x + W[1][2] * y) + (W[2][2] * z + W[3][2] * 1.0f);
                // Bounds::extend(), which is glm::min / glm::max: (b < a) ? b : a.
                lo[0][i] = wx < lo[0][i] ? wx : lo[0][i];
                lo[1][i] = wy < lo[1][i] ? wy : lo[1][i];
                lo[2][i] = wz < lo[2][i] ? wz : lo[2][i];
                hi[0][i] = hi[0][i] < wx ? wx : hi[0][i];
                hi[1][i] = hi[1][i] < wy ? wy : hi[1][i];
                hi[2][i] = hi[2][i] < wz ? wz : hi[2][i];
            }
        }
        for (size_t i = 0; i < kLanes; ++i) {
            partial[b].lo = glm::min(partial[b].lo, glm::vec3(lo[0][i], lo[1][i], lo[2][i]));
            partial[b].hi = glm::max(partial[b].hi, glm::vec3(hi[0][i], hi[1][i], hi[2][i]));
        }
    });
    for (const Bounds& p : partial) boxed.extend(p);
    return boxed;
}

}  // namespace toonkit
