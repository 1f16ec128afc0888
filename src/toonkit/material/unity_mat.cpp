#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <string_view>

#include "toonkit/material/io.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

namespace {

// The GUID that HBToon.shader has in the original project (every HBToon .mat in
// ../shared/unity_materials references it).
constexpr const char* kHBToonShaderGuid = "09a5bafaed01cf146abda14e048276f6";

// Properties that only HBToon has among the project's shaders. A material with none of
// them (and not referencing HBToon's GUID) belongs to another shader: Wavy.mat, for one,
// shares HBToon's lighting properties but has no outline and no shadow receiving.
const char* const kHBToonOnly[] = {"_EnableOutline", "_OutlineSize", "_OutlineColor",
                                   "_DepthOffset", "_EnableCastShadows"};

int lineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

double scalarNumber(const YAML::Node& n, const std::string& path, const std::string& key) {
    if (!n.IsScalar()) fail(path, key + " is not a number", lineOf(n));
    const std::string s = n.Scalar();
    std::string lower = s;
    std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
    if (lower == "nan" || lower == ".nan" || lower.find("inf") != std::string::npos)
        fail(path, key + " is " + s + "; only finite numbers are allowed", lineOf(n));
    try {
        size_t used = 0;
        double v = std::stod(s, &used);
        if (used != s.size()) throw std::invalid_argument(s);
        return v;
    } catch (const std::out_of_range&) {
        fail(path, key + " = " + s + " is out of range; only finite numbers are allowed",
             lineOf(n));
    } catch (const std::exception&) {
        fail(path, key + " = '" + s + "' is not a number", lineOf(n));
    }
}

// yaml-cpp 0.7 loops without end on some malformed YAML (the fuzzer found NUL bytes in a flow
// map, a tagged node followed by ',', a document starting with ',', an unterminated quote in
// a document header). Unity writes a small, regular subset of YAML, so text is first checked
// line by line against that subset and only then handed to yaml-cpp; anything else is
// refused with the line that is not Unity's.
bool isKeyChar(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == ' ' ||
           c == '-' || c == '/';
}

// A scalar inside a flow map or list: plain, or quoted on one line.
bool flowScalarOk(std::string_view v) {
    if (v.empty()) return true;
    if (v.front() == '\'' || v.front() == '"') return v.size() >= 2 && v.back() == v.front();
    for (char c : v)
        if (c == '{' || c == '}' || c == '[' || c == ']' || c == ',' || c == '!' || c == '&' ||
            c == '*' || c == '#')
            return false;
    return true;
}

// "{a: 1, b: 2}", "[]", "{}" or "[a, b]", no nesting.
bool flowOk(std::string_view v) {
    const char close = v.front() == '{' ? '}' : ']';
    if (v.size() < 2 || v.back() != close) return false;
    std::string_view inner = v.substr(1, v.size() - 2);
    size_t startPos = 0;
    while (startPos <= inner.size()) {
        size_t comma = inner.find(',', startPos);
        std::string_view item = inner.substr(
            startPos, comma == std::string_view::npos ? std::string_view::npos : comma - startPos);
        while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
        while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
        if (close == '}' && !item.empty()) {
            size_t colon = item.find(": ");
            if (colon == std::string_view::npos || colon == 0) return false;
            for (char c : item.substr(0, colon))
                if (!isKeyChar(c)) return false;
            if (!flowScalarOk(item.substr(colon + 2))) return false;
        } else if (!flowScalarOk(item)) {
            return false;
        }
        if (comma == std::string_view::npos) break;
        startPos = comma + 1;
    }
    return true;
}

bool valueOk(std::string_view v) {
    if (v.empty()) return true;
    if (v.front() == '{' || v.front() == '[') return flowOk(v);
    if (v.front() == '\'' || v.front() == '"') return v.size() >= 2 && v.back() == v.front();
    static const std::string_view kBadStart = ",]}!&*|>%@`#";
    if (kBadStart.find(v.front()) != std::string_view::npos) return false;
    return v.find(" #") == std::string_view::npos && v.find(": ") == std::string_view::npos;
}

bool lineOk(std::string_view line) {
    while (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    size_t i = 0;
    while (i < line.size() && line[i] == ' ') ++i;
    std::string_view body = line.substr(i);
    if (body.empty() || body.front() == '#') return true;
    if (i == 0 && (body.rfind("%YAML ", 0) == 0 || body.rfind("%TAG ", 0) == 0)) return true;
    if (i == 0 && body.rfind("--- !u!", 0) == 0) {
        // "--- !u!21 &2100000" with an optional " stripped"
        size_t k = 7, d = k;
        while (k < body.size() && std::isdigit(static_cast<unsigned char>(body[k]))) ++k;
        if (k == d || body.substr(k, 2) != " &") return false;
        k += 2;
        d = k;
        while (k < body.size() &&
               (std::isdigit(static_cast<unsigned char>(body[k])) || body[k] == '-'))
            ++k;
        return k > d && (k == body.size() || body.substr(k) == " stripped");
    }
    if (body == "---") return true;
    bool item = false;
    while (body.rfind("- ", 0) == 0 || body == "-") {
        item = true;
        body = body.size() > 2 ? body.substr(2) : std::string_view();
    }
    if (body.empty()) return item;
    size_t colon = body.find(':');
    bool isKey = colon != std::string_view::npos && colon > 0 &&
                 (colon + 1 == body.size() || body[colon + 1] == ' ');
    if (isKey) {
        for (char c : body.substr(0, colon))
            if (!isKeyChar(c)) return false;
        std::string_view value =
            colon + 1 < body.size() ? body.substr(colon + 2) : std::string_view();
        return valueOk(value);
    }
    return item && valueOk(body);
}

void checkUnitySerializationSubset(const std::string& text, const std::string& path) {
    if (text.size() > (16u << 20)) fail(path, "too large for a Unity material (over 16 MiB)");
    int lineNo = 1;
    size_t lineStart = 0;
    for (size_t i = 0; i <= text.size(); ++i) {
        if (i < text.size()) {
            unsigned char c = static_cast<unsigned char>(text[i]);
            if (c < 0x20 && c != '\n' && c != '\r' && c != '\t')
                fail(path,
                     "not a Unity material: binary data (control character " + std::to_string(c) +
                         ")",
                     lineNo);
            if (c != '\n') continue;
        }
        std::string_view line(text.data() + lineStart, i - lineStart);
        if (line.find('\t') != std::string_view::npos)
            fail(path, "not a Unity material: a tab in the indentation or a value", lineNo);
        if (!lineOk(line))
            fail(path, "not a Unity material: this line is not Unity's YAML", lineNo);
        ++lineNo;
        lineStart = i + 1;
    }
}

// A Unity project's assets by guid: the `guid:` line of every *.meta file under Assets/,
// read once per project per run.
struct UnityAsset {
    std::string path;  // the asset (the .meta file without ".meta")
    TextureWrap wrapU = TextureWrap::Repeat, wrapV = TextureWrap::Repeat;
};

TextureWrap unityWrap(const std::string& value) {
    if (value == "1") return TextureWrap::ClampToEdge;
    if (value == "2") return TextureWrap::MirroredRepeat;
    return TextureWrap::Repeat;  // 0, and -1 (the importer's default: repeat)
}

// "  key: value" lines of a .meta file; only the few keys toonkit reads.
UnityAsset readMeta(const std::filesystem::path& meta, std::string& guid) {
    UnityAsset a;
    a.path = meta.parent_path() / meta.stem();
    std::ifstream in(meta);
    std::string line;
    bool inSettings = false;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const size_t indent = line.find_first_not_of(' ');
        if (indent == std::string::npos) continue;
        const size_t colon = line.find(':', indent);
        if (colon == std::string::npos) continue;
        const std::string key = line.substr(indent, colon - indent);
        std::string value = colon + 1 < line.size() ? line.substr(colon + 1) : "";
        value.erase(0, value.find_first_not_of(' '));
        if (key == "guid" && indent == 0) guid = value;
        // wrapU/wrapV of the importer's textureSettings (not of platform overrides).
        if (key == "textureSettings") inSettings = true;
        if (inSettings && key == "wrapU") a.wrapU = unityWrap(value);
        if (inSettings && key == "wrapV") a.wrapV = unityWrap(value);
    }
    return a;
}

// The folder holding Assets/, walking up from the .mat; empty when there is none.
std::filesystem::path unityProjectOf(const std::string& matPath) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::path dir = fs::absolute(matPath, ec).parent_path();
    for (int depth = 0; !dir.empty() && depth < 64; ++depth) {
        if (fs::is_directory(dir / "Assets", ec)) return dir;
        if (dir == dir.parent_path()) break;
        dir = dir.parent_path();
    }
    return {};
}

const std::map<std::string, UnityAsset>& unityAssets(const std::filesystem::path& project) {
    namespace fs = std::filesystem;
    static std::mutex mutex;
    static std::map<std::string, std::map<std::string, UnityAsset>> projects;
    std::lock_guard<std::mutex> lock(mutex);
    auto [it, fresh] = projects.try_emplace(project.string());
    if (!fresh) return it->second;
    std::error_code ec;
    for (fs::recursive_directory_iterator
             f(project / "Assets", fs::directory_options::skip_permission_denied, ec),
         end;
         !ec && f != end; f.increment(ec)) {
        if (!f->is_regular_file(ec) || f->path().extension() != ".meta") continue;
        std::string guid;
        UnityAsset a = readMeta(f->path(), guid);
        if (!guid.empty()) it->second.emplace(guid, std::move(a));
    }
    return it->second;
}

// _MainTex of m_TexEnvs: {m_Texture: {fileID, guid, type}, m_Scale, m_Offset}.
std::optional<TextureRef> unityMainTex(const YAML::Node& env, const std::string& path,
                                       Diagnostics& diag) {
    if (!env.IsMap()) fail(path, "_MainTex is not a map", lineOf(env));
    YAML::Node tex = env["m_Texture"];
    if (!tex || !tex.IsMap() || !tex["guid"] || !tex["guid"].IsScalar()) return std::nullopt;
    const std::string guid = tex["guid"].Scalar();
    if (guid.empty() || guid.find_first_not_of('0') == std::string::npos) return std::nullopt;
    TextureRef ref;
    ref.referencedBy = path + ": _MainTex";
    auto pair = [&](const char* key, glm::vec2& out) {
        YAML::Node n = env[key];
        if (!n) return;
        if (!n.IsMap() || !n["x"] || !n["y"])
            fail(path, std::string("_MainTex ") + key + " is not {x, y}", lineOf(n));
        out = {static_cast<float>(scalarNumber(n["x"], path, std::string("_MainTex ") + key)),
               static_cast<float>(scalarNumber(n["y"], path, std::string("_MainTex ") + key))};
    };
    pair("m_Scale", ref.scale);
    pair("m_Offset", ref.offset);
    const std::filesystem::path project = unityProjectOf(path);
    if (project.empty()) {
        diag.warn(path + ": _MainTex names the texture guid " + guid +
                  ", but the material is not inside a Unity project (no Assets/ folder above "
                  "it); rendered untextured");
        return std::nullopt;
    }
    const auto& assets = unityAssets(project);
    auto it = assets.find(guid);
    if (it == assets.end()) {
        diag.warn(path + ": _MainTex names the texture guid " + guid + ", which no .meta file in " +
                  (project / "Assets").string() + " has; rendered untextured");
        return std::nullopt;
    }
    ref.path = it->second.path;
    ref.wrapS = it->second.wrapU;
    ref.wrapT = it->second.wrapV;
    return ref;
}

}  // namespace

Material parseUnityMat(const std::string& text, const std::string& path, Diagnostics& diag) {
    if (text.find_first_not_of(" \t\r\n") == std::string::npos)
        fail(path, "empty file, not a Unity material");
    checkUnitySerializationSubset(text, path);
    std::vector<YAML::Node> docs;
    try {
        docs = YAML::LoadAll(text);
    } catch (const YAML::Exception& e) {
        fail(path, "not a Unity material (YAML error: " + e.msg + ")",
             e.mark.line >= 0 ? e.mark.line + 1 : 0);
    }
    YAML::Node mat;
    for (const auto& d : docs)
        if (d.IsMap() && d["Material"]) {
            mat = d["Material"];
            break;
        }
    if (!mat || !mat.IsMap()) fail(path, "not a Unity material: no 'Material' document");

    Material m;
    m.name = mat["m_Name"] && mat["m_Name"].IsScalar() ? mat["m_Name"].Scalar() : fileStem(path);
    if (m.name.empty()) m.name = fileStem(path);

    std::string guid;
    if (auto shader = mat["m_Shader"]; shader && shader.IsMap() && shader["guid"])
        guid = shader["guid"].Scalar();

    YAML::Node props = mat["m_SavedProperties"];
    if (!props || !props.IsMap())
        fail(path, "not a Unity material: no m_SavedProperties", lineOf(mat));

    struct Entry {
        std::string key;
        YAML::Node value;
    };
    auto entries = [&](const char* section) {
        std::vector<Entry> out;
        YAML::Node seq = props[section];
        if (!seq) return out;
        if (!seq.IsSequence()) fail(path, std::string(section) + " is not a list", lineOf(seq));
        for (const auto& item : seq) {
            // Unity 2017 and older write "- first: {name: _X}  second: value".
            if (item.IsMap() && item["first"] && item["second"] && item["first"].IsMap() &&
                item["first"]["name"] && item["first"]["name"].IsScalar()) {
                out.push_back({item["first"]["name"].Scalar(), item["second"]});
                continue;
            }
            if (!item.IsMap() || item.size() != 1)
                fail(path, std::string("malformed entry in ") + section, lineOf(item));
            auto it = item.begin();
            if (!it->first.IsScalar())
                fail(path, std::string("malformed entry in ") + section, lineOf(item));
            out.push_back({it->first.Scalar(), it->second});
        }
        return out;
    };
    auto floats = entries("m_Floats");
    auto colors = entries("m_Colors");
    auto texEnvs = entries("m_TexEnvs");

    std::set<std::string> present;
    for (const auto& e : floats) present.insert(e.key);
    for (const auto& e : colors) present.insert(e.key);
    bool hbtoonByGuid = guid == kHBToonShaderGuid;
    bool hbtoonByProps = std::any_of(std::begin(kHBToonOnly), std::end(kHBToonOnly),
                                     [&](const char* k) { return present.count(k) > 0; });
    if (!hbtoonByGuid && !hbtoonByProps)
        fail(path, "material '" + m.name + "' is not an HBToon material (shader guid " +
                       (guid.empty() ? std::string("unknown") : guid) +
                       ", and none of HBToon's properties _EnableOutline, _OutlineSize, "
                       "_OutlineColor, _DepthOffset, _EnableCastShadows)");

    std::vector<std::string> stale;
    for (const auto& e : floats) {
        const ParamInfo* p = findParam(e.key);
        if (!p) {
            stale.push_back(e.key);
            continue;
        }
        if (p->kind == ParamInfo::Kind::Color)
            fail(path, e.key + " must be a colour", lineOf(e.value));
        double v = scalarNumber(e.value, path, e.key);
        setFloatParam(m, *p, v, path + ":" + std::to_string(lineOf(e.value)), diag);
    }
    for (const auto& e : colors) {
        const ParamInfo* p = findParam(e.key);
        if (!p) {
            stale.push_back(e.key);
            continue;
        }
        if (p->kind != ParamInfo::Kind::Color)
            fail(path, e.key + " must be a number", lineOf(e.value));
        if (!e.value.IsMap()) fail(path, e.key + " is not a colour {r, g, b, a}", lineOf(e.value));
        double rgba[4];
        const char* names[] = {"r", "g", "b", "a"};
        for (int i = 0; i < 4; ++i) {
            YAML::Node c = e.value[names[i]];
            if (!c) {
                if (i == 3) {
                    rgba[i] = 1;
                    continue;
                }
                fail(path, e.key + " has no '" + names[i] + "'", lineOf(e.value));
            }
            rgba[i] = scalarNumber(c, path, e.key + "." + names[i]);
        }
        std::string where = path + ":" + std::to_string(lineOf(e.value));
        setColorParam(m, *p, rgba, where, diag);
    }
    for (const auto& e : texEnvs)
        if (e.key == "_MainTex") m.mainTex = unityMainTex(e.value, path, diag);
    if (!stale.empty()) {
        std::string list;
        for (size_t i = 0; i < stale.size(); ++i) list += (i ? ", " : "") + stale[i];
        diag.note(path + ": ignored " + std::to_string(stale.size()) + " stale propert" +
                  (stale.size() == 1 ? "y" : "ies") + " HBToon does not use: " + list);
    }
    std::vector<std::string> missing;
    for (const auto& p : hbtoonParams())
        if (!present.count(p.unityName)) missing.push_back(p.unityName);
    if (!missing.empty()) {
        std::string list;
        for (size_t i = 0; i < missing.size(); ++i) list += (i ? ", " : "") + missing[i];
        diag.note(path + ": " + list + " not set; using HBToon's default");
    }
    return m;
}

}  // namespace toonkit
