#pragma once
// The HBToon shading model as one pure function, exactly as ../shared/docs/hbtoon-model.md
// states it, quirks included. The rasterizer, the tests and the exporters' documentation
// all refer to this one definition.

#include <glm/glm.hpp>

#include "toonkit/material/material.h"

namespace toonkit {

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
};

// The separate terms, for tests and for the exporters' self-checks.
struct ShadeTerms {
    float d;         // N·L × shadow (when the material receives shadows)
    float diffuse;   // li
    float specular;  // si
    float rim;       // ri (already masked by li and scaled by RI)
    glm::vec4 color; // the final, unclamped output
};

ShadeTerms shadeHBToonTerms(const Material& m, const ShadeInput& in);
inline glm::vec4 shadeHBToon(const Material& m, const ShadeInput& in) {
    return shadeHBToonTerms(m, in).color;
}

}  // namespace toonkit
