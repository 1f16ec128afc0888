#include "toonkit/validate/validate.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "toonkit/export/backends.h"
#include "toonkit/image/image.h"
#include "toonkit/raster/renderer.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/subprocess.h"
#include "toonkit/util/text.h"
#include "toonkit/validate/report_html.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace toonkit {

namespace {

std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

std::vector<RegionStat> regionStats(const Image& ref, const Image& cand,
                                    const std::vector<uint32_t>& labels,
                                    const std::vector<std::string>& materialNames) {
    struct Acc {
        uint64_t n = 0;
        double sumDE = 0, maxDE = 0, sumRef[3] = {0, 0, 0}, sumCand[3] = {0, 0, 0};
    };
    std::map<uint32_t, Acc> acc;
    for (size_t i = 0; i < labels.size(); ++i) {
        if (!labels[i]) continue;
        Acc& a = acc[labels[i]];
        const float* r = &ref.rgba[i * 4];
        const float* c = &cand.rgba[i * 4];
        double de = deltaE2000(r, c);
        ++a.n;
        a.sumDE += de;
        a.maxDE = std::max(a.maxDE, de);
        for (int k = 0; k < 3; ++k) {
            a.sumRef[k] += r[k];
            a.sumCand[k] += c[k];
        }
    }
    std::vector<RegionStat> out;
    for (const auto& [label, a] : acc) {
        RegionStat st;
        const int slot = labelSlot(label);
        st.material =
            slot >= 0 && slot < static_cast<int>(materialNames.size()) ? materialNames[slot] : "?";
        st.band = toString(labelBand(label));
        st.pixels = a.n;
        st.meanDeltaE = a.sumDE / a.n;
        st.maxDeltaE = a.maxDE;
        float mr[3], mc[3];
        for (int k = 0; k < 3; ++k) {
            mr[k] = static_cast<float>(a.sumRef[k] / a.n);
            mc[k] = static_cast<float>(a.sumCand[k] / a.n);
            st.meanSigned[k] = (mc[k] - mr[k]) * 255.0;
        }
        st.deltaEOfMeans = deltaE2000(mr, mc);
        out.push_back(st);
    }
    return out;
}

// A reproduce command: every word shell-quoted, so a path or name in it stays one word of data.
// A scene path that begins with '-' gets "./" so it is not read as an option.
std::string toonkitCommand(const ValidateConfig& c, std::vector<std::string> words,
                           const std::string& output) {
    std::string scene = c.scenePath.rfind('-', 0) == 0 ? "./" + c.scenePath : c.scenePath;
    words.insert(words.begin(), c.toonkitExecutable);
    words.push_back(scene);
    for (const auto& m : c.materialArgs) words.insert(words.end(), {"--material", m});
    words.insert(words.end(), c.poseArgs.begin(), c.poseArgs.end());
    words.insert(words.end(), {"--width", std::to_string(c.width), "--height",
                               std::to_string(c.height), "-o", output});
    return shellQuote(words);
}

}  // namespace

bool RendererResult::passed() const {
    if (!ran) return false;
    return !diff || diff->verdict != Verdict::Failure;
}

bool ValidateReport::passed() const {
    for (const auto& r : results)
        if (!r.passed()) return false;
    return !results.empty();
}

ValidateReport runValidation(const ValidateConfig& cfg, const Scene& scene,
                             const std::vector<Material>& materials,
                             const std::function<void(const std::string&)>& progress) {
    ValidateReport report;
    report.config = cfg;
    // The table names the glTF materials (the slots), not the files bound to them.
    for (size_t i = 0; i < materials.size(); ++i)
        report.materialNames.push_back(i < scene.materialSlots.size() &&
                                               !scene.materialSlots[i].name.empty()
                                           ? scene.materialSlots[i].name
                                           : materials[i].name);
    fs::create_directories(cfg.reportDir);
    const fs::path dir = fs::absolute(cfg.reportDir);
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    auto elapsed = [&] {
        return fmt("%.1f s", std::chrono::duration<double>(Clock::now() - start).count());
    };

    // toonkit first: every other render is held against it.
    RendererResult tk;
    tk.name = rendererBackends().front().name;
    tk.reference = true;
    tk.image = "toonkit.png";
    tk.commands = {toonkitCommand(cfg, {"render"}, (dir / tk.image).string())};
    progress("[" + elapsed() + "] toonkit: rendering " + std::to_string(cfg.width) + "x" +
             std::to_string(cfg.height));
    std::vector<uint32_t> labels;
    std::vector<uint8_t> untexturedPixels;
    Image reference;
    {
        auto t = Clock::now();
        ThreadPool pool;
        Renderer renderer(pool);
        RenderOptions ro;
        ro.width = cfg.width;
        ro.height = cfg.height;
        ro.labels = &labels;
        reference = renderer.render(scene, materials, ro);
        writeImage((dir / tk.image).string(), reference);
        // Compared as stored (8-bit), like the other renderers' files.
        reference = readImage((dir / tk.image).string());
        tk.seconds = std::chrono::duration<double>(Clock::now() - t).count();
        // Flat regions are judged on untextured materials and on outlines (never textured).
        untexturedPixels.resize(labels.size());
        for (size_t i = 0; i < labels.size(); ++i) {
            const int slot = labelSlot(labels[i]);
            const bool textured = slot >= 0 && slot < static_cast<int>(materials.size()) &&
                                  materials[slot].mainTex &&
                                  labelBand(labels[i]) != ToonBand::Outline;
            untexturedPixels[i] = !textured;
        }
        tk.ran = true;
    }
    progress("[" + elapsed() + "] toonkit: done in " + fmt("%.2f s", tk.seconds));
    report.results.push_back(tk);

    for (const auto& name : cfg.renderers) {
        const RendererBackend* backend = findRendererBackend(name);
        if (!backend)
            throw Error("unknown renderer '" + name + "' (known: " + rendererNameList() + ")",
                        ErrorKind::Usage);
        if (!backend->exports()) continue;  // toonkit itself, the reference, rendered above
        RendererResult r;
        r.name = name;
        r.image = name + ".png";
        r.thresholds =
            cfg.thresholdsDir.empty()
                ? builtinThresholds(name)
                : loadThresholds((fs::path(cfg.thresholdsDir) / (name + ".json")).string());
        const fs::path sub = dir / name;
        fs::create_directories(sub);
        progress("[" + elapsed() + "] " + name + ": exporting and rendering (timeout " +
                 fmt("%.0f s", cfg.timeoutSeconds) + ")");
        try {
            const std::string path =
                (sub / ("scene" + std::string(backend->exportExtension))).string();
            const std::string image = (dir / r.image).string();
            backend->writeExport(path, scene, materials,
                                 ExportSettings{cfg.width, cfg.height, std::nullopt});
            r.commands = {
                toonkitCommand(cfg, {"export", name}, path),
                shellCommandLine(backend->renderCommand(path, image, cfg.width, cfg.height))};
            ExternalRender er =
                renderExport(*backend, path, image, cfg.width, cfg.height, cfg.timeoutSeconds);
            r.seconds = er.seconds;
            r.ran = true;
        } catch (const Error& e) {
            if (e.kind() == ErrorKind::Usage) throw;
            r.failure = e.what();
        }
        if (r.ran) {
            Image img = readImage((dir / r.image).string());
            if (img.width != reference.width || img.height != reference.height) {
                r.ran = false;
                r.failure = name + " wrote a " + std::to_string(img.width) + "x" +
                            std::to_string(img.height) + " image, not " +
                            std::to_string(reference.width) + "x" +
                            std::to_string(reference.height);
            } else {
                DiffResult d = compareImages(reference, img, r.thresholds, &untexturedPixels);
                writeImage((dir / (name + "_diff.png")).string(), d.diffImage);
                writeImage((dir / (name + "_heatmap.png")).string(), d.heatMap);
                writeImage((dir / (name + "_mask.png")).string(), d.mask);
                r.regions = regionStats(reference, img, labels, report.materialNames);
                r.diff = std::move(d);
            }
        }
        std::string line = "[" + elapsed() + "] " + name + ": ";
        if (!r.ran)
            line += "FAILED: " + r.failure.substr(0, r.failure.find('\n'));
        else
            line += std::string(toString(r.diff->verdict)) + " (rendered in " +
                    fmt("%.1f s", r.seconds) + ", mean " + fmt("%.3f/255", r.diff->meanAbs) +
                    ", differing " + fmt("%.3f%%", r.diff->differingPercent) + ")";
        progress(line);
        report.results.push_back(std::move(r));
    }
    return report;
}

namespace {

json reportJson(const ValidateReport& rep) {
    json j;
    j["scene"] = rep.config.scenePath;
    j["materials"] = rep.config.materialArgs;
    j["width"] = rep.config.width;
    j["height"] = rep.config.height;
    j["verdict"] = rep.passed() ? "PASS" : "FAILURE";
    j["renderers"] = json::array();
    for (const auto& r : rep.results) {
        json e;
        e["name"] = r.name;
        e["status"] = r.ran ? "rendered" : "failed";
        if (!r.ran) e["failure"] = r.failure;
        e["seconds"] = r.seconds;
        e["image"] = r.image;
        e["commands"] = r.commands;
        if (!r.reference) {
            e["pair"] = "toonkit-vs-" + r.name;
            e["verdict"] = !r.ran ? "FAILURE" : toString(r.diff->verdict);
            e["thresholds"] = json::parse(thresholdsJson(r.thresholds));
            if (r.diff) {
                json d = json::parse(diffResultJson(*r.diff, r.thresholds, "toonkit.png", r.image));
                e["metrics"] = d["metrics"];
                e["reasons"] = d["reasons"];
                e["flat_regions"] = d["regions"];
                e["images"] = {{"diff", r.name + "_diff.png"},
                               {"heatmap", r.name + "_heatmap.png"},
                               {"mask", r.name + "_mask.png"}};
                json regs = json::array();
                for (const auto& g : r.regions)
                    regs.push_back(
                        {{"material", g.material},
                         {"band", g.band},
                         {"pixels", g.pixels},
                         {"mean_delta_e2000", g.meanDeltaE},
                         {"max_delta_e2000", g.maxDeltaE},
                         {"delta_e2000_of_means", g.deltaEOfMeans},
                         {"mean_signed_255", {g.meanSigned[0], g.meanSigned[1], g.meanSigned[2]}}});
                e["material_bands"] = regs;
            }
        }
        j["renderers"].push_back(e);
    }
    return j;
}

std::string countOf(uint64_t n, const char* one, const char* many) {
    return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string reportHtml(const ValidateReport& rep) {
    std::ostringstream h;
    std::string verdict = rep.passed() ? "PASS" : "FAILURE";
    h << "<h1>toonkit validate <span class=\"verdict " << verdict << "\">" << verdict
      << "</span></h1>\n"
      << "<div>Scene <code>" << htmlText(rep.config.scenePath) << "</code>, " << rep.config.width
      << "×" << rep.config.height << "; materials: " << htmlText([&] {
             std::string s;
             for (const auto& n : rep.materialNames) s += (s.empty() ? "" : ", ") + n;
             return s;
         }())
      << "</div>\n";
    // Failures first.
    std::vector<const RendererResult*> order;
    for (const auto& r : rep.results)
        if (!r.reference && !r.passed()) order.push_back(&r);
    for (const auto& r : rep.results)
        if (!r.reference && r.passed()) order.push_back(&r);
    h << "<div class=\"card\"><table><tr><th>pair</th><th>verdict</th><th>mean |Δ| "
         "(1/255)</th><th>differing pixels</th>"
      << "<th>largest region bias</th><th>max ΔE2000 of a band</th><th>render time</th></tr>\n";
    for (const RendererResult* r : order) {
        std::string v = !r->ran ? "FAILURE" : toString(r->diff->verdict);
        h << "<tr><td><a href=\"#" << r->name << "\">toonkit vs " << r->name
          << "</a></td><td><span class=\"verdict " << v << "\">" << v << "</span></td>";
        if (r->diff) {
            double maxBand = 0;
            for (const auto& g : r->regions) maxBand = std::max(maxBand, g.deltaEOfMeans);
            h << "<td>" << fmt("%.3f", r->diff->meanAbs) << " (≤ "
              << fmt("%.2f", r->thresholds.failMeanAbs) << ")</td><td>"
              << fmt("%.3f%%", r->diff->differingPercent) << " (≤ "
              << fmt("%.2f%%", r->thresholds.failDifferingPercent) << ")</td><td>"
              << fmt("%.3f", r->diff->maxRegionBias) << " (≤ "
              << fmt("%.2f", r->thresholds.failRegionBias) << ")</td><td>" << fmt("%.3f", maxBand)
              << "</td><td>" << fmt("%.1f s", r->seconds) << "</td>";
        } else {
            h << "<td colspan=5 class=\"bad\">"
              << htmlText(r->failure.substr(0, r->failure.find('\n'))) << "</td>";
        }
        h << "</tr>\n";
    }
    h << "</table></div>\n";

    for (const RendererResult* r : order) {
        std::string v = !r->ran ? "FAILURE" : toString(r->diff->verdict);
        h << "<div class=\"card\" id=\"" << r->name << "\"><h2>toonkit vs " << r->name
          << " <span class=\"verdict " << v << "\">" << v << "</span></h2>\n";
        if (!r->ran) {
            h << "<p class=\"bad\">" << r->name << " did not render:</p><pre>"
              << htmlText(r->failure) << "</pre>\n";
        } else {
            for (const auto& reason : r->diff->reasons)
                h << "<div>" << htmlText(reason) << "</div>\n";
            h << "<div class=\"imgs\">\n<figure><div class=\"cmp\"><img src=\"toonkit.png\" "
                 "alt=\"toonkit\"><img class=\"top\" src=\""
              << r->image << "\" alt=\"" << r->name
              << "\"><input type=\"range\" min=\"0\" max=\"100\" value=\"50\" "
                 "aria-label=\"slider\" "
                 "oninput=\"this.parentNode.style.setProperty('--pos',this.value+'%')\"></div>"
              << "<figcaption>left of the slider: toonkit, right: " << r->name
              << "</figcaption></figure>\n"
              << "<figure><img src=\"" << r->image << "\"><figcaption>" << r->name
              << "</figcaption></figure>\n"
              << "<figure><img src=\"" << r->name
              << "_diff.png\"><figcaption>|difference| × 8</figcaption></figure>\n"
              << "<figure><img src=\"" << r->name
              << "_heatmap.png\"><figcaption>heat map after the ±" << r->thresholds.shiftRadius
              << " px position tolerance:<br>blue→yellow→red up to " << r->thresholds.pixelThreshold
              << "/255, magenta over it</figcaption></figure>\n"
              << "<figure><img src=\"" << r->name
              << "_mask.png\"><figcaption>mask: red = passed only thanks to the position "
              << "tolerance<br>(a pixel of silhouette or band border), grey = flat regions judged "
                 "by their mean</figcaption></figure>\n"
              << "</div>\n";
            h << "<p>What was masked and why: a pixel that differs by more than "
              << r->thresholds.pixelThreshold
              << "/255 is forgiven only if the other image has its colour within ±"
              << r->thresholds.shiftRadius
              << " px (red in the mask): two correct renderers place silhouettes and toon-band "
                 "borders a pixel apart. "
              << countOf(r->diff->rawOverThreshold - r->diff->differingPixels, "pixel was",
                         "pixels were")
              << " forgiven that way, " << countOf(r->diff->differingPixels, "was", "were")
              << " not. Colour errors are not masked: each flat region of toonkit's image ("
              << r->diff->regions.size() << " of at least " << r->thresholds.minRegionPixels
              << " pixels) is judged by its mean difference.</p>\n";
            h << "<h3>Per material and toon "
                 "band</h3><table><tr><th>material</th><th>band</th><th>pixels</th><th>mean "
                 "ΔE2000</th>"
              << "<th>ΔE2000 of the means</th><th>max ΔE2000</th><th>mean Δ R,G,B "
                 "(1/255)</th></tr>\n";
            for (const auto& g : r->regions)
                h << "<tr><td>" << htmlText(g.material) << "</td><td>" << g.band << "</td><td>"
                  << g.pixels << "</td><td>" << fmt("%.3f", g.meanDeltaE) << "</td><td>"
                  << fmt("%.3f", g.deltaEOfMeans) << "</td><td>" << fmt("%.2f", g.maxDeltaE)
                  << "</td><td>" << fmt("%+.2f", g.meanSigned[0]) << ", "
                  << fmt("%+.2f", g.meanSigned[1]) << ", " << fmt("%+.2f", g.meanSigned[2])
                  << "</td></tr>\n";
            h << "</table>\n";
        }
        h << "<h3>Reproduce</h3><pre>";
        for (const auto& c : r->commands) h << htmlText(c) << "\n";
        h << "</pre></div>\n";
    }
    const RendererResult& tk = rep.results.front();
    h << "<div class=\"card\"><h2>toonkit</h2><img src=\"toonkit.png\"><p>rendered in "
      << fmt("%.2f s", tk.seconds) << "</p><pre>" << htmlText(tk.commands.front())
      << "</pre></div>\n";
    return fillReportTemplate("validate.html", "toonkit validate: " + rep.config.scenePath,
                              h.str());
}

}  // namespace

void writeValidateReport(const ValidateReport& rep) {
    const fs::path dir = rep.config.reportDir;
    writeTextFileAtomically(
        (dir / "report.json").string(),
        reportJson(rep).dump(2, ' ', false, json::error_handler_t::replace) + "\n");
    writeTextFileAtomically((dir / "index.html").string(), reportHtml(rep));
}

}  // namespace toonkit
