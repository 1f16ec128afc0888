#pragma once
// The pure comparison of two renders of the same scene. Differences that two correct
// renderers produce — a pixel of position at silhouettes and toon-band borders — are
// tolerated by geometry (a ±shift_radius px neighbourhood), not by blurring colour edges;
// real material errors (a moved band, a tint, a changed rim) are caught by per-region means.
// Metrics are in 1/255 units of the stored values. See docs/diff.md.

#include <optional>
#include <string>
#include <vector>

#include "toonkit/image/image.h"

namespace toonkit {

struct CompareThresholds {
    std::string name = "default";
    double pixelThreshold = 10;  // a pixel differs if its shift-tolerant difference exceeds this
    int shiftRadius = 1;         // position tolerance in pixels
    double warnDifferingPercent = 0.1, failDifferingPercent = 0.5;
    double warnMeanAbs = 0.5, failMeanAbs = 1.5;
    double warnRegionBias = 0.75, failRegionBias = 1.5;
    double flatTolerance =
        2;  // a reference pixel is "flat" if its 3×3 neighbourhood varies by at most this
    int minRegionPixels = 64;  // regions smaller than this are not judged by their mean
};

// Reads thresholds from JSON ({"name":..., "pixel_threshold":..., ...}); unknown keys refused.
CompareThresholds loadThresholds(const std::string& path);
CompareThresholds parseThresholds(const std::string& text, const std::string& where);
std::string thresholdsJson(const CompareThresholds& t);

enum class Verdict { Pass, Warning, Failure };
const char* toString(Verdict v);

struct RegionDiff {
    int pixels;
    int x, y;              // a pixel of the region (its first in scan order)
    float refColor[3];     // mean reference colour, 0..1
    double meanSigned[3];  // mean (candidate - reference), 1/255
    double deltaE2000;     // between the region's mean colours
};

struct DiffResult {
    Verdict verdict = Verdict::Pass;
    std::vector<std::string> reasons;  // one per threshold crossed
    int width = 0, height = 0;
    double meanAbs = 0;           // over all pixels and RGB
    double maxAbs = 0;            // raw, per channel
    double differingPercent = 0;  // pixels over pixelThreshold after the position tolerance
    uint64_t differingPixels = 0;
    uint64_t rawOverThreshold = 0;  // pixels over pixelThreshold without the tolerance
    double maxRegionBias = 0;       // the largest |mean signed difference| of a flat region
    double maxRegionDeltaE = 0;
    uint64_t flatPixels = 0;
    std::vector<RegionDiff> regions;  // judged regions, largest bias first
    // Images for the report: |diff|×8, a heat map of the tolerant difference, and the mask
    // of pixels where the position tolerance was needed (red) or regions judged (grey).
    Image diffImage, heatMap, mask;
};

// `regionPixels`, when given (one entry per pixel): where flat regions may be judged; validate
// leaves out textured surfaces, whose flat patches depend on where each renderer samples.
DiffResult compareImages(const Image& reference, const Image& candidate, const CompareThresholds& t,
                         const std::vector<uint8_t>* regionPixels = nullptr);

std::string diffResultJson(const DiffResult& r, const CompareThresholds& t,
                           const std::string& refPath, const std::string& newPath);

// CIEDE2000 between two colours given as stored (Gamma-space) sRGB values in 0..1.
double deltaE2000(const float a[3], const float b[3]);

}  // namespace toonkit
