#include <filesystem>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>

#include "toonkit/material/io.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

using nlohmann::json;

namespace {

int lineAtByte(const std::string& text, size_t byte) {
    int line = 1;
    for (size_t i = 0; i < byte && i < text.size(); ++i) line += text[i] == '\n';
    return line;
}

double number(const json& v, const std::string& where, const std::string& key) {
    if (!v.is_number()) throw Error(where + ": " + key + " must be a number");
    return v.get<double>();
}

glm::vec2 pairOf(const json& v, const std::string& where, const std::string& key) {
    if (!v.is_array() || v.size() != 2)
        throw Error(where + ": " + key + " must be [x, y], not " + v.dump());
    return {static_cast<float>(number(v[0], where, key)),
            static_cast<float>(number(v[1], where, key))};
}

TextureWrap wrapOf(const json& v, const std::string& where) {
    auto w = v.is_string() ? parseTextureWrap(v.get<std::string>()) : std::nullopt;
    if (!w)
        throw Error(where +
                    ": _MainTex wrap must be \"repeat\", \"clamp\" or \"mirror\" (or [u, v] "
                    "of them), not " +
                    v.dump());
    return *w;
}

// _MainTex: {"path", "scale", "offset", "wrap", "texCoord", "transform"}; a relative path is
// relative to the JSON file's folder.
TextureRef mainTexOf(const json& v, const std::string& where, const std::string& baseDir) {
    if (!v.is_object() || !v.contains("path") || !v["path"].is_string() ||
        v["path"].get<std::string>().empty())
        throw Error(where + ": _MainTex must be {\"path\": \"file\", …}, not " + v.dump());
    TextureRef ref;
    ref.referencedBy = where + ": _MainTex";
    ref.path = pathRelativeTo(baseDir, v["path"].get<std::string>());
    static const std::set<std::string> kKeys = {"path", "scale",    "offset",
                                                "wrap", "texCoord", "transform"};
    for (auto it = v.begin(); it != v.end(); ++it)
        if (!kKeys.count(it.key()))
            throw Error(where + ": _MainTex has an unknown key '" + it.key() +
                        "' (it takes path, scale, offset, wrap, texCoord, transform)");
    if (v.contains("scale")) ref.scale = pairOf(v["scale"], where, "_MainTex scale");
    if (v.contains("offset")) ref.offset = pairOf(v["offset"], where, "_MainTex offset");
    if (v.contains("wrap")) {
        const json& w = v["wrap"];
        if (w.is_array() && w.size() == 2) {
            ref.wrapS = wrapOf(w[0], where);
            ref.wrapT = wrapOf(w[1], where);
        } else {
            ref.wrapS = ref.wrapT = wrapOf(w, where);
        }
    }
    if (v.contains("texCoord")) {
        if (!v["texCoord"].is_number_integer() || v["texCoord"].get<int>() < 0 ||
            v["texCoord"].get<int>() > 255)
            throw Error(where + ": _MainTex texCoord must be a set number 0 … 255");
        ref.texCoord = v["texCoord"].get<int>();
    }
    if (v.contains("transform")) {
        const json& t = v["transform"];
        if (!t.is_array() || t.size() != 6)
            throw Error(where + ": _MainTex transform must be 6 numbers (a 3×2 matrix by columns)");
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 2; ++r)
                ref.gltfTransform[c][r] =
                    static_cast<float>(number(t[c * 2 + r], where, "_MainTex transform"));
    }
    return ref;
}

json mainTexJson(const TextureRef& t) {
    json j = {
        {"path", t.path}, {"scale", {t.scale.x, t.scale.y}}, {"offset", {t.offset.x, t.offset.y}}};
    if (t.wrapS == t.wrapT)
        j["wrap"] = std::string(toString(t.wrapS));
    else
        j["wrap"] = {std::string(toString(t.wrapS)), std::string(toString(t.wrapT))};
    if (t.texCoord != 0) j["texCoord"] = t.texCoord;
    if (t.gltfTransform != glm::mat3x2(1.0f)) {
        json m = json::array();
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 2; ++r) m.push_back(t.gltfTransform[c][r]);
        j["transform"] = m;
    }
    return j;
}

Material parseOne(const json& j, const std::string& where, const std::string& baseDir,
                  Diagnostics& diag) {
    if (!j.is_object()) throw Error(where + ": a material must be a JSON object");
    Material m;
    if (j.contains("shader")) {
        if (!j["shader"].is_string() || j["shader"].get<std::string>() != "HBToon")
            throw Error(where + ": shader must be \"HBToon\", not " + j["shader"].dump());
    }
    if (j.contains("name")) {
        if (!j["name"].is_string() || j["name"].get<std::string>().empty())
            throw Error(where + ": name must be a non-empty string");
        m.name = j["name"].get<std::string>();
    }
    // Nested layout keeps the parameters under "properties"; the flat one beside "name".
    const bool nested = j.contains("properties");
    const json& props = nested ? j["properties"] : j;
    if (!props.is_object()) throw Error(where + ": properties must be a JSON object");
    static const std::set<std::string> kTopLevel = {"$schema", "format", "version",
                                                    "shader",  "name",   "properties"};
    if (nested)
        for (auto it = j.begin(); it != j.end(); ++it)
            if (!kTopLevel.count(it.key()))
                diag.warn(where + ": unknown key '" + it.key() + "' ignored");
    if (j.contains("version") &&
        (!j["version"].is_number_integer() || j["version"].get<int>() != 1))
        throw Error(where + ": unsupported version " + j["version"].dump() +
                    " (this toonkit reads version 1)");

    for (auto it = props.begin(); it != props.end(); ++it) {
        const std::string& key = it.key();
        const json& v = it.value();
        if (!nested && kTopLevel.count(key)) continue;
        if (key == "_OutlineSpace") {
            auto s = v.is_string() ? parseOutlineSpace(v.get<std::string>()) : std::nullopt;
            if (!s)
                throw Error(where +
                            ": _OutlineSpace must be \"object\", \"world\" or \"screen\", not " +
                            v.dump());
            m.outlineSpace = *s;
            continue;
        }
        if (key == "_MainTex") {
            if (!v.is_null()) m.mainTex = mainTexOf(v, where, baseDir);
            continue;
        }
        if (key == "_OutlineNormals") {
            auto n = v.is_string() ? parseOutlineNormals(v.get<std::string>()) : std::nullopt;
            if (!n)
                throw Error(where + ": _OutlineNormals must be \"vertex\" or \"smooth\", not " +
                            v.dump());
            m.outlineNormals = *n;
            continue;
        }
        const ParamInfo* p = findParam(key);
        if (!p) {
            diag.warn(where + ": unknown property '" + key + "' ignored");
            continue;
        }
        if (p->kind == ParamInfo::Kind::Color) {
            double rgba[4] = {0, 0, 0, 1};
            if (v.is_array()) {
                if (v.size() != 3 && v.size() != 4)
                    throw Error(where + ": " + key + " must have 3 or 4 components, not " +
                                std::to_string(v.size()));
                for (size_t i = 0; i < v.size(); ++i) rgba[i] = number(v[i], where, key);
            } else if (v.is_object()) {
                const char* names[] = {"r", "g", "b", "a"};
                for (int i = 0; i < 4; ++i) {
                    if (v.contains(names[i]))
                        rgba[i] = number(v[names[i]], where, key + "." + names[i]);
                    else if (i < 3)
                        throw Error(where + ": " + key + " has no '" + names[i] + "'");
                }
            } else {
                throw Error(where + ": " + key + " must be a colour [r, g, b, a]");
            }
            setColorParam(m, *p, rgba, where, diag);
        } else if (v.is_boolean() && p->kind == ParamInfo::Kind::Toggle) {
            m.*p->toggleMember = v.get<bool>();
        } else {
            setFloatParam(m, *p, number(v, where, key), where, diag);
        }
    }
    return m;
}

json colorJson(const glm::vec4& c) { return json::array({c.r, c.g, c.b, c.a}); }

}  // namespace

std::vector<Material> parseJsonMaterials(const std::string& text, const std::string& path,
                                         Diagnostics& diag) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        // nlohmann's message starts with "[json.exception.parse_error.101] parse error at line ..."
        auto pos = what.find("] ");
        fail(path, "not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)),
             lineAtByte(text, e.byte));
    } catch (const json::exception& e) {
        // e.g. a number too large for a double ("1e999")
        std::string what = e.what();
        auto pos = what.find("] ");
        fail(path, "not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    const std::string baseDir = std::filesystem::path(path).parent_path().string();
    std::vector<Material> out;
    if (j.is_object() && j.contains("materials")) {
        if (!j["materials"].is_array()) fail(path, "'materials' must be a list");
        if (j["materials"].empty()) fail(path, "'materials' is empty");
        for (size_t i = 0; i < j["materials"].size(); ++i)
            out.push_back(parseOne(j["materials"][i],
                                   path + ": materials[" + std::to_string(i) + "]", baseDir, diag));
    } else {
        if (!j.is_object()) fail(path, "a toonkit material must be a JSON object");
        if (!j.contains("shader") && !j.contains("properties") && !j.contains("name"))
            fail(path,
                 "not a toonkit material: expected \"shader\": \"HBToon\" and its properties");
        Material m = parseOne(j, path, baseDir, diag);
        if (!j.contains("name")) m.name = fileStem(path);
        out.push_back(std::move(m));
    }
    return out;
}

void writeJsonMaterial(std::ostream& out, const Material& m, JsonLayout layout) {
    json props = json::object();
    for (const auto& p : hbtoonParams()) {
        switch (p.kind) {
            case ParamInfo::Kind::Color:
                props[p.unityName] = colorJson(m.*p.colorMember);
                break;
            case ParamInfo::Kind::Float:
                props[p.unityName] = m.*p.floatMember;
                break;
            case ParamInfo::Kind::Toggle:
                props[p.unityName] = (m.*p.toggleMember) ? 1 : 0;
                break;
        }
    }
    props["_OutlineSpace"] = std::string(toString(m.outlineSpace));
    props["_OutlineNormals"] = std::string(toString(m.outlineNormals));
    if (m.mainTex) props["_MainTex"] = mainTexJson(*m.mainTex);
    json j;
    if (layout == JsonLayout::Nested) {
        j = json{{"format", "toonkit.material"},
                 {"version", 1},
                 {"shader", "HBToon"},
                 {"name", m.name},
                 {"properties", props}};
    } else {
        j = props;
        j["shader"] = "HBToon";
        j["name"] = m.name;
    }
    out << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
}

std::vector<Material> loadMaterialFile(const std::string& path, Diagnostics& diag) {
    std::string ext = fileExtensionLower(path);
    if (ext != ".mat" && ext != ".json")
        fail(path,
             "unknown material format '" + ext + "' (expected a Unity .mat or a toonkit .json)");
    std::string text = readTextFile(path);
    if (ext == ".mat") return {parseUnityMat(text, path, diag)};
    if (text.find_first_not_of(" \t\r\n") == std::string::npos)
        fail(path, "empty file, not a toonkit material");
    return parseJsonMaterials(text, path, diag);
}

}  // namespace toonkit
