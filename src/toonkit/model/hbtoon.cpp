#include "toonkit/model/hbtoon.h"

#include <cmath>

namespace toonkit {

const char* toString(ToonBand b) {
    switch (b) {
        case ToonBand::Shadow:
            return "shadow";
        case ToonBand::Lit:
            return "lit";
        case ToonBand::Specular:
            return "specular";
        case ToonBand::Rim:
            return "rim";
        case ToonBand::Outline:
            return "outline";
    }
    return "?";
}

PreparedMaterial prepareMaterial(const Material& m) {
    PreparedMaterial pm;
    pm.material = &m;
    pm.specularExponent = m.specularIntensity * m.specularIntensity;
    const float e = pm.specularExponent, red = m.specularColor.r;
    const float lo = 0.01f - m.specularSmoothness, hi = 0.01f + m.specularSmoothness;
    // The smoothstep gives exactly 0 for red·p <= lo and exactly 1 for red·p >= hi. With
    // e >= 1 a 0.1% step in the base moves p by at least 0.1%, far more than the rounding of
    // pow(), so the cut-offs below never change a result, only skip computing it.
    if (e >= 1 && red > 0 && std::isfinite(e)) {
        if (lo > 0) pm.specularBaseZero = 0.999f * std::pow(lo / red, 1.0f / e);
        if (hi > 0) pm.specularBaseOne = 1.001f * std::pow(hi / red, 1.0f / e);
    }
    return pm;
}

ShadeTerms shadeHBToonTerms(const PreparedMaterial& pm, const ShadeInput& in) {
    const Material& m = *pm.material;
    const glm::vec3 N = in.worldNormal;
    const glm::vec3 L = in.towardsLight;
    const glm::vec3 V = glm::normalize(in.cameraPosition - in.worldPosition);

    ShadeTerms t;
    t.d = glm::dot(N, L) * (m.receiveShadows ? in.shadow : 1.0f);
    const float T = m.shadowThreshold, S = m.shadowSmoothness;
    t.diffuse = smoothstep(T - S, T + S, t.d);
    const glm::vec3 light = t.diffuse * in.lightColor;

    const glm::vec3 H = glm::normalize(L + V);
    const float base = glm::dot(N, H) * t.diffuse;
    t.specular = hbtoonSpecular(pm, base);

    const float RA = m.rimAmount, RS = m.rimSmoothness;
    t.rim =
        smoothstep((1 - RA) - RS, (1 - RA) + RS, 1 - glm::dot(V, N)) * t.diffuse * m.rimIntensity;

    // albedo = _Color × _MainTex(uv), in the diffuse term alone.
    glm::vec4 final = m.color * glm::vec4(in.texel, 1.0f);
    if (m.enableShadows) final = final * glm::vec4(light, 0);
    if (m.enableSpecular) final += t.specular * m.specularColor;
    if (m.enableRim) final += t.rim * m.rimColor;
    t.color = final + m.ambientColor;
    return t;
}

}  // namespace toonkit
