// The HBToon model against values worked out by hand from ../shared/docs/hbtoon-model.md.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <random>

#include "toonkit/model/hbtoon.h"
#include "toonkit/model/hbtoon_batch.h"
#include "toonkit/model/outline.h"
#include "toonkit/util/threadpool.h"

using namespace toonkit;

namespace {

Material plain() {
    Material m;
    m.color = {0.2f, 0.4f, 0.6f, 1};
    m.ambientColor = {0.1f, 0.1f, 0.1f, 1};
    return m;
}

// N = L = V = +z, white light, lit.
ShadeInput facing() {
    ShadeInput in;
    in.worldPosition = {0, 0, 0};
    in.worldNormal = {0, 0, 1};
    in.cameraPosition = {0, 0, 10};
    in.towardsLight = {0, 0, 1};
    in.lightColor = {1, 1, 1};
    return in;
}

void expectColor(const glm::vec4& got, const glm::vec4& want, float eps = 1e-5f) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(got[c], want[c], eps) << "channel " << c;
}

}  // namespace

TEST(Smoothstep, MatchesCg) {
    EXPECT_FLOAT_EQ(smoothstep(0, 1, -1), 0);
    EXPECT_FLOAT_EQ(smoothstep(0, 1, 2), 1);
    EXPECT_FLOAT_EQ(smoothstep(0, 1, 0.5f), 0.5f);
    EXPECT_FLOAT_EQ(smoothstep(0, 1, 0.25f), 0.15625f);  // 0.25² (3 − 0.5)
}

TEST(HBToon, FlatColourWhenShadowsOffIsColourPlusAmbient) {
    Material m = plain();
    m.enableShadows = false;
    expectColor(shadeHBToon(m, facing()), {0.3f, 0.5f, 0.7f, 2.0f});
}

TEST(HBToon, LitToonDiffuseDropsColourAlphaThenAddsAmbient) {
    Material m = plain();
    // li = 1: final = colour × (light, 0), so alpha becomes 0 before ambient is added.
    expectColor(shadeHBToon(m, facing()), {0.3f, 0.5f, 0.7f, 1.0f});
}

TEST(HBToon, DiffuseIsSmoothstepAroundThreshold) {
    Material m = plain();
    m.shadowThreshold = 0.5f;
    m.shadowSmoothness = 0.2f;
    ShadeInput in = facing();
    in.towardsLight = glm::normalize(glm::vec3(0.8f, 0, 0.6f));  // N·L = 0.6
    // smoothstep(0.3, 0.7, 0.6): t = 0.75, 0.5625 × 1.5 = 0.84375
    auto t = shadeHBToonTerms(m, in);
    EXPECT_NEAR(t.d, 0.6f, 1e-6f);
    EXPECT_NEAR(t.diffuse, 0.84375f, 1e-5f);
    expectColor(t.color,
                {0.2f * 0.84375f + 0.1f, 0.4f * 0.84375f + 0.1f, 0.6f * 0.84375f + 0.1f, 1.0f});
}

TEST(HBToon, LightColourScalesDiffuse) {
    Material m = plain();
    ShadeInput in = facing();
    in.lightColor = {0.5f, 1.0f, 2.0f};
    expectColor(shadeHBToon(m, in), {0.2f * 0.5f + 0.1f, 0.4f + 0.1f, 1.2f + 0.1f, 1.0f});
}

TEST(HBToon, ShadowMultipliesInsideTheRamp) {
    Material m = plain();
    m.shadowThreshold = 0.2f;  // at T = 0, d = 0 sits mid-ramp: smoothstep(-S, S, 0) = 0.5
    ShadeInput in = facing();
    in.shadow = 0;
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).diffuse, 0.0f);
    expectColor(shadeHBToon(m, in), {0.1f, 0.1f, 0.1f, 1.0f});
}

TEST(HBToon, QuirkNegativeThresholdLightsShadowedAreas) {
    Material m = plain();
    m.shadowThreshold = -0.2f;
    ShadeInput in = facing();
    in.shadow = 0;  // d = 0 > T + S
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).diffuse, 1.0f);
}

TEST(HBToon, MaterialThatDoesNotReceiveShadowsIgnoresShadow) {
    Material m = plain();
    m.receiveShadows = false;
    ShadeInput in = facing();
    in.shadow = 0;
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).diffuse, 1.0f);
}

TEST(HBToon, QuirkNormalIsNotRenormalised) {
    Material m = plain();
    m.shadowThreshold = 0.5f;
    m.shadowSmoothness = 0.1f;
    ShadeInput in = facing();
    in.worldNormal = {0, 0, 0.5f};  // as an interpolated normal can be shorter than 1
    auto t = shadeHBToonTerms(m, in);
    EXPECT_NEAR(t.d, 0.5f, 1e-6f);
    EXPECT_NEAR(t.diffuse, 0.5f, 1e-6f);
}

TEST(HBToon, SpecularFullWhereNEqualsH) {
    Material m = plain();
    m.enableSpecular = true;
    m.specularColor = {1, 0.5f, 0.25f, 1};
    auto t = shadeHBToonTerms(m, facing());
    EXPECT_FLOAT_EQ(t.specular, 1.0f);
    expectColor(t.color, {0.2f + 1 + 0.1f, 0.4f + 0.5f + 0.1f, 0.6f + 0.25f + 0.1f, 2.0f});
}

TEST(HBToon, QuirkSpecularShapedByRedChannelOnly) {
    Material m = plain();
    m.enableSpecular = true;
    m.specularSmoothness = 0.01f;
    m.specularColor = {0.005f, 1, 1, 1};
    // p = 1, so si = smoothstep(0, 0.02, 0.005 × 1) = 0.15625, whatever green and blue are.
    auto t = shadeHBToonTerms(m, facing());
    EXPECT_NEAR(t.specular, 0.15625f, 1e-5f);
    m.specularColor = {0, 1, 1, 1};
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, facing()).specular, 0.0f);
}

TEST(HBToon, SpecularExponentIsIntensitySquared) {
    Material m = plain();
    m.enableSpecular = true;
    m.specularIntensity = 2;  // exponent 4
    m.specularSmoothness = 0.02f;
    m.specularColor = {0.02f, 1, 1, 1};
    ShadeInput in = facing();
    // N·H = 0.9 with L = V = H: put N off axis and keep L = V = +z. N·L = 0.9 keeps li = 1.
    in.worldNormal = glm::vec3(std::sqrt(1 - 0.81f), 0, 0.9f);
    // p = 0.9^4 = 0.6561; x = 0.02 × 0.6561 = 0.013122; smoothstep(-0.01, 0.03, x): t = 0.57805
    float x = 0.02f * 0.6561f, tt = (x + 0.01f) / 0.04f;
    EXPECT_NEAR(shadeHBToonTerms(m, in).specular, tt * tt * (3 - 2 * tt), 1e-5f);
}

TEST(HBToon, SpecularZeroWhereBaseNotPositive) {
    Material m = plain();
    m.enableSpecular = true;
    m.specularIntensity = 0;  // pow(x, 0) = 1 for x > 0, but the base is 0 in shadow
    m.specularSmoothness = 0.001f;
    m.shadowThreshold = 0.2f;
    ShadeInput in = facing();
    in.shadow = 0;
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).specular, 0.0f);
    in.shadow = 1;
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).specular, 1.0f);
}

TEST(HBToon, RimFromOneMinusVDotN) {
    Material m = plain();
    m.enableRim = true;
    m.rimAmount = 0.8f;
    m.rimSmoothness = 0.1f;
    m.rimIntensity = 0.5f;
    m.rimColor = {1, 0, 0, 1};
    ShadeInput in = facing();
    in.worldNormal = {0.6f, 0, 0.8f};
    in.towardsLight = {0.6f, 0, 0.8f};  // N·L = 1, li = 1
    // 1 − V·N = 0.2; smoothstep(0.1, 0.3, 0.2) = 0.5; × li × RI = 0.25
    auto t = shadeHBToonTerms(m, in);
    EXPECT_NEAR(t.rim, 0.25f, 1e-5f);
    EXPECT_NEAR(t.color.r, 0.2f + 0.25f + 0.1f, 1e-5f);
}

TEST(HBToon, RimMaskedByDiffuse) {
    Material m = plain();
    m.enableRim = true;
    m.rimAmount = 1;
    ShadeInput in = facing();
    in.worldNormal = {1, 0, 0};
    in.towardsLight = {-1, 0, 0};  // dark side: li = 0
    EXPECT_FLOAT_EQ(shadeHBToonTerms(m, in).rim, 0.0f);
}

TEST(HBToon, TogglesOffLeaveTermsOut) {
    Material m = plain();
    m.specularColor = {1, 1, 1, 1};
    m.rimAmount = 1;
    m.enableSpecular = false;
    m.enableRim = false;
    expectColor(shadeHBToon(m, facing()), {0.3f, 0.5f, 0.7f, 1.0f});
}

// --- outline hull -------------------------------------------------------------------

namespace {
OutlineTransform identityTransform() { return {glm::mat4(1), glm::mat3(1), glm::mat4(1), 1.0f}; }
}  // namespace

TEST(Outline, ObjectSpaceInflatesAlongNormalisedNormalAndOffsetsClipZ) {
    Material m;
    m.outlineSize = 0.1f;
    m.depthOffset = 0.05f;
    glm::vec4 c = outlineClipPosition(m, identityTransform(), {1, 0, 0}, {2, 0, 0});
    EXPECT_NEAR(c.x, 1.1f, 1e-6f);
    EXPECT_NEAR(c.z, 0.05f, 1e-6f);
    EXPECT_NEAR(c.w, 1.0f, 1e-6f);
}

TEST(Outline, ObjectSpaceWidthScalesWithTheObjectWorldDoesNot) {
    Material m;
    m.outlineSize = 0.1f;
    OutlineTransform xf = identityTransform();
    xf.worldFromObject = glm::scale(glm::mat4(1), glm::vec3(2));
    xf.worldNormalFromObject = glm::mat3(0.5f);
    EXPECT_NEAR(outlineClipPosition(m, xf, {1, 0, 0}, {1, 0, 0}).x, 2.2f, 1e-6f);
    m.outlineSpace = OutlineSpace::World;
    EXPECT_NEAR(outlineClipPosition(m, xf, {1, 0, 0}, {1, 0, 0}).x, 2.1f, 1e-6f);
}

TEST(Outline, ScreenSpaceWidthIsFractionOfImageHeightAtAnyDistance) {
    Material m;
    m.outlineSpace = OutlineSpace::Screen;
    m.outlineSize = 0.01f;
    const float aspect = 2.0f, H = 200;
    OutlineTransform xf = identityTransform();
    xf.aspect = aspect;
    xf.clipFromWorld = glm::perspective(glm::radians(60.0f), aspect, 0.1f, 100.0f);
    for (float dist : {2.0f, 20.0f}) {
        for (glm::vec3 n : {glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}) {
            glm::vec3 p(0.3f, 0.2f, -dist);
            glm::vec4 base = xf.clipFromWorld * glm::vec4(p, 1);
            glm::vec4 c = outlineClipPosition(m, xf, p, n);
            // Offset in pixels: NDC × (W/2, H/2) with W = aspect × H.
            float dx = (c.x / c.w - base.x / base.w) * aspect * H / 2;
            float dy = (c.y / c.w - base.y / base.w) * H / 2;
            EXPECT_NEAR(std::hypot(dx, dy), 0.01f * H, 1e-3f) << "distance " << dist;
        }
    }
}

TEST(Outline, SmoothNormalsAverageCoincidentVertices) {
    std::vector<glm::vec3> pos = {{1, 1, 1}, {1, 1, 1 + 5e-7f}, {1, 1, 1}, {0, 0, 0}};
    std::vector<glm::vec3> nrm = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 1}};
    auto s = smoothOutlineNormals(pos, nrm);
    glm::vec3 want = glm::normalize(glm::vec3(1, 1, 1));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(glm::distance(s[i], want), 0, 1e-6f) << i;
    EXPECT_NEAR(glm::distance(s[3], glm::vec3(0, 0, 1)), 0, 1e-6f);
}

TEST(Outline, SmoothNormalsKeepOwnNormalWhenSumIsZero) {
    std::vector<glm::vec3> pos = {{0, 0, 0}, {0, 0, 0}};
    std::vector<glm::vec3> nrm = {{1, 0, 0}, {-1, 0, 0}};
    auto s = smoothOutlineNormals(pos, nrm);
    EXPECT_EQ(s[0], glm::vec3(1, 0, 0));
}

// The grid search against the definition itself, pair by pair: vertices in groups that
// straddle the grid's cell faces (multiples of 2^-10) and a tolerance's width apart, at the
// tolerance and just past it, far from the origin, and not finite.
TEST(Outline, SmoothNormalsMatchTheirDefinition) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> unit(-1, 1), jitter(-1.5e-6f, 1.5e-6f);
    std::vector<glm::vec3> pos, nrm;
    auto add = [&](glm::vec3 p) {
        pos.push_back(p);
        nrm.push_back(glm::normalize(glm::vec3(unit(rng), unit(rng), unit(rng)) + 1e-3f));
    };
    for (int g = 0; g < 400; ++g) {
        // On a cell face in one, two or three axes, or anywhere.
        glm::vec3 c(unit(rng), unit(rng), unit(rng));
        for (int a = 0; a < 3; ++a)
            if (g % 4 > a) c[a] = std::round(c[a] * 1024) / 1024;
        const int members = 1 + g % 5;
        for (int m = 0; m < members; ++m) add(c + glm::vec3(jitter(rng), jitter(rng), jitter(rng)));
    }
    add({0.25f, 0.5f, 0.75f});
    add({0.25f, 0.5f, 0.75f + 1e-6f});
    add({0.25f, 0.5f, 0.75f - 1.2e-6f});
    add({3e7f, -2e9f, 1e12f});
    add({3e7f, -2e9f, 1e12f});
    add({std::numeric_limits<float>::quiet_NaN(), 0, 0});
    add({std::numeric_limits<float>::infinity(), 0, 0});
    add({std::numeric_limits<float>::infinity(), 0, 0});
    std::vector<glm::vec3> want(pos.size());
    for (size_t i = 0; i < pos.size(); ++i) {
        glm::dvec3 sum(0);
        for (size_t j = 0; j < pos.size(); ++j) {
            const glm::dvec3 d = glm::abs(glm::dvec3(pos[j]) - glm::dvec3(pos[i]));
            if (d.x <= 1e-6 && d.y <= 1e-6 && d.z <= 1e-6) sum += glm::dvec3(nrm[j]);
        }
        const double len = glm::length(sum);
        want[i] = len > 1e-12 ? glm::vec3(sum / len) : nrm[i];
    }
    ThreadPool pool(2);
    const std::vector<glm::vec3> serial = smoothOutlineNormals(pos, nrm);
    const std::vector<glm::vec3> threaded = smoothOutlineNormals(pos, nrm, &pool);
    size_t shared = 0;  // vertices that found another within the tolerance
    for (size_t i = 0; i < pos.size(); ++i) {
        EXPECT_EQ(serial[i], want[i]) << i;
        EXPECT_EQ(threaded[i], serial[i]) << i;
        shared += glm::distance(want[i], nrm[i]) > 1e-3f;
    }
    EXPECT_GT(shared, 400u);  // the groups are not all singletons
}

TEST(Outline, SmoothNormalsCacheComputesOnlyWhatChanged) {
    std::vector<glm::vec3> pos = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}};
    std::vector<glm::vec3> nrm = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    SmoothNormalsCache cache;
    auto get = [&] {
        const std::span<const glm::vec3> s = cache.get(0, pos, nrm, nullptr);
        return std::vector<glm::vec3>(s.begin(), s.end());
    };
    EXPECT_EQ(get(), smoothOutlineNormals(pos, nrm));
    cache.endFrame();
    EXPECT_EQ(get(), smoothOutlineNormals(pos, nrm));  // the same bytes: kept
    EXPECT_EQ(cache.computed(), 1u);
    cache.endFrame();
    nrm[1] = {0, 0, 1};  // a changed normal
    EXPECT_EQ(get(), smoothOutlineNormals(pos, nrm));
    pos[2].x = 0;  // a changed position
    cache.endFrame();
    EXPECT_EQ(get(), smoothOutlineNormals(pos, nrm));
    EXPECT_EQ(cache.computed(), 3u);
    cache.endFrame();
    cache.endFrame();  // a frame that did not ask drops it
    get();
    EXPECT_EQ(cache.computed(), 4u);
}

TEST(Outline, SmoothNormalsCloseTheHullOfAHardEdgedCube) {
    // makeBox-like corner: three faces meet with three split normals at one position.
    std::vector<glm::vec3> pos = {{0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}};
    std::vector<glm::vec3> nrm = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    Material m;
    m.outlineSize = 0.1f;
    OutlineTransform xf{glm::mat4(1), glm::mat3(1), glm::mat4(1), 1.0f};
    // Vertex normals split the corner into three points: the hull has a seam.
    glm::vec4 a = outlineClipPosition(m, xf, pos[0], nrm[0]),
              b = outlineClipPosition(m, xf, pos[1], nrm[1]);
    EXPECT_GT(glm::distance(a, b), 0.1f);
    // Smooth normals put all three at one point: the hull is closed.
    auto smooth = smoothOutlineNormals(pos, nrm);
    glm::vec4 s0 = outlineClipPosition(m, xf, pos[0], smooth[0]);
    for (int i = 1; i < 3; ++i) EXPECT_EQ(outlineClipPosition(m, xf, pos[i], smooth[i]), s0);
}

// The pow() cut-offs of prepareMaterial() only skip work: against the formula itself, for
// bases packed around both cut-offs and the whole range, over exponents, smoothness and red.
TEST(HBToon, SpecularCutOffsNeverChangeTheResult) {
    for (float si : {1.0f, 1.5f, 4.0f, 18.2f, 60.0f})
        for (float ss : {0.0005f, 0.001f, 0.005f, 0.05f})
            for (float red : {0.05f, 0.575f, 1.0f}) {
                Material m = plain();
                m.specularIntensity = si;
                m.specularSmoothness = ss;
                m.specularColor = {red, 0.5f, 0.5f, 1};
                const PreparedMaterial pm = prepareMaterial(m);
                const float e = si * si;
                std::vector<float> bases;
                for (int i = 0; i <= 20000; ++i) bases.push_back(i / 19000.0f);
                for (float edge : {pm.specularBaseZero, pm.specularBaseOne})
                    if (std::isfinite(edge))
                        for (int k = -2000; k <= 2000; ++k) bases.push_back(edge * (1 + k * 1e-6f));
                for (float base : bases) {
                    const float p = base > 0 ? std::pow(base, e) : 0.0f;
                    const float direct = smoothstep(0.01f - ss, 0.01f + ss, red * p);
                    ASSERT_EQ(hbtoonSpecular(pm, base), direct)
                        << "SI " << si << " SS " << ss << " red " << red << " base " << base;
                }
            }
}

// The batched shading the renderer uses gives the same bits as shadeHBToonTerms, for random
// materials (every toggle combination) and random inputs.
TEST(HBToon, BatchGivesTheSameBitsAsTheScalarModel) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0, 1), s(-1, 1);
    for (int trial = 0; trial < 64; ++trial) {
        Material m;
        m.color = {u(rng), u(rng), u(rng), u(rng)};
        m.ambientColor = {u(rng) * 0.3f, u(rng) * 0.3f, u(rng) * 0.3f, u(rng)};
        m.enableShadows = trial & 1;
        m.enableSpecular = trial & 2;
        m.enableRim = trial & 4;
        m.receiveShadows = trial & 8;
        m.shadowThreshold = s(rng) * 0.5f;
        m.shadowSmoothness = 0.001f + u(rng) * 0.2f;
        m.specularColor = {u(rng), u(rng), u(rng), 1};
        m.specularSmoothness = 0.0005f + u(rng) * 0.05f;
        m.specularIntensity = 1 + u(rng) * 30;
        m.rimColor = {u(rng), u(rng), u(rng), 1};
        m.rimAmount = u(rng);
        m.rimSmoothness = 0.001f + u(rng) * 0.1f;
        m.rimIntensity = u(rng);
        const PreparedMaterial pm = prepareMaterial(m);
        ShadeBatchLight light{{s(rng) * 5, 2 + u(rng), 4 + u(rng)},
                              glm::normalize(glm::vec3(s(rng), 1, s(rng))),
                              {1 + u(rng), 1, u(rng) + 0.5f}};
        ShadeBatch batch;
        std::vector<ShadeInput> inputs;
        for (int i = 0; i < kShadeBatch - trial % 5; ++i) {
            ShadeInput in;
            in.worldPosition = {s(rng), s(rng), s(rng)};
            in.worldNormal =
                glm::normalize(glm::vec3(s(rng), s(rng), s(rng))) * (0.9f + 0.1f * u(rng));
            in.cameraPosition = light.cameraPosition;
            in.towardsLight = light.towardsLight;
            in.lightColor = light.lightColor;
            in.shadow = u(rng) < 0.3f ? 0.0f : 1.0f;
            batch.px[i] = in.worldPosition.x;
            batch.py[i] = in.worldPosition.y;
            batch.pz[i] = in.worldPosition.z;
            batch.nx[i] = in.worldNormal.x;
            batch.ny[i] = in.worldNormal.y;
            batch.nz[i] = in.worldNormal.z;
            batch.shadow[i] = in.shadow;
            inputs.push_back(in);
        }
        batch.count = static_cast<int>(inputs.size());
        shadeHBToonBatch(pm, light, batch);
        for (int i = 0; i < batch.count; ++i) {
            const ShadeTerms t = shadeHBToonTerms(m, inputs[i]);
            ASSERT_EQ(batch.r[i], t.color.r) << trial << " " << i;
            ASSERT_EQ(batch.g[i], t.color.g) << trial << " " << i;
            ASSERT_EQ(batch.b[i], t.color.b) << trial << " " << i;
            ASSERT_EQ(batch.a[i], t.color.a) << trial << " " << i;
            ASSERT_EQ(batch.diffuse[i], t.diffuse);
            ASSERT_EQ(batch.specular[i], m.enableSpecular ? t.specular : 0.0f);
            ASSERT_EQ(batch.rim[i], m.enableRim ? t.rim : 0.0f);
            ToonBand band = t.diffuse > 0.5f ? ToonBand::Lit : ToonBand::Shadow;
            if (m.enableRim && t.rim >= 0.5f * m.rimIntensity && t.rim > 0) band = ToonBand::Rim;
            if (m.enableSpecular && t.specular >= 0.5f) band = ToonBand::Specular;
            ASSERT_EQ(batch.band[i], static_cast<uint32_t>(band));
        }
    }
}

// The batched hull transform the renderer uses gives outlineClipPosition()'s bits in every
// space, with the depth offset and a non-uniform, rotated object transform.
TEST(Outline, BatchGivesTheSameBitsAsOneVertexAtATime) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> s(-1, 1);
    std::vector<glm::vec3> positions, normals;
    for (int i = 0; i < 300; ++i) {
        positions.push_back({s(rng), s(rng), s(rng)});
        normals.push_back(i % 50 == 0 ? glm::vec3(0) : glm::vec3(s(rng), s(rng), s(rng)));
    }
    glm::mat4 world = glm::translate(glm::mat4(1), {0.3f, -1, 2}) *
                      glm::rotate(glm::mat4(1), 0.7f, glm::vec3(0.2f, 1, 0.1f)) *
                      glm::scale(glm::mat4(1), {1.5f, 0.5f, 2});
    glm::mat4 clipFromWorld = glm::perspective(0.8f, 1.5f, 0.1f, 40.0f) *
                              glm::lookAt(glm::vec3(2, 3, 6), glm::vec3(0), glm::vec3(0, 1, 0));
    OutlineTransform xf{world, glm::inverseTranspose(glm::mat3(world)), clipFromWorld, 1.5f};
    for (OutlineSpace space : {OutlineSpace::Object, OutlineSpace::World, OutlineSpace::Screen}) {
        Material m;
        m.outlineSpace = space;
        m.outlineSize = 0.04f;
        m.depthOffset = 0.01f;
        std::vector<glm::vec4> batch(positions.size());
        outlineClipPositions(m, xf, positions, normals, batch);
        for (size_t i = 0; i < positions.size(); ++i) {
            const glm::vec4 one = outlineClipPosition(m, xf, positions[i], normals[i]);
            for (int c = 0; c < 4; ++c)
                ASSERT_EQ(batch[i][c], one[c]) << "vertex " << i << " space " << int(space);
        }
    }
}
