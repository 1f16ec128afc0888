#include "toonkit/validate/plan.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "toonkit/export/backends.h"
#include "toonkit/export/templates.h"
#include "toonkit/image/compare.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/subprocess.h"
#include "toonkit/util/text.h"
#include "toonkit/validate/validate.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace toonkit {

namespace {

// Every renderer of the backend table, in its order.
std::vector<std::string> allRenderers() {
    std::vector<std::string> out;
    for (const auto& b : rendererBackends()) out.push_back(std::string(b.name));
    return out;
}

std::string hex64(uint64_t h) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out(16, '0');
    for (int i = 0; i < 16; ++i) out[i] = kHex[(h >> (60 - 4 * i)) & 15];
    return out;
}

// Content hash of a file; "missing" if it cannot be read (the case then fails, and is not cached).
std::string contentHash(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "missing";
    uint64_t h = 14695981039346656037ull;
    char buf[1 << 16];
    while (in) {
        in.read(buf, sizeof buf);
        for (std::streamsize i = 0; i < in.gcount(); ++i) {
            h ^= static_cast<uint8_t>(buf[i]);
            h *= 1099511628211ull;
        }
    }
    return hex64(h);
}

// An input file's identity for the cache: its content, and its modification time, so that a
// file a person touched counts as changed too (a rerun of its cases is cheap; a stale reuse is
// not).
std::string fileHash(const std::string& path) {
    std::error_code ec;
    auto mtime = fs::last_write_time(path, ec);
    std::string stamp = ec ? "" : " " + std::to_string(mtime.time_since_epoch().count());
    return contentHash(path) + stamp;
}

// The files a glTF scene references (buffers and images by relative URI), for the cache key.
std::vector<std::string> sceneReferences(const std::string& scenePath) {
    std::vector<std::string> out;
    json j;
    try {
        std::string text = readTextFile(scenePath);
        if (fileExtensionLower(scenePath) == ".glb") {
            // 12-byte header, then the JSON chunk: length, type "JSON", data.
            if (text.size() < 20) return out;
            uint32_t len = 0;
            std::memcpy(&len, text.data() + 12, 4);
            if (text.compare(16, 4, "JSON") != 0 || 20ull + len > text.size()) return out;
            j = json::parse(text.substr(20, len));
        } else {
            j = json::parse(text);
        }
    } catch (const std::exception&) {
        return out;  // unreadable: the case fails on its own, and the file's hash changes with it
    }
    const fs::path dir = fs::path(scenePath).parent_path();
    for (const char* kind : {"buffers", "images"}) {
        if (!j.contains(kind) || !j[kind].is_array()) continue;
        for (const auto& b : j[kind]) {
            if (!b.is_object() || !b.contains("uri") || !b["uri"].is_string()) continue;
            std::string uri = b["uri"].get<std::string>();
            if (uri.rfind("data:", 0) == 0 || !couldBeFilePath(uri)) continue;
            // Percent-decoding, as the loader does for file URIs.
            std::string decoded;
            for (size_t i = 0; i < uri.size(); ++i) {
                if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(uint8_t(uri[i + 1])) &&
                    std::isxdigit(uint8_t(uri[i + 2]))) {
                    decoded += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
                    i += 2;
                } else {
                    decoded += uri[i];
                }
            }
            out.push_back((dir / decoded).lexically_normal().string());
        }
    }
    return out;
}

std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

// Runs `program --version` once; its first non-empty output line, or "missing".
std::string programVersion(const std::string& program) {
    if (!programOnPath(program)) return "missing";
    TempFolder tmp("toonkit-version");
    ProcessResult r = runProcess({program, "--version"}, 60, tmp.file("log"));
    std::string text;
    try {
        text = readTextFile(tmp.file("log"));
    } catch (const Error&) {
    }
    std::string version;
    std::istringstream ss(text);
    for (std::string line; std::getline(ss, line);) {
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        version = line;
        break;
    }
    if (r.status == ProcessResult::Status::TimedOut) return "unknown (timed out)";
    return version.empty() ? "unknown" : version;
}

// ---- reading the plan -----------------------------------------------------------------

struct Reader {
    std::string file;
    [[noreturn]] void bad(const std::string& where, const std::string& what) const {
        fail(file, where + ": " + what);
    }

    std::string absPath(const std::string& where, const std::string& p) const {
        if (p.empty()) bad(where, "an empty path");
        if (!couldBeFilePath(p)) bad(where, "not a usable file path");
        return pathRelativeTo(fs::path(file).parent_path().string(), p);
    }
    std::string str(const json& v, const std::string& where) const {
        if (!v.is_string()) bad(where, "must be a string");
        return v.get<std::string>();
    }
    int size(const json& v, const std::string& where) const {
        if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > 16384)
            bad(where, "must be a whole number from 1 to 16384");
        return v.get<int>();
    }
    std::vector<std::string> renderers(const json& v, const std::string& where) const {
        if (!v.is_array() || v.empty()) bad(where, "must be a non-empty array of renderer names");
        std::vector<std::string> out;
        for (size_t i = 0; i < v.size(); ++i) {
            std::string r = str(v[i], where + "[" + std::to_string(i) + "]");
            if (!findRendererBackend(r))
                bad(where + "[" + std::to_string(i) + "]",
                    "unknown renderer '" + r + "' (known: " + rendererNameList() + ")");
            if (std::find(out.begin(), out.end(), r) == out.end()) out.push_back(r);
        }
        return out;
    }
    json thresholds(const json& v, const std::string& where) const {
        if (!v.is_object())
            bad(where, "must be an object: renderer name -> thresholds (see docs/diff.md)");
        for (auto it = v.begin(); it != v.end(); ++it) {
            if (it.key() == "blender" || it.key() == "pov") {
                if (!it->is_object())
                    bad(where + "." + it.key(), "must be an object of thresholds");
                // Checked now, so a bad key names the plan rather than a generated file.
                parseThresholds(it->dump(), file + ": " + where + "." + it.key());
            } else if (it.key() != "comment") {
                bad(where + "." + it.key(),
                    "thresholds are given for 'blender' or 'pov' (pairs with toonkit)");
            }
        }
        return v;
    }
    // A material entry: "FILE" (bound to every slot), or ["[NAME=]FILE", ...].
    void material(const json& v, const std::string& where, PlanCase& c) const {
        auto one = [&](const std::string& arg, const std::string& w, bool named) {
            std::string name, path = arg;
            size_t eq = arg.find('=');
            if (named && eq != std::string::npos && eq > 0) {
                name = arg.substr(0, eq);
                path = arg.substr(eq + 1);
            }
            std::string p = absPath(w, path);
            if (name.empty() && p.find('=') != std::string::npos)
                bad(w, "a material path with '=' in it must be given as NAME=FILE");
            c.materialFiles.push_back(p);
            c.materialArgs.push_back(name.empty() ? p : name + "=" + p);
        };
        if (v.is_string()) {
            one(v.get<std::string>(), where, false);
            c.materialLabel = v.get<std::string>();
        } else if (v.is_array()) {
            for (size_t i = 0; i < v.size(); ++i) {
                std::string a = str(v[i], where + "[" + std::to_string(i) + "]");
                one(a, where + "[" + std::to_string(i) + "]", true);
                c.materialLabel += (c.materialLabel.empty() ? "" : " ") + a;
            }
        } else {
            bad(where, "must be a material file, or an array of [NAME=]FILE bindings");
        }
    }
};

const std::set<std::string> kCommonKeys = {
    "renderers",       "width",  "height",    "thresholds", "thresholds_dir", "timeout",
    "light_intensity", "camera", "animation", "time",       "comment"};

// Options shared by the plan and its cases: `base` holds the plan's, `j` may override them.
void readCommon(const Reader& r, const json& j, const std::string& where, PlanCase& c) {
    std::string p = where.empty() ? "" : where + ".";
    if (j.contains("renderers")) c.renderers = r.renderers(j["renderers"], p + "renderers");
    if (j.contains("width")) c.width = r.size(j["width"], p + "width");
    if (j.contains("height")) c.height = r.size(j["height"], p + "height");
    if (j.contains("thresholds")) c.thresholds = r.thresholds(j["thresholds"], p + "thresholds");
    if (j.contains("thresholds_dir")) {
        c.thresholdsDirLabel = r.str(j["thresholds_dir"], p + "thresholds_dir");
        c.thresholdsDir = r.absPath(p + "thresholds_dir", c.thresholdsDirLabel);
    }
    if (j.contains("timeout")) {
        const json& t = j["timeout"];
        if (!t.is_number() || !(t.get<double>() > 0 && t.get<double>() <= 86400))
            r.bad(p + "timeout", "must be a number of seconds between 0 and 86400");
        c.timeoutSeconds = t.get<double>();
    }
    if (j.contains("camera")) {
        const json& v = j["camera"];
        if (v.is_number_integer() && v.get<int64_t>() >= 0)
            c.camera = std::to_string(v.get<int64_t>());
        else if (v.is_string() && !v.get<std::string>().empty())
            c.camera = v.get<std::string>();
        else
            r.bad(p + "camera", "must be a camera's name, its node's name, or its index");
    }
    if (j.contains("animation")) {
        const json& v = j["animation"];
        if (v.is_number_integer() && v.get<int64_t>() >= 0)
            c.animation = std::to_string(v.get<int64_t>());
        else if (v.is_string() && !v.get<std::string>().empty())
            c.animation = v.get<std::string>();
        else
            r.bad(p + "animation", "must be an animation's name or index");
    }
    if (j.contains("time")) {
        const json& t = j["time"];
        if (!t.is_number() || !std::isfinite(t.get<double>()))
            r.bad(p + "time", "must be a finite number of seconds");
        c.time = t.get<double>();
    }
    if (j.contains("light_intensity")) {
        const json& t = j["light_intensity"];
        if (!t.is_number() || !(t.get<double>() >= 0 && t.get<double>() <= 1e6))
            r.bad(p + "light_intensity", "must be a number between 0 and 1e6");
        c.lightIntensity = t.get<double>();
    }
}

std::string stem(const std::string& label) { return fileNameStem(fileStem(label), 24); }

void finishCase(PlanCase& c) {
    json d = {{"scene", c.sceneLabel},
              {"material", c.materialLabel},
              {"width", c.width},
              {"height", c.height},
              {"renderers", c.renderers},
              {"thresholds", c.thresholds},
              {"thresholds_dir", c.thresholdsDirLabel},
              {"light_intensity", c.lightIntensity ? json(*c.lightIntensity) : json()}};
    // Only when given, so the ids of plans without them stay as they were.
    if (!c.camera.empty()) d["camera"] = c.camera;
    if (!c.animation.empty()) d["animation"] = c.animation;
    if (c.time) d["time"] = *c.time;
    std::string rs;
    for (const auto& r : c.renderers) rs += r[0];
    std::string mat = c.materialArgs.empty() ? "defaults" : stem(c.materialFiles.front());
    if (c.materialArgs.size() > 1) mat += "_and_" + std::to_string(c.materialArgs.size() - 1);
    c.id = stem(c.scene) + "." + mat + "." + std::to_string(c.width) + "x" +
           std::to_string(c.height) + "." + rs + "-" + shortHash(d.dump());
}

}  // namespace

Plan loadPlan(const std::string& pathIn) {
    Plan plan;
    plan.path = fs::absolute(pathIn).lexically_normal().string();
    Reader r{pathIn};
    json j;
    try {
        j = json::parse(readTextFile(pathIn));
    } catch (const json::parse_error& e) {
        fail(pathIn, std::string("not valid JSON: ") + e.what());
    }
    r.file = plan.path;
    if (!j.is_object()) r.bad("the plan", "must be a JSON object (see schemas/plan.schema.json)");
    std::set<std::string> known = kCommonKeys;
    known.insert({"$schema", "scenes", "materials", "sizes", "cases", "shards", "cpus_per_task"});
    for (auto it = j.begin(); it != j.end(); ++it)
        if (!known.count(it.key()))
            r.bad(it.key(),
                  "unknown key (known: scenes, materials, renderers, width, height, sizes, "
                  "thresholds, thresholds_dir, timeout, light_intensity, camera, animation, time, "
                  "cases, shards, "
                  "cpus_per_task)");
    PlanCase base;
    base.renderers = allRenderers();
    readCommon(r, j, "", base);
    if (j.contains("shards")) {
        if (!j["shards"].is_number_integer() || j["shards"].get<int64_t>() < 1 ||
            j["shards"].get<int64_t>() > 10000)
            r.bad("shards", "must be a whole number from 1 to 10000");
        plan.shards = j["shards"].get<int>();
    }
    if (j.contains("cpus_per_task")) {
        if (!j["cpus_per_task"].is_number_integer() || j["cpus_per_task"].get<int64_t>() < 1 ||
            j["cpus_per_task"].get<int64_t>() > 1024)
            r.bad("cpus_per_task", "must be a whole number from 1 to 1024");
        plan.cpusPerTask = j["cpus_per_task"].get<int>();
    }
    if (!j.contains("scenes") && !j.contains("cases"))
        r.bad("the plan", "has neither 'scenes' nor 'cases': nothing to validate");
    if (j.contains("materials") && !j.contains("scenes"))
        r.bad("materials", "is used with 'scenes' (each case of 'cases' has its own)");
    if (j.contains("sizes") && !j.contains("scenes")) r.bad("sizes", "is used with 'scenes'");

    if (j.contains("scenes")) {
        const json& scenes = j["scenes"];
        if (!scenes.is_array() || scenes.empty())
            r.bad("scenes", "must be a non-empty array of scene files");
        std::vector<std::pair<int, int>> sizes = {{base.width, base.height}};
        if (j.contains("sizes")) {
            const json& s = j["sizes"];
            if (!s.is_array() || s.empty()) r.bad("sizes", "must be a non-empty array of [W, H]");
            sizes.clear();
            for (size_t i = 0; i < s.size(); ++i) {
                std::string w = "sizes[" + std::to_string(i) + "]";
                if (!s[i].is_array() || s[i].size() != 2) r.bad(w, "must be [W, H]");
                sizes.push_back({r.size(s[i][0], w + "[0]"), r.size(s[i][1], w + "[1]")});
            }
        }
        json materials = json::array({nullptr});
        if (j.contains("materials")) {
            materials = j["materials"];
            if (!materials.is_array() || materials.empty())
                r.bad("materials", "must be a non-empty array");
        }
        for (size_t si = 0; si < scenes.size(); ++si)
            for (size_t mi = 0; mi < materials.size(); ++mi)
                for (const auto& [w, h] : sizes) {
                    PlanCase c = base;
                    std::string sw = "scenes[" + std::to_string(si) + "]";
                    c.sceneLabel = r.str(scenes[si], sw);
                    c.scene = r.absPath(sw, c.sceneLabel);
                    if (!materials[mi].is_null())
                        r.material(materials[mi], "materials[" + std::to_string(mi) + "]", c);
                    c.width = w;
                    c.height = h;
                    finishCase(c);
                    plan.cases.push_back(std::move(c));
                }
    }
    if (j.contains("cases")) {
        const json& cases = j["cases"];
        if (!cases.is_array() || cases.empty())
            r.bad("cases", "must be a non-empty array of cases");
        for (size_t i = 0; i < cases.size(); ++i) {
            std::string w = "cases[" + std::to_string(i) + "]";
            const json& cj = cases[i];
            if (!cj.is_object()) r.bad(w, "must be an object with at least 'scene'");
            for (auto it = cj.begin(); it != cj.end(); ++it)
                if (!kCommonKeys.count(it.key()) && it.key() != "scene" && it.key() != "material")
                    r.bad(w + "." + it.key(),
                          "unknown key (known: scene, material, renderers, width, height, "
                          "thresholds, "
                          "thresholds_dir, timeout, light_intensity, camera, animation, time)");
            if (!cj.contains("scene")) r.bad(w, "has no 'scene'");
            PlanCase c = base;
            c.sceneLabel = r.str(cj["scene"], w + ".scene");
            c.scene = r.absPath(w + ".scene", c.sceneLabel);
            if (cj.contains("material")) r.material(cj["material"], w + ".material", c);
            readCommon(r, cj, w, c);
            finishCase(c);
            plan.cases.push_back(std::move(c));
        }
    }
    std::map<std::string, size_t> seen;
    for (size_t i = 0; i < plan.cases.size(); ++i)
        if (!seen.emplace(plan.cases[i].id, i).second)
            r.bad("the plan", "case " + std::to_string(i) + " (" + plan.cases[i].id +
                                  ") is the same as case " +
                                  std::to_string(seen[plan.cases[i].id]));
    assignShards(plan, 1);
    return plan;
}

void assignShards(Plan& plan, int n) {
    for (size_t i = 0; i < plan.cases.size(); ++i)
        plan.cases[i].shard = static_cast<int>(i % static_cast<size_t>(n));
}

int verdictRank(const std::string& v) {
    if (v == "PASS") return 0;
    if (v == "WARNING") return 1;
    if (v == "NOT_RUN") return 2;
    return 3;
}
int verdictExitStatus(const std::string& v) { return verdictRank(v) <= 1 ? 0 : 1; }

std::string freshRunId() {
    static std::atomic<int> counter{0};
    auto now = std::chrono::system_clock::now().time_since_epoch();
    return std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(now).count()) +
           "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

std::string selfExecutable() {
    std::error_code ec;
    fs::path p = fs::read_symlink("/proc/self/exe", ec);
    if (ec) throw Error("cannot find toonkit's own executable (/proc/self/exe): " + ec.message());
    return p.string();
}

void writePlanRecord(const Plan& plan, const std::string& reportDir, const std::string& runId,
                     int shardCount) {
    json cases = json::array();
    for (const auto& c : plan.cases)
        cases.push_back({{"id", c.id},
                         {"scene", c.sceneLabel},
                         {"material", c.materialLabel},
                         {"width", c.width},
                         {"height", c.height},
                         {"renderers", c.renderers},
                         {"shard", c.shard}});
    json j = {{"plan", plan.path}, {"run", runId}, {"shards", shardCount}, {"cases", cases}};
    fs::create_directories(reportDir);
    writeTextFileAtomically((fs::path(reportDir) / "plan.json").string(),
                            j.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
}

namespace {

struct Environment {
    std::string toonkit, blender, pov;  // versions / hashes
};

// The cache key: everything that decides a case's images and verdict.
std::string caseKey(const PlanCase& c, const Environment& env) {
    json k;
    k["case"] = c.id;
    k["toonkit"] = env.toonkit;
    json files = json::object();
    files[c.scene] = fileHash(c.scene);
    for (const auto& ref : sceneReferences(c.scene)) files[ref] = fileHash(ref);
    for (const auto& m : c.materialFiles) files[m] = fileHash(m);
    if (!c.thresholdsDir.empty())
        for (const auto& r : c.renderers) {
            std::string t = (fs::path(c.thresholdsDir) / (r + ".json")).string();
            files[t] = fileHash(t);
        }
    k["files"] = files;
    k["args"] = c.materialArgs;
    for (const auto& r : c.renderers) {
        if (r == "blender") k["blender"] = env.blender;
        if (r == "pov") k["pov"] = env.pov;
    }
    return hex64(fnv1a64(k.dump())) + hex64(fnv1a64("toonkit cache key\n" + k.dump()));
}

// Case verdict from the case's report.json: the worst of its pairs; a renderer that did not
// render is a failure.
json caseFromReport(const json& rep, std::string& verdict, std::string& reason) {
    verdict = "PASS";
    json pairs = json::array();
    for (const auto& r : rep.value("renderers", json::array())) {
        std::string name = r.value("name", "");
        if (r.value("status", "") != "rendered") {
            verdict = "FAILURE";
            if (reason.empty())
                reason = name + " did not render: " + firstLine(r.value("failure", ""));
        }
        if (name == "toonkit") continue;
        std::string v = r.value("verdict", "FAILURE");
        if (verdictRank(v) > verdictRank(verdict)) verdict = v;
        json p = {{"renderer", name}, {"verdict", v}, {"image", r.value("image", "")}};
        if (r.contains("metrics")) {
            const json& m = r["metrics"];
            for (const char* key : {"mean_abs", "differing_percent", "max_region_bias"})
                if (m.contains(key)) p[key] = m[key];
        }
        if (v != "PASS" && reason.empty()) {
            std::string why;
            for (const auto& x : r.value("reasons", json::array()))
                if (x.is_string()) why += (why.empty() ? "" : "; ") + x.get<std::string>();
            reason = "toonkit vs " + name + ": " + v + (why.empty() ? "" : " (" + why + ")");
        }
        pairs.push_back(p);
    }
    return pairs;
}

// Materialises a case's thresholds: toonkit's built-in (or thresholds_dir's) with the plan's
// overrides, one <renderer>.json per external renderer.
std::string thresholdsFolder(const PlanCase& c, const fs::path& reportDir) {
    if (c.thresholds.is_null()) return c.thresholdsDir;
    fs::path dir =
        reportDir / "thresholds" / shortHash(c.thresholds.dump() + "\n" + c.thresholdsDir);
    fs::create_directories(dir);
    for (const auto& r : c.renderers) {
        if (r == "toonkit") continue;
        CompareThresholds t =
            c.thresholdsDir.empty()
                ? builtinThresholds(r)
                : loadThresholds((fs::path(c.thresholdsDir) / (r + ".json")).string());
        json j = json::parse(thresholdsJson(t));
        if (c.thresholds.contains(r))
            for (auto it = c.thresholds[r].begin(); it != c.thresholds[r].end(); ++it)
                j[it.key()] = it.value();
        writeTextFileAtomically((dir / (r + ".json")).string(), j.dump(2) + "\n");
    }
    return dir.string();
}

std::string fmtSeconds(double s) {
    char buf[32];
    if (s < 100)
        std::snprintf(buf, sizeof buf, "%.1f s", s);
    else
        std::snprintf(buf, sizeof buf, "%.0f min %02.0f s", std::floor(s / 60), std::fmod(s, 60));
    return buf;
}

}  // namespace

std::string runPlan(const Plan& plan, const PlanRunOptions& o,
                    const std::function<void(const std::string&)>& progress) {
    if (o.shardCount < 1 || o.shard < 0 || o.shard >= o.shardCount)
        usageError("--shard must be I/N with 0 <= I < N");
    const fs::path dir = fs::absolute(o.reportDir).lexically_normal();
    const std::string runId = o.runId.empty() ? freshRunId() : o.runId;
    Plan sharded = plan;
    assignShards(sharded, o.shardCount);
    writePlanRecord(sharded, dir.string(), runId, o.shardCount);
    std::vector<const PlanCase*> mine;
    for (const auto& c : sharded.cases)
        if (c.shard == o.shard) mine.push_back(&c);

    Environment env;
    env.toonkit = "toonkit " + contentHash(o.toonkitExecutable);
    bool anyBlender = false, anyPov = false;
    for (const PlanCase* c : mine)
        for (const auto& r : c->renderers) {
            anyBlender |= r == "blender";
            anyPov |= r == "pov";
        }
    if (anyBlender) env.blender = programVersion("blender");
    if (anyPov) env.pov = programVersion("povray");

    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    std::mutex mu;
    size_t done = 0, rendered = 0;
    double renderedSeconds = 0;
    std::string worst = "PASS";
    std::atomic<size_t> next{0};

    const int jobs =
        std::max(1, std::min<int>(o.jobs, static_cast<int>(std::max<size_t>(mine.size(), 1))));
    auto runOne = [&](const PlanCase& c) {
        const fs::path caseDir = dir / "cases" / c.id;
        const std::string key = caseKey(c, env);
        json record;
        bool reused = false;
        const fs::path recordPath = caseDir / "case.json";
        if (!o.force && fs::exists(recordPath)) {
            try {
                json old = json::parse(readTextFile(recordPath.string()));
                if (old.value("key", "") == key && old.value("cacheable", false)) {
                    record = old;
                    reused = true;
                }
            } catch (const std::exception&) {
            }
        }
        const auto t0 = Clock::now();
        if (!reused) {
            std::error_code ec;
            fs::remove_all(caseDir, ec);
            fs::create_directories(caseDir);
            std::vector<std::string> argv = {o.toonkitExecutable, "validate", c.scene};
            for (const auto& m : c.materialArgs) argv.insert(argv.end(), {"--material", m});
            std::string rs;
            for (const auto& r : c.renderers) rs += (rs.empty() ? "" : ",") + r;
            char timeout[32];
            std::snprintf(timeout, sizeof timeout, "%g", c.timeoutSeconds);
            argv.insert(argv.end(),
                        {"--width", std::to_string(c.width), "--height", std::to_string(c.height),
                         "--renderers", rs, "--report", caseDir.string(), "--timeout", timeout});
            std::string verdict, reason;
            try {
                std::string td = thresholdsFolder(c, dir);
                if (!td.empty()) argv.insert(argv.end(), {"--thresholds-dir", td});
            } catch (const Error& e) {
                verdict = "FAILURE";
                reason = e.what();
            }
            if (c.lightIntensity) {
                char li[32];
                std::snprintf(li, sizeof li, "%.9g", *c.lightIntensity);
                argv.insert(argv.end(), {"--light-intensity", li});
            }
            if (!c.camera.empty()) argv.insert(argv.end(), {"--camera", c.camera});
            if (!c.animation.empty()) argv.insert(argv.end(), {"--animation", c.animation});
            if (c.time) {
                char t[40];
                std::snprintf(t, sizeof t, "%.17g", *c.time);
                argv.insert(argv.end(), {"--time", t});
            }
            const std::string logPath = (caseDir / "log.txt").string();
            ProcessResult pr;
            if (verdict.empty())
                pr = runProcess(argv,
                                c.timeoutSeconds * static_cast<double>(c.renderers.size()) + 120,
                                logPath);
            json pairs = json::array();
            bool cacheable = false;
            const fs::path reportPath = caseDir / "report.json";
            if (!verdict.empty()) {
            } else if (fs::exists(reportPath) && (pr.status == ProcessResult::Status::Ok ||
                                                  pr.status == ProcessResult::Status::Failed)) {
                try {
                    json rep = json::parse(readTextFile(reportPath.string()));
                    pairs = caseFromReport(rep, verdict, reason);
                    cacheable = true;
                    for (const auto& r : rep.value("renderers", json::array()))
                        if (r.value("status", "") != "rendered")
                            cacheable = false;  // maybe the machine's fault: retry
                } catch (const std::exception& e) {
                    verdict = "FAILURE";
                    reason = std::string("unreadable report.json: ") + e.what();
                }
            } else {
                verdict = "FAILURE";
                // The child's own one-line error ("toonkit validate: FILE: what"), else how it
                // ended.
                std::string log, line;
                try {
                    log = readTextFile(logPath);
                } catch (const Error&) {
                }
                std::istringstream ss(log);
                for (std::string l; std::getline(ss, l);)
                    if (l.rfind("toonkit validate: ", 0) == 0 &&
                        l.find("Run 'toonkit") == std::string::npos)
                        line = l;
                reason = "could not render: " +
                         (line.empty() ? pr.describe("toonkit validate") : line.substr(18));
            }
            record = {{"id", c.id},
                      {"key", key},
                      {"verdict", verdict},
                      {"reason", reason},
                      {"pairs", pairs},
                      {"cacheable", cacheable},
                      {"seconds", std::chrono::duration<double>(Clock::now() - t0).count()},
                      {"exit_code", pr.exitCode}};
        }
        record["run"] = runId;
        record["reused"] = reused;
        record["scene"] = c.sceneLabel;
        record["material"] = c.materialLabel;
        writeTextFileAtomically(recordPath.string(),
                                record.dump(2, ' ', false, json::error_handler_t::replace) + "\n");

        std::lock_guard<std::mutex> lock(mu);
        ++done;
        std::string v = record.value("verdict", "FAILURE");
        if (verdictRank(v) > verdictRank(worst)) worst = v;
        double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
        // The estimate counts rendered cases only: reused ones take no time and say nothing of the
        // rest.
        if (!reused) {
            ++rendered;
            renderedSeconds += record.value("seconds", 0.0);
        }
        double eta = rendered ? renderedSeconds / static_cast<double>(rendered) *
                                    static_cast<double>(mine.size() - done) / jobs
                              : -1;
        std::string line =
            "[" + std::to_string(done) + "/" + std::to_string(mine.size()) + "] " + v + " " + c.id +
            (reused ? " (reused)" : " (" + fmtSeconds(record.value("seconds", 0.0)) + ")") +
            ", elapsed " + fmtSeconds(elapsed) +
            (done < mine.size() && eta >= 0 ? ", ETA " + fmtSeconds(eta) : "");
        std::string reason = record.value("reason", "");
        if (v != "PASS" && !reason.empty()) line += ": " + firstLine(reason).substr(0, 300);
        progress(line);
    };

    std::vector<std::thread> workers;
    std::exception_ptr error;
    for (int w = 0; w < jobs; ++w)
        workers.emplace_back([&] {
            for (size_t i; (i = next++) < mine.size();) {
                try {
                    runOne(*mine[i]);
                } catch (...) {
                    std::lock_guard<std::mutex> lock(mu);
                    if (!error) error = std::current_exception();
                    next = mine.size();
                }
            }
        });
    for (auto& t : workers) t.join();
    if (error) std::rethrow_exception(error);

    json shardRecord = {{"shard", o.shard},
                        {"of", o.shardCount},
                        {"run", runId},
                        {"verdict", worst},
                        {"cases", mine.size()},
                        {"seconds", std::chrono::duration<double>(Clock::now() - start).count()}};
    fs::create_directories(dir / "shards");
    writeTextFileAtomically(
        (dir / "shards" /
         (std::to_string(o.shard) + "-of-" + std::to_string(o.shardCount) + ".json"))
            .string(),
        shardRecord.dump(2) + "\n");
    return worst;
}

}  // namespace toonkit
