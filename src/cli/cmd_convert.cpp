// toonkit convert: whole material libraries at once, to toonkit JSON, a Blender node
// library and a POV-Ray include.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "cli/common.h"
#include "toonkit/export/blender_exporter.h"
#include "toonkit/export/parameter_text.h"
#include "toonkit/export/pov_exporter.h"
#include "toonkit/export/templates.h"
#include "toonkit/material/io.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"

namespace fs = std::filesystem;

namespace toonkit::cli {

namespace {

struct ConvertArgs {
    std::vector<std::string> inputs;
    std::string to = "json,blender,pov";
    std::string out;
    bool keepGoing = false;
    bool flat = false;
};

// File names (json/<id>.json) and POV-Ray identifiers (HBToon_Mat_<id>) come from material
// names, which may be anything: ASCII letters, digits and '_' of at most kMaxIdBytes bytes.
constexpr size_t kMaxIdBytes = 100;

std::string materialId(const std::string& name) {
    std::string s = fileNameStem(name, kMaxIdBytes);
    if (std::isdigit(static_cast<unsigned char>(s[0]))) s = "M_" + s.substr(0, kMaxIdBytes - 2);
    return s;
}

// On a clash, the id keeps its first bytes and gets a hash of the source file and the whole
// name, so it does not depend on the order the files were found in.
std::string uniqueMaterialId(const std::string& id, const std::string& source,
                             const std::string& name, const std::map<std::string, int>& used) {
    std::string unique = id.substr(0, kMaxIdBytes - 9) + "_" + shortHash(source + '\n' + name);
    for (int n = 2; used.count(unique); ++n)
        unique = id.substr(0, kMaxIdBytes - 9) + "_" +
                 shortHash(source + '\n' + name + '\n' + std::to_string(n));
    return unique;
}

void progressBar(size_t done, size_t total, const std::string& what) {
    if (isatty(2)) {
        const int width = 30;
        int filled = total ? static_cast<int>(width * done / total) : width;
        std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] "
                  << done << "/" << total << " " << what.substr(0, 40)
                  << std::string(40 - std::min<size_t>(40, what.size()), ' ') << std::flush;
        if (done == total) std::cerr << "\n";
    } else if (done == total || (done * 10 / std::max<size_t>(total, 1)) !=
                                    ((done + 1) * 10 / std::max<size_t>(total, 1))) {
        // Without a terminal, a line every tenth of the batch.
        std::cerr << "toonkit convert: [" << done << "/" << total << "] " << what << "\n";
    }
}

// DIR/textures/: each texture file once, under its own name made plain (ASCII letters,
// digits, '_'), numbered on a clash. Returns source path → name in DIR/textures/.
std::map<std::string, std::string> textureNames(const std::vector<std::string>& sources) {
    std::map<std::string, std::string> names;
    std::set<std::string> taken;
    for (const auto& src : sources) {
        if (names.count(src)) continue;
        const fs::path p(src);
        const std::string stem = fileNameStem(p.stem().string(), kMaxIdBytes);
        std::string ext = fileExtensionLower(src);
        if (ext.size() > 8 ||
            ext.find_first_not_of(".abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos)
            ext = "";
        std::string name = stem + ext;
        for (int n = 2; taken.count(name); ++n) name = stem + "_" + std::to_string(n) + ext;
        taken.insert(name);
        names[src] = name;
    }
    return names;
}

}  // namespace

Command addConvertCommand(CLI::App& root) {
    auto a = std::make_shared<ConvertArgs>();
    CLI::App* app =
        root.add_subcommand("convert",
                            "Convert Unity .mat and toonkit .json materials (files or folders) to "
                            "toonkit JSON (DIR/json/),\n"
                            "a Blender library script (DIR/hbtoon_library.py) and a POV-Ray "
                            "include (DIR/hbtoon_materials.inc).\n"
                            "Textures (_MainTex) are copied into DIR/textures/ and referenced "
                            "from all three.\n"
                            "Exit status 0 only if nothing was refused, or with --keep-going.");
    app->add_option("INPUT", a->inputs, ".mat/.json files or folders of them")->required();
    app->add_option("--to", a->to, "comma-separated: json,blender,pov")->capture_default_str();
    app->add_option("-o,--output", a->out, "output folder")->required();
    app->add_flag("--keep-going", a->keepGoing, "exit 0 even if some inputs were refused");
    app->add_flag("--flat", a->flat, "write JSON with the Unity property names as top-level keys");
    return {
        app, [a]() {
            std::set<std::string> formats;
            std::stringstream ss(a->to);
            for (std::string f; std::getline(ss, f, ',');) {
                if (f != "json" && f != "blender" && f != "pov")
                    usageError("--to: unknown format '" + f + "' (known: json, blender, pov)");
                formats.insert(f);
            }
            std::vector<std::string> files;
            for (const auto& in : a->inputs) {
                std::error_code ec;
                if (fs::is_directory(in, ec)) {
                    std::vector<std::string> found;
                    for (const auto& e : fs::recursive_directory_iterator(in)) {
                        std::string ext = fileExtensionLower(e.path().string());
                        if (e.is_regular_file() && (ext == ".mat" || ext == ".json"))
                            found.push_back(e.path().string());
                    }
                    std::sort(found.begin(), found.end());
                    if (found.empty()) fail(in, "the folder holds no .mat or .json files");
                    files.insert(files.end(), found.begin(), found.end());
                } else if (fs::exists(in, ec)) {
                    files.push_back(in);
                } else {
                    fail(in, "no such file or folder");
                }
            }

            struct Converted {
                Material material;
                std::string source, id;
            };
            std::vector<Converted> converted;
            std::vector<std::pair<std::string, std::string>> refused, warned, renamed;
            std::map<std::string, int> used;
            for (size_t i = 0; i < files.size(); ++i) {
                progressBar(i, files.size(), fs::path(files[i]).filename().string());
                Diagnostics diag;
                try {
                    for (auto& m : loadMaterialFile(files[i], diag)) {
                        std::string id = materialId(m.name);
                        if (used.count(id)) {
                            std::string unique = uniqueMaterialId(id, files[i], m.name, used);
                            renamed.push_back({files[i], commentText(m.name) + " is '" + unique +
                                                             "': '" + id + "' was taken"});
                            id = unique;
                        }
                        used[id] = 1;
                        converted.push_back({m, files[i], id});
                    }
                    for (const auto& e : diag.entries)
                        if (e.level == Diagnostics::Level::Warning)
                            warned.push_back({files[i], e.message});
                } catch (const Error& e) {
                    refused.push_back({files[i], e.what()});
                }
            }
            progressBar(files.size(), files.size(), "done");

            // Textures: a material whose texture file is not there is refused.
            std::vector<std::string> textureSources;
            for (auto it = converted.begin(); it != converted.end();) {
                const auto& tex = it->material.mainTex;
                std::error_code ec;
                if (tex && !fs::is_regular_file(tex->path, ec)) {
                    refused.push_back({it->source, tex->path +
                                                       ": no such texture file (the "
                                                       "texture of " +
                                                       tex->referencedBy + ")"});
                    it = converted.erase(it);
                    continue;
                }
                if (tex) textureSources.push_back(tex->path);
                ++it;
            }
            const auto textureName = textureNames(textureSources);

            std::error_code ec;
            if (!converted.empty()) {
                fs::create_directories(a->out, ec);
                if (ec) fail(a->out, "cannot create the output folder: " + ec.message());
            }
            const fs::path out(a->out);
            std::vector<std::string> written;
            if (!textureName.empty()) {
                fs::create_directories(out / "textures");
                for (const auto& [src, name] : textureName)
                    writeTextFileAtomically((out / "textures" / name).string(), readTextFile(src));
                written.push_back((out / "textures").string() + "/ (" +
                                  std::to_string(textureName.size()) + " textures)");
            }
            // The exporters get the copies; the JSON files refer to them relatively, so the
            // folder can move.
            for (auto& c : converted)
                if (c.material.mainTex)
                    c.material.mainTex->path =
                        (out / "textures" / textureName.at(c.material.mainTex->path)).string();
            if (formats.count("json") && !converted.empty()) {
                fs::create_directories(out / "json");
                for (const auto& c : converted) {
                    std::ostringstream j;
                    Material m = c.material;
                    if (m.mainTex)
                        m.mainTex->path =
                            "../textures/" + fs::path(m.mainTex->path).filename().string();
                    writeJsonMaterial(j, m, a->flat ? JsonLayout::Flat : JsonLayout::Nested);
                    writeTextFileAtomically((out / "json" / (c.id + ".json")).string(), j.str());
                }
                written.push_back((out / "json").string() + "/ (" +
                                  std::to_string(converted.size()) + " files)");
            }
            if (formats.count("blender") && !converted.empty()) {
                std::vector<Material> mats;
                for (const auto& c : converted) mats.push_back(c.material);
                std::ostringstream py;
                writeBlenderLibrary(py, mats, out.string());
                writeTextFileAtomically((out / "hbtoon_library.py").string(), py.str());
                written.push_back((out / "hbtoon_library.py").string() +
                                  " (blender -b --factory-startup -P hbtoon_library.py -- --save "
                                  "hbtoon_library.blend)");
            }
            if (formats.count("pov") && !converted.empty()) {
                std::vector<PovLibraryEntry> entries;
                for (const auto& c : converted)
                    entries.push_back({c.material, c.id, fs::path(c.source).filename().string()});
                std::ostringstream inc;
                writePovLibrary(inc, entries);
                writeTextFileAtomically((out / "hbtoon.inc").string(), povMacrosInclude());
                writeTextFileAtomically((out / "hbtoon_materials.inc").string(), inc.str());
                written.push_back((out / "hbtoon_materials.inc").string() +
                                  " (with hbtoon.inc beside it)");
            }

            std::cout << "converted " << converted.size() << " material"
                      << (converted.size() == 1 ? "" : "s") << ", " << warned.size() << " warning"
                      << (warned.size() == 1 ? "" : "s") << ", refused " << refused.size() << "\n";
            for (const auto& w : written) std::cout << "  wrote " << w << "\n";
            for (const auto& [f, msg] : renamed)
                std::cout << "  renamed: " << f << ": " << msg << "\n";
            for (const auto& [f, msg] : warned) std::cout << "  warned: " << msg << "\n";
            for (const auto& [f, msg] : refused) std::cout << "  refused: " << msg << "\n";
            if (converted.empty()) std::cout << "  nothing was written\n";
            return refused.empty() || a->keepGoing ? 0 : 1;
        }};
}

}  // namespace toonkit::cli
