#include "toonkit/model/hbtoon_batch.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace toonkit {

namespace {

// glm's clamp(x, 0, 1) and smoothstep, written out so the loops stay branch-free.
inline float clamp01(float x) {
    const float lo = (x < 0.0f) ? 0.0f : x;
    return (1.0f < lo) ? 1.0f : lo;
}
inline float smoothstepLane(float a, float b, float x) {
    const float t = clamp01((x - a) / (b - a));
    return t * t * (3.0f - 2.0f * t);
}

// The final colour, with the material's toggles as template parameters so that the loop
// has no branches and vectorizes.
using ColorLoop = void (*)(const Material&, const glm::vec3&, int, const float*, const float*,
                           const float*, float*, ShadeBatch&);
template <bool Textured, bool Shadows, bool Specular, bool Rim>
void colorLoop(const Material& m, const glm::vec3& LC, int n, const float* __restrict diffuse,
               const float* __restrict vn, const float* __restrict specular,
               float* __restrict rimTerm, ShadeBatch& bt) {
    const float RA = m.rimAmount, RS = m.rimSmoothness, RI = m.rimIntensity;
    const glm::vec4 C = m.color, SC = m.specularColor, RC = m.rimColor, A = m.ambientColor;
    const float* __restrict texR = bt.texR, * __restrict texG = bt.texG, * __restrict texB = bt.texB;
    float* __restrict outR = bt.r, * __restrict outG = bt.g, * __restrict outB = bt.b, * __restrict outA = bt.a;
    for (int i = 0; i < n; ++i) {
        const float li = diffuse[i];
        float rim = 0.0f;
        if constexpr (Rim) rim = smoothstepLane((1 - RA) - RS, (1 - RA) + RS, 1 - vn[i]) * li * RI;
        float r = C.r, g = C.g, b = C.b, a = C.a;
        if constexpr (Textured) {
            // albedo = _Color × _MainTex(uv) (as shadeHBToonTerms: C × (t, 1)).
            r = r * texR[i];
            g = g * texG[i];
            b = b * texB[i];
            a = a * 1.0f;
        }
        if constexpr (Shadows) {
            r = r * (li * LC.r);
            g = g * (li * LC.g);
            b = b * (li * LC.b);
            a = a * 0.0f;
        }
        if constexpr (Specular) {
            const float si = specular[i];
            r += si * SC.r;
            g += si * SC.g;
            b += si * SC.b;
            a += si * SC.a;
        }
        if constexpr (Rim) {
            r += rim * RC.r;
            g += rim * RC.g;
            b += rim * RC.b;
            a += rim * RC.a;
        }
        outR[i] = r + A.r;
        outG[i] = g + A.g;
        outB[i] = b + A.b;
        outA[i] = a + A.a;
        rimTerm[i] = rim;
    }
}
constexpr ColorLoop kColorLoops[16] = {
    colorLoop<false, false, false, false>, colorLoop<false, false, false, true>,
    colorLoop<false, false, true, false>,  colorLoop<false, false, true, true>,
    colorLoop<false, true, false, false>,  colorLoop<false, true, false, true>,
    colorLoop<false, true, true, false>,   colorLoop<false, true, true, true>,
    colorLoop<true, false, false, false>,  colorLoop<true, false, false, true>,
    colorLoop<true, false, true, false>,   colorLoop<true, false, true, true>,
    colorLoop<true, true, false, false>,   colorLoop<true, true, false, true>,
    colorLoop<true, true, true, false>,    colorLoop<true, true, true, true>,
};

// hbtoonSpecular() of each base: where prepareMaterial()'s cut-offs or a base <= 0 decide it,
// in a loop that vectorizes (a branch a pixel cost more than the rest of the shading); pow()
// only for the pixels on a highlight's edge, found eight at a time.
void specularTerms(const PreparedMaterial& pm, int n, const float* __restrict base,
                   float* __restrict specular) {
    const float zeroBelow = pm.specularBaseZero, oneAbove = pm.specularBaseOne;
    const float notPositive = hbtoonSpecular(pm, 0.0f);  // pow() is not called for base <= 0
    alignas(8) uint8_t edge[kShadeBatch + 8] = {};
    for (int i = 0; i < n; ++i) {
        const float b = base[i];
        const bool positive = b > 0;
        const bool zero = b < zeroBelow;
        const bool one = b > oneAbove;
        specular[i] = positive ? (zero ? 0.0f : 1.0f) : notPositive;
        edge[i] = positive & !zero & !one;
    }
    for (int i = 0; i < n; i += 8) {
        uint64_t word;
        std::memcpy(&word, &edge[i], sizeof word);
        for (; word != 0; word &= word - 1) {
            const int k = i + std::countr_zero(word) / 8;
            specular[k] = hbtoonSpecular(pm, base[k]);
        }
    }
}

// The terms a batch needs: li always, the view vector only for the specular (through H)
// and the rim (through V·N), which a material without them never reads (most grounds).
template <bool Specular, bool Rim>
void termsLoop(const Material& m, const ShadeBatchLight& light, ShadeBatch& bt) {
    const int n = bt.count;
    const float Lx = light.towardsLight.x, Ly = light.towardsLight.y, Lz = light.towardsLight.z;
    const float Cx = light.cameraPosition.x, Cy = light.cameraPosition.y,
                Cz = light.cameraPosition.z;
    const float T = m.shadowThreshold, S = m.shadowSmoothness;
    float* __restrict diffuse = bt.diffuse;
    float* __restrict base = bt.scratchBase;
    float* __restrict vn = bt.scratchVN;
    for (int i = 0; i < n; ++i) {
        const float nl = bt.nx[i] * Lx + bt.ny[i] * Ly + bt.nz[i] * Lz;
        const float d = nl * bt.shadow[i];
        const float li = smoothstepLane(T - S, T + S, d);
        diffuse[i] = li;
        if constexpr (Specular || Rim) {
            float vx = Cx - bt.px[i], vy = Cy - bt.py[i], vz = Cz - bt.pz[i];
            const float invV = 1.0f / std::sqrt(vx * vx + vy * vy + vz * vz);
            vx *= invV;
            vy *= invV;
            vz *= invV;
            if constexpr (Specular) {
                float hx = Lx + vx, hy = Ly + vy, hz = Lz + vz;
                const float invH = 1.0f / std::sqrt(hx * hx + hy * hy + hz * hz);
                hx *= invH;
                hy *= invH;
                hz *= invH;
                base[i] = (bt.nx[i] * hx + bt.ny[i] * hy + bt.nz[i] * hz) * li;
            }
            if constexpr (Rim) vn[i] = vx * bt.nx[i] + vy * bt.ny[i] + vz * bt.nz[i];
        }
    }
}
using TermsLoop = void (*)(const Material&, const ShadeBatchLight&, ShadeBatch&);
constexpr TermsLoop kTermsLoops[4] = {termsLoop<false, false>, termsLoop<false, true>,
                                      termsLoop<true, false>, termsLoop<true, true>};

}  // namespace

void shadeHBToonBatch(const PreparedMaterial& pm, const ShadeBatchLight& light, ShadeBatch& bt) {
    const Material& m = *pm.material;
    const int n = bt.count;
    const bool spec = m.enableSpecular, rimOn = m.enableRim;
    if (!m.receiveShadows)
        for (int i = 0; i < n; ++i)
            bt.shadow[i] = 1.0f;  // nl × 1 is nl: the same bits as not multiplying
    kTermsLoops[(spec ? 2 : 0) + (rimOn ? 1 : 0)](m, light, bt);
    if (spec)
        specularTerms(pm, n, bt.scratchBase, bt.specular);
    else
        std::fill_n(bt.specular, n, 0.0f);
    shadeHBToonFromTerms(pm, light, bt);
}

void shadeHBToonFromTerms(const PreparedMaterial& pm, const ShadeBatchLight& light,
                          ShadeBatch& bt) {
    const Material& m = *pm.material;
    const int n = bt.count;
    const bool spec = m.enableSpecular, rimOn = m.enableRim;
    const float RI = m.rimIntensity;
    const ColorLoop loop = kColorLoops[(bt.textured ? 8 : 0) + (m.enableShadows ? 4 : 0) +
                                       (spec ? 2 : 0) + (rimOn ? 1 : 0)];
    loop(m, light.lightColor, n, bt.diffuse, bt.scratchVN, bt.specular, bt.rim, bt);
    for (int i = 0; i < n; ++i) {
        uint32_t band = bt.diffuse[i] > 0.5f ? uint32_t(ToonBand::Lit) : uint32_t(ToonBand::Shadow);
        if (rimOn && bt.rim[i] >= 0.5f * RI && bt.rim[i] > 0) band = uint32_t(ToonBand::Rim);
        if (spec && bt.specular[i] >= 0.5f) band = uint32_t(ToonBand::Specular);
        bt.band[i] = band;
    }
}

}  // namespace toonkit
