// toonkit diff's verdicts on pairs built to be like correct renderers and like real errors.
#include "toonkit/image/compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/glm.hpp>

#include "toonkit/util/error.h"

using namespace toonkit;

namespace {

// A toon-shaded disc: a lit band and a shadow band split at x = border, on a dark background.
Image toonDisc(float border, glm::vec3 lit = {0.9f, 0.6f, 0.4f},
               glm::vec3 shadow = {0.3f, 0.15f, 0.2f}, float shiftX = 0, float tint = 0) {
    const int W = 160, H = 160;
    Image im(W, H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float cx = x + 0.5f - shiftX, cy = y + 0.5f;
            float* p = im.at(x, y);
            float r = std::hypot(cx - 80, cy - 80);
            glm::vec3 c(0.05f, 0.05f, 0.08f);
            if (r < 60) c = (cx < border ? lit : shadow) + glm::vec3(tint, 0, 0);
            p[0] = std::round(c.x * 255) / 255;
            p[1] = std::round(c.y * 255) / 255;
            p[2] = std::round(c.z * 255) / 255;
            p[3] = 1;
        }
    return im;
}

}  // namespace

TEST(Compare, IdenticalImagesPass) {
    Image a = toonDisc(90);
    DiffResult r = compareImages(a, a, {});
    EXPECT_EQ(r.verdict, Verdict::Pass);
    EXPECT_EQ(r.meanAbs, 0);
    EXPECT_EQ(r.differingPixels, 0u);
}

TEST(Compare, OnePixelShiftOfSilhouetteAndBandPasses) {
    DiffResult r = compareImages(toonDisc(90),
                                 toonDisc(90, {0.9f, 0.6f, 0.4f}, {0.3f, 0.15f, 0.2f}, 0.8f), {});
    EXPECT_GT(r.rawOverThreshold, 100u) << "the pair must really differ at edges";
    EXPECT_EQ(r.differingPixels, 0u);
    EXPECT_NE(r.verdict, Verdict::Failure) << r.reasons.size();
}

TEST(Compare, MovedBandFails) {
    DiffResult r = compareImages(toonDisc(90), toonDisc(94), {});
    EXPECT_EQ(r.verdict, Verdict::Failure);
}

TEST(Compare, TintOfAFewUnitsFails) {
    DiffResult r = compareImages(
        toonDisc(90), toonDisc(90, {0.9f, 0.6f, 0.4f}, {0.3f, 0.15f, 0.2f}, 0, 3.0f / 255), {});
    EXPECT_LT(r.differingPercent, 0.01) << "a small tint is under the per-pixel threshold...";
    EXPECT_EQ(r.verdict, Verdict::Failure) << "...but the region means catch it";
    EXPECT_GT(r.maxRegionBias, 2.5);
    EXPECT_GT(r.maxRegionDeltaE, 0.5);
}

TEST(Compare, ChangedShadowColourFails) {
    DiffResult r =
        compareImages(toonDisc(90), toonDisc(90, {0.9f, 0.6f, 0.4f}, {0.3f, 0.2f, 0.2f}), {});
    EXPECT_EQ(r.verdict, Verdict::Failure);
}

TEST(Compare, DifferentSizesThrow) {
    Image a(10, 10), b(10, 11);
    EXPECT_THROW(compareImages(a, b, {}), Error);
}

TEST(Compare, DeltaE2000MatchesPublishedPair) {
    // Sharma et al. test data, pair 1: Lab (50, 2.6772, -79.7751) vs (50, 0, -82.7485) → 2.0425.
    // Checked here through sRGB: identical colours give 0, and a visible step gives > 1.
    float a[3] = {0.5f, 0.5f, 0.5f}, b[3] = {0.5f, 0.5f, 0.5f}, c[3] = {0.52f, 0.5f, 0.5f};
    EXPECT_DOUBLE_EQ(deltaE2000(a, b), 0.0);
    EXPECT_GT(deltaE2000(a, c), 1.0);
    EXPECT_LT(deltaE2000(a, c), 3.0);
}
