#include "toonkit/raster/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "toonkit/model/hbtoon.h"
#include "toonkit/model/outline.h"

namespace toonkit {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

bool isMirrored(const glm::mat4& m) { return glm::determinant(glm::mat3(m)) < 0; }

// World-space data of one mesh, computed once per frame.
struct MeshFrame {
    std::vector<glm::vec3> worldPositions, worldNormals;
    std::vector<glm::vec4> clip, lightClip, outlineClip;
};

}  // namespace

glm::vec3 perspectiveBarycentrics(const glm::vec4& c0, const glm::vec4& c1, const glm::vec4& c2, glm::vec2 ndc) {
    // Solve [c0 c1 c2]_(x,y,w) · k = (ndc, 1) by Cramer's rule; k is proportional to the
    // barycentrics, so the common determinant cancels.
    const glm::vec3 a(c0.x, c0.y, c0.w), b(c1.x, c1.y, c1.w), c(c2.x, c2.y, c2.w), p(ndc.x, ndc.y, 1.0f);
    const glm::vec3 bc = glm::cross(b, c), ca = glm::cross(c, a), ab = glm::cross(a, b);
    const glm::vec3 k(glm::dot(p, bc), glm::dot(p, ca), glm::dot(p, ab));
    const float sum = k.x + k.y + k.z;
    return sum != 0 ? k / sum : glm::vec3(1.0f / 3);
}

const char* toString(ToonBand b) {
    switch (b) {
        case ToonBand::Shadow: return "shadow";
        case ToonBand::Lit: return "lit";
        case ToonBand::Specular: return "specular";
        case ToonBand::Rim: return "rim";
        case ToonBand::Outline: return "outline";
    }
    return "?";
}

void validateRenderOptions(const RenderOptions& o) {
    if (o.width <= 0 || o.height <= 0) usageError("--width/--height must be positive, got " + std::to_string(o.width) + "x" + std::to_string(o.height));
    if (o.width > kMaxImageSide || o.height > kMaxImageSide)
        usageError("--width/--height " + std::to_string(o.width) + "x" + std::to_string(o.height) + " is over the cap of " +
                   std::to_string(kMaxImageSide) + " pixels per side");
    if (o.samples != 1 && o.samples != 4 && o.samples != 9 && o.samples != 16)
        usageError("--samples must be 1, 4, 9 or 16 (an n×n grid per pixel), got " + std::to_string(o.samples));
    int n = static_cast<int>(std::lround(std::sqrt(o.samples)));
    if (int64_t(o.width) * o.height * n * n > kMaxRenderPixels)
        usageError("--width × --height × --samples = " + std::to_string(int64_t(o.width) * o.height * n * n) +
                   " pixels is over the cap of " + std::to_string(kMaxRenderPixels) + " (the memory a render may take)");
    if (o.shadowMapSize < 16 || o.shadowMapSize > 16384)
        usageError("--shadow-map-size must be between 16 and 16384, got " + std::to_string(o.shadowMapSize));
}

FrameSetup computeFrameSetup(const Scene& scene, int width, int height, int shadowMapSize) {
    FrameSetup f;
    f.aspect = float(width) / float(height);
    const Bounds bounds = scene.worldBounds();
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
    f.clipFromView = glm::perspective(f.yfov, f.aspect, f.znear, f.zfar);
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
    glm::vec2 flo = glm::max(glm::vec2(lo), glm::vec2(frustumLs.lo)), fhi = glm::min(glm::vec2(hi), glm::vec2(frustumLs.hi));
    if (flo.x < fhi.x && flo.y < fhi.y) {
        lo.x = flo.x;
        lo.y = flo.y;
        hi.x = fhi.x;
        hi.y = fhi.y;
    }
    glm::vec3 pad = glm::max(hi - lo, glm::vec3(1e-3f)) * 0.01f;
    lo -= pad;
    hi += pad;
    // lookAt's view space looks along -z: near = -hi.z, far = -lo.z.
    glm::mat4 lightClipFromLight = glm::ortho(lo.x, hi.x, lo.y, hi.y, -hi.z, -lo.z);
    f.lightClipFromWorld = lightClipFromLight * lightFromWorld;
    f.shadowTexelWorld = std::max(hi.x - lo.x, hi.y - lo.y) / float(shadowMapSize);
    f.shadowDepthRange = hi.z - lo.z;
    return f;
}

Image Renderer::render(const Scene& scene, const std::vector<Material>& materials, const RenderOptions& options,
                       RenderStats* statsOut) {
    validateRenderOptions(options);
    if (materials.size() != scene.materialSlots.size())
        throw Error("internal: " + std::to_string(materials.size()) + " materials for " +
                    std::to_string(scene.materialSlots.size()) + " material slots");
    RenderStats stats;
    const int ss = static_cast<int>(std::lround(std::sqrt(options.samples)));
    const int W = options.width * ss, H = options.height * ss;
    const FrameSetup frame = computeFrameSetup(scene, W, H, options.shadowMapSize);

    // Per-vertex work, once per pass.
    auto t0 = Clock::now();
    std::vector<MeshFrame> meshes(scene.meshes.size());
    // Smooth outline normals first (per mesh), then every vertex in blocks across threads.
    std::vector<std::vector<glm::vec3>> smoothNormals(scene.meshes.size());
    std::vector<glm::mat3> normalFromObject(scene.meshes.size());
    struct Block {
        size_t mesh, first, count;
    };
    std::vector<Block> blocks;
    constexpr size_t kBlock = 16384;
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        const MeshInstance& mesh = scene.meshes[i];
        const Material& mat = materials[mesh.materialSlot];
        const size_t n = mesh.objectPositions.size();
        normalFromObject[i] = glm::inverseTranspose(glm::mat3(mesh.worldFromObject));
        MeshFrame& mf = meshes[i];
        mf.worldPositions.resize(n);
        mf.worldNormals.resize(n);
        mf.clip.resize(n);
        if (options.shadows) mf.lightClip.resize(n);
        if (options.outlines && mat.enableOutline) mf.outlineClip.resize(n);
        for (size_t first = 0; first < n; first += kBlock) blocks.push_back({i, first, std::min(kBlock, n - first)});
    }
    pool_.parallelFor(scene.meshes.size(), [&](size_t i, unsigned) {
        const MeshInstance& mesh = scene.meshes[i];
        if (!meshes[i].outlineClip.empty() && materials[mesh.materialSlot].outlineNormals == OutlineNormals::Smooth)
            smoothNormals[i] = smoothOutlineNormals(mesh.objectPositions, mesh.objectNormals);
    });
    pool_.parallelFor(blocks.size(), [&](size_t b, unsigned) {
        const Block& block = blocks[b];
        const MeshInstance& mesh = scene.meshes[block.mesh];
        const Material& mat = materials[mesh.materialSlot];
        MeshFrame& mf = meshes[block.mesh];
        const glm::mat3& nfo = normalFromObject[block.mesh];
        for (size_t v = block.first; v < block.first + block.count; ++v) {
            glm::vec4 world = mesh.worldFromObject * glm::vec4(mesh.objectPositions[v], 1);
            mf.worldPositions[v] = glm::vec3(world);
            glm::vec3 nw = nfo * mesh.objectNormals[v];
            float len = glm::length(nw);
            mf.worldNormals[v] = len > 0 ? nw / len : glm::vec3(0, 0, 1);
            mf.clip[v] = frame.clipFromWorld * world;
            if (options.shadows) mf.lightClip[v] = frame.lightClipFromWorld * world;
        }
        if (!mf.outlineClip.empty()) {
            OutlineTransform xf{mesh.worldFromObject, nfo, frame.clipFromWorld, frame.aspect};
            const auto& outlineNormals = smoothNormals[block.mesh].empty() ? mesh.objectNormals : smoothNormals[block.mesh];
            for (size_t v = block.first; v < block.first + block.count; ++v)
                mf.outlineClip[v] = outlineClipPosition(mat, xf, mesh.objectPositions[v], outlineNormals[v]);
        }
    });

    stats.vertexMs = msSince(t0);

    // Shadow pass: every object casts, whatever its material says.
    DepthTarget shadowMap;
    if (options.shadows) {
        auto ts = Clock::now();
        shadowMap.reset(options.shadowMapSize, options.shadowMapSize, false);
        std::vector<DrawCall> draws;
        for (size_t i = 0; i < scene.meshes.size(); ++i)
            draws.push_back({meshes[i].lightClip, scene.meshes[i].indices, Cull::None, false, 0});
        stats.shadowPass = raster_.draw(draws, shadowMap);
        stats.shadowMs = msSince(ts);
    }

    // Outline hulls first (front faces culled), then the toon pass (back faces culled).
    auto tm = Clock::now();
    struct DrawInfo {
        uint32_t idBase, idEnd;
        size_t mesh;
        bool outline;
    };
    std::vector<DrawCall> draws;
    std::vector<DrawInfo> infos;
    uint32_t nextId = 0;
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        if (meshes[i].outlineClip.empty()) continue;
        bool mirrored = isMirrored(scene.meshes[i].worldFromObject);
        draws.push_back({meshes[i].outlineClip, scene.meshes[i].indices, Cull::Front, mirrored, nextId});
        infos.push_back({nextId, nextId + static_cast<uint32_t>(scene.meshes[i].triangleCount()), i, true});
        nextId += static_cast<uint32_t>(scene.meshes[i].triangleCount());
    }
    for (size_t i = 0; i < scene.meshes.size(); ++i) {
        bool mirrored = isMirrored(scene.meshes[i].worldFromObject);
        draws.push_back({meshes[i].clip, scene.meshes[i].indices, Cull::Back, mirrored, nextId});
        infos.push_back({nextId, nextId + static_cast<uint32_t>(scene.meshes[i].triangleCount()), i, false});
        nextId += static_cast<uint32_t>(scene.meshes[i].triangleCount());
    }
    DepthTarget visibility;
    visibility.reset(W, H, true);
    stats.mainPass = raster_.draw(draws, visibility);
    stats.outlineAndToonMs = msSince(tm);

    // Shading, once per visible pixel.
    auto tsh = Clock::now();
    Image hi(W, H);
    const glm::vec4 background = options.background ? glm::vec4(*options.background, 1) : glm::vec4(0);
    const glm::vec3 lightColor = scene.light.radiance();
    const glm::vec3 L = scene.light.towardsLight;
    const int S = options.shadowMapSize;
    // A ray tracer's answer is the target: closed meshes shadow their own far side, lit
    // surfaces do not shadow themselves. A slope-scaled depth bias (no normal offset, which
    // would light a band past the terminator) keeps grazing lit surfaces free of acne.
    const float depthRange = frame.shadowDepthRange;
    auto shadowAt = [&](const glm::vec3& worldPos, const glm::vec3& worldNormal) -> float {
        if (!options.shadows) return 1.0f;
        // Facing away from the light, a closed mesh shadows itself, as a ray tracer finds (and
        // POV-Ray, which skips a light where N·L <= 0). A shadow map cannot say so within a
        // texel of the light-space silhouette, which would speckle a band past the terminator.
        float len = glm::length(worldNormal);
        float cosTheta = len > 0 ? glm::dot(worldNormal, L) / len : 1.0f;
        if (cosTheta <= 0) return 0.0f;
        float slope = std::min(std::sqrt(std::max(0.0f, 1 - cosTheta * cosTheta)) / cosTheta, 8.0f);
        float biasWorld = frame.shadowTexelWorld * (1.0f + slope);
        glm::vec4 c = frame.lightClipFromWorld * glm::vec4(worldPos, 1);
        float u = (c.x * 0.5f + 0.5f) * S, v = (0.5f - c.y * 0.5f) * S;
        int tx = static_cast<int>(std::floor(u)), ty = static_cast<int>(std::floor(v));
        if (tx < 0 || ty < 0 || tx >= S || ty >= S) return 1.0f;
        float depth = c.z * 0.5f + 0.5f - biasWorld / depthRange;
        return depth <= shadowMap.depth[static_cast<size_t>(ty) * S + tx] ? 1.0f : 0.0f;
    };
    std::vector<uint32_t>* labels = ss == 1 ? options.labels : nullptr;
    if (labels) labels->assign(static_cast<size_t>(W) * H, 0u);
    std::vector<uint64_t> shadedPerRow(H, 0);
    pool_.parallelFor(static_cast<size_t>(H), [&](size_t yIndex, unsigned) {
        const int y = static_cast<int>(yIndex);
        const float ndcY = 1.0f - 2.0f * (y + 0.5f) / H;
        const DrawInfo* current = &infos.front();
        uint64_t shaded = 0;  // counted locally: neighbouring rows' counters share cache lines
        for (int x = 0; x < W; ++x) {
            uint32_t id = visibility.id[static_cast<size_t>(y) * W + x];
            float* out = hi.at(x, y);
            if (id == 0) {
                for (int c = 0; c < 4; ++c) out[c] = background[c];
                continue;
            }
            ++shaded;
            uint32_t key = id - 1;
            if (key < current->idBase || key >= current->idEnd) {
                auto it = std::upper_bound(infos.begin(), infos.end(), key,
                                           [](uint32_t k, const DrawInfo& d) { return k < d.idBase; });
                current = &*(it - 1);
            }
            const DrawInfo& info = *current;
            const MeshInstance& mesh = scene.meshes[info.mesh];
            const Material& mat = materials[mesh.materialSlot];
            glm::vec4 color;
            uint32_t label = 0;
            if (info.outline) {
                color = mat.outlineColor;
                label = pixelLabel(mesh.materialSlot, ToonBand::Outline);
            } else {
                const size_t tri = key - info.idBase;
                const uint32_t* idx = &mesh.indices[tri * 3];
                const MeshFrame& mf = meshes[info.mesh];
                const float ndcX = 2.0f * (x + 0.5f) / W - 1.0f;
                const glm::vec3 b = perspectiveBarycentrics(mf.clip[idx[0]], mf.clip[idx[1]], mf.clip[idx[2]],
                                                            glm::vec2(ndcX, ndcY));
                ShadeInput in;
                in.worldPosition = b.x * mf.worldPositions[idx[0]] + b.y * mf.worldPositions[idx[1]] +
                                   b.z * mf.worldPositions[idx[2]];
                in.worldNormal = b.x * mf.worldNormals[idx[0]] + b.y * mf.worldNormals[idx[1]] +
                                 b.z * mf.worldNormals[idx[2]];
                in.cameraPosition = frame.cameraPosition;
                in.towardsLight = L;
                in.lightColor = lightColor;
                in.shadow = mat.enableCastShadows ? shadowAt(in.worldPosition, in.worldNormal) : 1.0f;
                const ShadeTerms terms = shadeHBToonTerms(mat, in);
                color = terms.color;
                ToonBand band = terms.diffuse > 0.5f ? ToonBand::Lit : ToonBand::Shadow;
                if (mat.enableRim && terms.rim >= 0.5f * mat.rimIntensity && terms.rim > 0) band = ToonBand::Rim;
                if (mat.enableSpecular && terms.specular >= 0.5f) band = ToonBand::Specular;
                label = pixelLabel(mesh.materialSlot, band);
            }
            if (labels) (*labels)[static_cast<size_t>(y) * W + x] = label;
            for (int c = 0; c < 4; ++c) out[c] = glm::clamp(color[c], 0.0f, 1.0f);
        }
        shadedPerRow[y] = shaded;
    });
    for (auto n : shadedPerRow) stats.shadedPixels += n;
    stats.shadeMs = msSince(tsh);

    auto tr = Clock::now();
    Image result;
    if (ss == 1) {
        result = std::move(hi);
    } else {
        result = Image(options.width, options.height);
        const float inv = 1.0f / float(ss * ss);
        pool_.parallelFor(static_cast<size_t>(options.height), [&](size_t y, unsigned) {
            for (int x = 0; x < options.width; ++x) {
                float acc[4] = {0, 0, 0, 0};
                for (int sy = 0; sy < ss; ++sy)
                    for (int sx = 0; sx < ss; ++sx) {
                        const float* p = hi.at(x * ss + sx, static_cast<int>(y) * ss + sy);
                        for (int c = 0; c < 4; ++c) acc[c] += p[c];
                    }
                float* o = result.at(x, static_cast<int>(y));
                for (int c = 0; c < 4; ++c) o[c] = acc[c] * inv;
            }
        });
    }
    stats.resolveMs = msSince(tr);
    if (statsOut) *statsOut = stats;
    return result;
}

}  // namespace toonkit
