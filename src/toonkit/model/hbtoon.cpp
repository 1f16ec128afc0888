#include "toonkit/model/hbtoon.h"

#include <cmath>

namespace toonkit {

ShadeTerms shadeHBToonTerms(const Material& m, const ShadeInput& in) {
    const glm::vec3 N = in.worldNormal;
    const glm::vec3 L = in.towardsLight;
    const glm::vec3 V = glm::normalize(in.cameraPosition - in.worldPosition);

    ShadeTerms t;
    t.d = glm::dot(N, L) * (m.enableCastShadows ? in.shadow : 1.0f);
    const float T = m.shadowThreshold, S = m.shadowSmoothness;
    t.diffuse = smoothstep(T - S, T + S, t.d);
    const glm::vec3 light = t.diffuse * in.lightColor;

    const glm::vec3 H = glm::normalize(L + V);
    const float base = glm::dot(N, H) * t.diffuse;
    const float p = base > 0 ? std::pow(base, m.specularIntensity * m.specularIntensity) : 0.0f;
    const float SS = m.specularSmoothness;
    // Quirk: the shader multiplies the colour inside the smoothstep and keeps a scalar, so
    // only the red channel shapes the highlight.
    t.specular = smoothstep(0.01f - SS, 0.01f + SS, m.specularColor.r * p);

    const float RA = m.rimAmount, RS = m.rimSmoothness;
    t.rim = smoothstep((1 - RA) - RS, (1 - RA) + RS, 1 - glm::dot(V, N)) * t.diffuse * m.rimIntensity;

    glm::vec4 final = m.color;
    if (m.enableShadows) final = final * glm::vec4(light, 0);
    if (m.enableSpecular) final += t.specular * m.specularColor;
    if (m.enableRim) final += t.rim * m.rimColor;
    t.color = final + m.ambientColor;
    return t;
}

}  // namespace toonkit
