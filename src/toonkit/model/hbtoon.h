#pragma once
// The HBToon shading model as one pure function, exactly as ../shared/docs/hbtoon-model.md
// states it, quirks included. The rasterizer, the tests and the exporters' documentation
// all refer to this one definition.

#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>

#include "toonkit/material/material.h"

namespace toonkit {

// Which part of the toon ramp a pixel shows (the validation report's regions).
enum class ToonBand : uint32_t { Shadow = 0, Lit = 1, Specular = 2, Rim = 3, Outline = 4 };
const char* toString(ToonBand b);

// smoothstep(a, b, x) as in Cg/HLSL.
inline float smoothstep(float a, float b, float x) {
    float t = glm::clamp((x - a) / (b - a), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

struct ShadeInput {
    glm::vec3 worldPosition;
    // Interpolated from per-vertex normalised normals, not renormalised (quirk).
    glm::vec3 worldNormal;
    glm::vec3 cameraPosition;
    glm::vec3 towardsLight;  // unit vector towards the directional light
    glm::vec3 lightColor;    // colour × intensity
    float shadow = 1;        // shadow-map attenuation, 1 = lit
    glm::vec3 texel{1};      // _MainTex at the pixel's uv (1 without a texture)
};

// The separate terms, for tests and for the exporters' self-checks.
struct ShadeTerms {
    float d;          // N·L × shadow (when the material receives shadows)
    float diffuse;    // li
    float specular;   // si
    float rim;        // ri (already masked by li and scaled by RI)
    glm::vec4 color;  // the final, unclamped output
};

// What shadeHBToonTerms needs of a material beyond its parameters, computed once per
// frame rather than once per pixel.
struct PreparedMaterial {
    const Material* material = nullptr;
    float specularExponent = 0;  // SI²
    // N·H × li below `specularBaseZero` makes the specular exactly 0, above
    // `specularBaseOne` exactly 1, so pow() is only called in the highlight's edge.
    float specularBaseZero = 0, specularBaseOne = INFINITY;
};
PreparedMaterial prepareMaterial(const Material& m);

// si from base = N·H × li: smoothstep(0.01 - SS, 0.01 + SS, SC.r × base^(SI²)), 0 where
// base <= 0. Quirk: the shader multiplies the colour inside the smoothstep and keeps a
// scalar, so only the red channel shapes the highlight.
inline float hbtoonSpecular(const PreparedMaterial& pm, float base) {
    if (base > 0 && base < pm.specularBaseZero) return 0.0f;
    if (base > pm.specularBaseOne) return 1.0f;
    const Material& m = *pm.material;
    const float p = base > 0 ? std::pow(base, pm.specularExponent) : 0.0f;
    return smoothstep(0.01f - m.specularSmoothness, 0.01f + m.specularSmoothness,
                      m.specularColor.r * p);
}

ShadeTerms shadeHBToonTerms(const PreparedMaterial& pm, const ShadeInput& in);
inline ShadeTerms shadeHBToonTerms(const Material& m, const ShadeInput& in) {
    return shadeHBToonTerms(prepareMaterial(m), in);
}
inline glm::vec4 shadeHBToon(const Material& m, const ShadeInput& in) {
    return shadeHBToonTerms(m, in).color;
}

}  // namespace toonkit
