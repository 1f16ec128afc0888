#include "toonkit/image/compare.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

using nlohmann::json;

const char* toString(Verdict v) {
    switch (v) {
        case Verdict::Pass:
            return "PASS";
        case Verdict::Warning:
            return "WARNING";
        case Verdict::Failure:
            return "FAILURE";
    }
    return "FAILURE";
}

namespace {

struct Key {
    const char* name;
    double CompareThresholds::*d;
    int CompareThresholds::*i;
};
const Key kKeys[] = {
    {"pixel_threshold", &CompareThresholds::pixelThreshold, nullptr},
    {"shift_radius", nullptr, &CompareThresholds::shiftRadius},
    {"warn_differing_percent", &CompareThresholds::warnDifferingPercent, nullptr},
    {"fail_differing_percent", &CompareThresholds::failDifferingPercent, nullptr},
    {"warn_mean_abs", &CompareThresholds::warnMeanAbs, nullptr},
    {"fail_mean_abs", &CompareThresholds::failMeanAbs, nullptr},
    {"warn_region_bias", &CompareThresholds::warnRegionBias, nullptr},
    {"fail_region_bias", &CompareThresholds::failRegionBias, nullptr},
    {"flat_tolerance", &CompareThresholds::flatTolerance, nullptr},
    {"min_region_pixels", nullptr, &CompareThresholds::minRegionPixels},
};

inline double srgbToLinear(double c) {
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

void toLab(const float rgb[3], double lab[3]) {
    double r = srgbToLinear(rgb[0]), g = srgbToLinear(rgb[1]), b = srgbToLinear(rgb[2]);
    double X = (0.4124564 * r + 0.3575761 * g + 0.1804375 * b) / 0.95047;
    double Y = (0.2126729 * r + 0.7151522 * g + 0.0721750 * b);
    double Z = (0.0193339 * r + 0.1191920 * g + 0.9503041 * b) / 1.08883;
    auto f = [](double t) {
        return t > 216.0 / 24389 ? std::cbrt(t) : (24389.0 / 27 * t + 16) / 116;
    };
    double fx = f(X), fy = f(Y), fz = f(Z);
    lab[0] = 116 * fy - 16;
    lab[1] = 500 * (fx - fy);
    lab[2] = 200 * (fy - fz);
}

}  // namespace

double deltaE2000(const float a[3], const float b[3]) {
    // Sharma, Wu, Dalal (2005), "The CIEDE2000 color-difference formula".
    double l1[3], l2[3];
    toLab(a, l1);
    toLab(b, l2);
    const double pi = 3.14159265358979323846;
    double C1 = std::hypot(l1[1], l1[2]), C2 = std::hypot(l2[1], l2[2]);
    double Cm = (C1 + C2) / 2;
    double G = 0.5 * (1 - std::sqrt(std::pow(Cm, 7) / (std::pow(Cm, 7) + std::pow(25.0, 7))));
    double a1 = (1 + G) * l1[1], a2 = (1 + G) * l2[1];
    double C1p = std::hypot(a1, l1[2]), C2p = std::hypot(a2, l2[2]);
    auto hue = [&](double bb, double aa) {
        if (bb == 0 && aa == 0) return 0.0;
        double h = std::atan2(bb, aa) * 180 / pi;
        return h < 0 ? h + 360 : h;
    };
    double h1 = hue(l1[2], a1), h2 = hue(l2[2], a2);
    double dL = l2[0] - l1[0], dC = C2p - C1p;
    double dh = 0;
    if (C1p * C2p != 0) {
        dh = h2 - h1;
        if (dh > 180)
            dh -= 360;
        else if (dh < -180)
            dh += 360;
    }
    double dH = 2 * std::sqrt(C1p * C2p) * std::sin(dh / 2 * pi / 180);
    double Lm = (l1[0] + l2[0]) / 2, Cmp = (C1p + C2p) / 2;
    double hm = h1 + h2;
    if (C1p * C2p != 0) {
        if (std::abs(h1 - h2) <= 180)
            hm = (h1 + h2) / 2;
        else
            hm = (h1 + h2 < 360) ? (h1 + h2 + 360) / 2 : (h1 + h2 - 360) / 2;
    }
    double T = 1 - 0.17 * std::cos((hm - 30) * pi / 180) + 0.24 * std::cos(2 * hm * pi / 180) +
               0.32 * std::cos((3 * hm + 6) * pi / 180) - 0.20 * std::cos((4 * hm - 63) * pi / 180);
    double dTheta = 30 * std::exp(-std::pow((hm - 275) / 25, 2));
    double Rc = 2 * std::sqrt(std::pow(Cmp, 7) / (std::pow(Cmp, 7) + std::pow(25.0, 7)));
    double Sl = 1 + 0.015 * std::pow(Lm - 50, 2) / std::sqrt(20 + std::pow(Lm - 50, 2));
    double Sc = 1 + 0.045 * Cmp, Sh = 1 + 0.015 * Cmp * T;
    double Rt = -std::sin(2 * dTheta * pi / 180) * Rc;
    return std::sqrt(std::pow(dL / Sl, 2) + std::pow(dC / Sc, 2) + std::pow(dH / Sh, 2) +
                     Rt * (dC / Sc) * (dH / Sh));
}

CompareThresholds loadThresholds(const std::string& path) {
    return parseThresholds(readTextFile(path), path);
}

CompareThresholds parseThresholds(const std::string& text, const std::string& path) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        fail(path, std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) fail(path, "thresholds must be a JSON object");
    CompareThresholds t;
    t.name = fileStem(path);
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (it.key() == "name") {
            if (!it->is_string()) fail(path, "name must be a string");
            t.name = it->get<std::string>();
            continue;
        }
        if (it.key() == "comment" || it.key() == "calibration") continue;
        const Key* k = nullptr;
        for (const auto& kk : kKeys)
            if (it.key() == kk.name) k = &kk;
        if (!k) fail(path, "unknown threshold '" + it.key() + "'");
        if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < 0)
            fail(path, it.key() + " must be a non-negative number");
        if (k->d)
            t.*(k->d) = it->get<double>();
        else
            t.*(k->i) = it->get<int>();
    }
    if (t.shiftRadius > 8) fail(path, "shift_radius must be at most 8");
    return t;
}

std::string thresholdsJson(const CompareThresholds& t) {
    json j;
    j["name"] = t.name;
    for (const auto& k : kKeys) j[k.name] = k.d ? json(t.*(k.d)) : json(t.*(k.i));
    return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

DiffResult compareImages(const Image& ref, const Image& cand, const CompareThresholds& t,
                         const std::vector<uint8_t>* regionPixels) {
    if (ref.width != cand.width || ref.height != cand.height)
        throw Error("images differ in size: " + std::to_string(ref.width) + "x" +
                    std::to_string(ref.height) + " and " + std::to_string(cand.width) + "x" +
                    std::to_string(cand.height));
    DiffResult r;
    const int W = ref.width, H = ref.height;
    r.width = W;
    r.height = H;
    const size_t N = static_cast<size_t>(W) * H;
    auto px = [](const Image& im, int x, int y) { return im.at(x, y); };
    auto maxDiff = [](const float* a, const float* b) {
        return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])}) *
               255.0f;
    };

    r.diffImage = Image(W, H);
    r.heatMap = Image(W, H);
    r.mask = Image(W, H);
    std::vector<float> tolerant(N);
    double sumAbs = 0;
    const int R = t.shiftRadius;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float* a = px(ref, x, y);
            const float* b = px(cand, x, y);
            float raw = maxDiff(a, b);
            for (int c = 0; c < 3; ++c) {
                double d = std::abs(double(a[c]) - b[c]) * 255.0;
                sumAbs += d;
                r.maxAbs = std::max(r.maxAbs, d);
                r.diffImage.at(x, y)[c] = std::min(1.0f, std::abs(a[c] - b[c]) * 8.0f);
            }
            r.diffImage.at(x, y)[3] = 1;
            float tol = raw;
            if (raw > t.pixelThreshold) {
                ++r.rawOverThreshold;
                // The smallest difference to any pixel within the radius, both ways.
                float bestAB = raw, bestBA = raw;
                for (int dy = -R; dy <= R; ++dy)
                    for (int dx = -R; dx <= R; ++dx) {
                        int qx = std::clamp(x + dx, 0, W - 1), qy = std::clamp(y + dy, 0, H - 1);
                        bestAB = std::min(bestAB, maxDiff(b, px(ref, qx, qy)));
                        bestBA = std::min(bestBA, maxDiff(a, px(cand, qx, qy)));
                    }
                tol = std::max(bestAB, bestBA);
                if (tol <= t.pixelThreshold) {
                    float* m = r.mask.at(x, y);
                    m[0] = 1;  // tolerated by position: red in the mask
                }
            }
            tolerant[static_cast<size_t>(y) * W + x] = tol;
            if (tol > t.pixelThreshold) ++r.differingPixels;
            // Heat map: black below 1/255, then blue → yellow → red at the threshold and above.
            float s = std::clamp(tol / float(std::max(1.0, t.pixelThreshold)), 0.0f, 1.0f);
            float* h = r.heatMap.at(x, y);
            if (tol < 1) {
                h[0] = h[1] = h[2] = 0;
            } else if (s < 0.5f) {
                h[0] = s * 2;
                h[1] = s * 2;
                h[2] = 1 - s * 2;
            } else {
                h[0] = 1;
                h[1] = 2 - s * 2;
                h[2] = 0;
            }
            if (tol > t.pixelThreshold) h[0] = 1, h[1] = 0, h[2] = 1;  // magenta: fails
            h[3] = 1;
            r.mask.at(x, y)[3] = 1;
        }
    r.meanAbs = sumAbs / (3.0 * N);
    r.differingPercent = 100.0 * r.differingPixels / double(N);

    // Flat regions of the reference: connected pixels whose 3×3 neighbourhood is uniform.
    if (regionPixels && regionPixels->size() != N)
        throw Error("internal: region mask of " + std::to_string(regionPixels->size()) +
                    " pixels for " + std::to_string(N));
    std::vector<uint8_t> flat(N, 0);
    const float flatTol = static_cast<float>(t.flatTolerance);
    for (int y = 1; y + 1 < H; ++y)
        for (int x = 1; x + 1 < W; ++x) {
            const float* c = px(ref, x, y);
            bool ok = !regionPixels || (*regionPixels)[static_cast<size_t>(y) * W + x];
            for (int dy = -1; dy <= 1 && ok; ++dy)
                for (int dx = -1; dx <= 1 && ok; ++dx)
                    ok = maxDiff(c, px(ref, x + dx, y + dy)) <= flatTol;
            flat[static_cast<size_t>(y) * W + x] = ok;
            r.flatPixels += ok;
        }
    std::vector<int> label(N, -1);
    std::vector<size_t> stack;
    int next = 0;
    for (size_t start = 0; start < N; ++start) {
        if (!flat[start] || label[start] >= 0) continue;
        RegionDiff reg{};
        reg.x = static_cast<int>(start % W);
        reg.y = static_cast<int>(start / W);
        double sumSigned[3] = {0, 0, 0}, sumRef[3] = {0, 0, 0};
        stack.assign(1, start);
        label[start] = next;
        while (!stack.empty()) {
            size_t i = stack.back();
            stack.pop_back();
            int x = static_cast<int>(i % W), y = static_cast<int>(i / W);
            const float* a = &ref.rgba[i * 4];
            const float* b = &cand.rgba[i * 4];
            for (int c = 0; c < 3; ++c) {
                sumSigned[c] += (double(b[c]) - a[c]) * 255.0;
                sumRef[c] += a[c];
            }
            ++reg.pixels;
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4; ++k) {
                if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
                size_t j = static_cast<size_t>(ny[k]) * W + nx[k];
                if (!flat[j] || label[j] >= 0) continue;
                if (maxDiff(a, &ref.rgba[j * 4]) > flatTol) continue;
                label[j] = next;
                stack.push_back(j);
            }
        }
        ++next;
        if (reg.pixels < t.minRegionPixels) continue;
        float candMean[3];
        for (int c = 0; c < 3; ++c) {
            reg.meanSigned[c] = sumSigned[c] / reg.pixels;
            reg.refColor[c] = static_cast<float>(sumRef[c] / reg.pixels);
            candMean[c] = static_cast<float>(reg.refColor[c] + reg.meanSigned[c] / 255.0);
        }
        reg.deltaE2000 = deltaE2000(reg.refColor, candMean);
        double bias = std::max({std::abs(reg.meanSigned[0]), std::abs(reg.meanSigned[1]),
                                std::abs(reg.meanSigned[2])});
        r.maxRegionBias = std::max(r.maxRegionBias, bias);
        r.maxRegionDeltaE = std::max(r.maxRegionDeltaE, reg.deltaE2000);
        r.regions.push_back(reg);
    }
    for (size_t i = 0; i < N; ++i)
        if (label[i] >= 0 && r.mask.rgba[i * 4] == 0)
            r.mask.rgba[i * 4 + 0] = r.mask.rgba[i * 4 + 1] = r.mask.rgba[i * 4 + 2] = 0.35f;
    auto biasOf = [](const RegionDiff& g) {
        return std::max(
            {std::abs(g.meanSigned[0]), std::abs(g.meanSigned[1]), std::abs(g.meanSigned[2])});
    };
    std::sort(r.regions.begin(), r.regions.end(),
              [&](const RegionDiff& a, const RegionDiff& b) { return biasOf(a) > biasOf(b); });

    auto check = [&](double value, double warn, double failAt, const char* what) {
        char buf[200];
        if (value > failAt) {
            std::snprintf(buf, sizeof buf, "%s %.3f > %.3f", what, value, failAt);
            r.reasons.push_back(buf);
            r.verdict = Verdict::Failure;
        } else if (value > warn) {
            std::snprintf(buf, sizeof buf, "%s %.3f > warning level %.3f", what, value, warn);
            r.reasons.push_back(buf);
            if (r.verdict == Verdict::Pass) r.verdict = Verdict::Warning;
        }
    };
    check(r.differingPercent, t.warnDifferingPercent, t.failDifferingPercent,
          "differing pixels (%)");
    check(r.meanAbs, t.warnMeanAbs, t.failMeanAbs, "mean absolute difference (1/255)");
    check(r.maxRegionBias, t.warnRegionBias, t.failRegionBias, "largest region bias (1/255)");
    return r;
}

std::string diffResultJson(const DiffResult& r, const CompareThresholds& t,
                           const std::string& refPath, const std::string& newPath) {
    json j;
    j["reference"] = refPath;
    j["candidate"] = newPath;
    j["verdict"] = toString(r.verdict);
    j["reasons"] = r.reasons;
    j["width"] = r.width;
    j["height"] = r.height;
    j["metrics"] = {{"mean_abs", r.meanAbs},
                    {"max_abs", r.maxAbs},
                    {"differing_percent", r.differingPercent},
                    {"differing_pixels", r.differingPixels},
                    {"raw_over_threshold_pixels", r.rawOverThreshold},
                    {"max_region_bias", r.maxRegionBias},
                    {"max_region_delta_e2000", r.maxRegionDeltaE},
                    {"flat_pixels", r.flatPixels},
                    {"judged_regions", r.regions.size()}};
    j["thresholds"] = json::parse(thresholdsJson(t));
    json regs = json::array();
    for (size_t i = 0; i < r.regions.size() && i < 50; ++i) {
        const auto& g = r.regions[i];
        regs.push_back({{"pixels", g.pixels},
                        {"at", {g.x, g.y}},
                        {"reference_rgb", {g.refColor[0], g.refColor[1], g.refColor[2]}},
                        {"mean_signed", {g.meanSigned[0], g.meanSigned[1], g.meanSigned[2]}},
                        {"delta_e2000", g.deltaE2000}});
    }
    j["regions"] = regs;
    return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace toonkit
