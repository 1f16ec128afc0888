#pragma once
// shadeHBToonTerms() for many pixels of one material at once, laid out so that the
// compiler vectorizes it (structure of arrays, no branches in the loops). Every operation
// is the one shadeHBToonTerms() does, in the same order, so the results are the same bits
// (tests/unit/model_test.cpp checks it); only pow() stays scalar, for the few pixels on a
// highlight's edge.

#include <cstdint>

#include "toonkit/model/hbtoon.h"

namespace toonkit {

constexpr int kShadeBatch = 128;

struct ShadeBatch {
    int count = 0;
    // Inputs, one entry per pixel: world position, interpolated normal, shadow factor.
    float px[kShadeBatch], py[kShadeBatch], pz[kShadeBatch];
    float nx[kShadeBatch], ny[kShadeBatch], nz[kShadeBatch];
    float shadow[kShadeBatch];
    // _MainTex at each pixel, read only when `textured` (the material has a texture).
    bool textured = false;
    float texR[kShadeBatch], texG[kShadeBatch], texB[kShadeBatch];
    // Outputs: the final (unclamped) colour and the toon band (a ToonBand value).
    float r[kShadeBatch], g[kShadeBatch], b[kShadeBatch], a[kShadeBatch];
    uint32_t band[kShadeBatch];
    // li, si, ri as ShadeTerms has them; si and ri are 0 where the material's toggle leaves
    // them out of the colour (they are not computed).
    float diffuse[kShadeBatch], specular[kShadeBatch], rim[kShadeBatch];
    float scratchBase[kShadeBatch], scratchVN[kShadeBatch];
};

struct ShadeBatchLight {
    glm::vec3 cameraPosition, towardsLight, lightColor;
};

// Shades batch.count pixels; `shadow` is read only when the material receives shadows
// (and set to 1 otherwise).
void shadeHBToonBatch(const PreparedMaterial& pm, const ShadeBatchLight& light, ShadeBatch& batch);
// Its last stage: the colours and bands from `diffuse`, `specular` and `scratchVN` (V·N, which
// the rim is computed from), for pixels whose terms are known (and the texels, when textured).
void shadeHBToonFromTerms(const PreparedMaterial& pm, const ShadeBatchLight& light,
                          ShadeBatch& batch);

}  // namespace toonkit
