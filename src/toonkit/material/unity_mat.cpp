#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <set>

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
        fail(path, key + " = " + s + " is out of range; only finite numbers are allowed", lineOf(n));
    } catch (const std::exception&) {
        fail(path, key + " = '" + s + "' is not a number", lineOf(n));
    }
}

}  // namespace

Material parseUnityMat(const std::string& text, const std::string& path, Diagnostics& diag) {
    if (text.find_first_not_of(" \t\r\n") == std::string::npos) fail(path, "empty file, not a Unity material");
    // yaml-cpp 0.7 can loop without end on binary input (NUL bytes inside a flow mapping,
    // found by fuzzing) and recurses once per nesting level, so such text never reaches it.
    if (text.size() > (16u << 20)) fail(path, "too large for a Unity material (over 16 MiB)");
    int depth = 0, maxDepth = 0, line = 1;
    for (unsigned char c : text) {
        if (c == '\n') ++line;
        if (c < 0x20 && c != '\n' && c != '\r' && c != '\t')
            fail(path, "not a Unity material: binary data (control character " + std::to_string(c) + ")", line);
        if (c == '[' || c == '{') maxDepth = std::max(maxDepth, ++depth);
        if ((c == ']' || c == '}') && depth > 0) --depth;
    }
    if (maxDepth > 64) fail(path, "not a Unity material: brackets nested more than 64 deep");
    // yaml-cpp 0.7 also loops without end on a node that starts with ',' outside a flow
    // collection ("--- ,", "&a ,") and on a tagged or anchored one followed by ',' ("!a, b"),
    // all found by fuzzing; such lines are malformed YAML anyway.
    {
        int flow = 0, lineNo = 1;
        bool tagged = false, quoted = false, directive = !text.empty() && text[0] == '%';
        char quote = 0, prev = ' ';
        for (size_t i = 0; i < text.size(); ++i) {
            const char c = text[i];
            if (c == '\n') {
                ++lineNo;
                tagged = false;
                prev = ' ';
                directive = i + 1 < text.size() && text[i + 1] == '%';  // "%TAG !u! tag:unity3d.com,2011:"
                continue;
            }
            if (directive) continue;
            if (quoted) {
                if (c == quote) quoted = false;
            } else if (c == '"' || c == '\'') {
                quoted = true;
                quote = c;
            } else if (c == '[' || c == '{') {
                ++flow;
            } else if ((c == ']' || c == '}') && flow > 0) {
                --flow;
            } else if ((c == '!' || c == '&') && (prev == ' ' || prev == '-' || prev == ':' || prev == '\t') && flow == 0) {
                tagged = true;
            } else if (c == ',' && flow == 0 && (tagged || prev == ' ' || prev == '\t')) {
                fail(path, "not a Unity material: malformed YAML (a tag followed by ',' outside [ ] or { })", lineNo);
            }
            prev = c;
        }
    }
    std::vector<YAML::Node> docs;
    try {
        docs = YAML::LoadAll(text);
    } catch (const YAML::Exception& e) {
        fail(path, "not a Unity material (YAML error: " + e.msg + ")", e.mark.line >= 0 ? e.mark.line + 1 : 0);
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
    if (!props || !props.IsMap()) fail(path, "not a Unity material: no m_SavedProperties", lineOf(mat));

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
            if (!item.IsMap() || item.size() != 1) fail(path, std::string("malformed entry in ") + section, lineOf(item));
            auto it = item.begin();
            out.push_back({it->first.as<std::string>(), it->second});
        }
        return out;
    };
    auto floats = entries("m_Floats");
    auto colors = entries("m_Colors");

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
        if (p->kind == ParamInfo::Kind::Color) fail(path, e.key + " must be a colour", lineOf(e.value));
        double v = scalarNumber(e.value, path, e.key);
        setFloatParam(m, *p, v, path + ":" + std::to_string(lineOf(e.value)), diag);
    }
    for (const auto& e : colors) {
        const ParamInfo* p = findParam(e.key);
        if (!p) {
            stale.push_back(e.key);
            continue;
        }
        if (p->kind != ParamInfo::Kind::Color) fail(path, e.key + " must be a number", lineOf(e.value));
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
    if (!stale.empty()) {
        std::string list;
        for (size_t i = 0; i < stale.size(); ++i) list += (i ? ", " : "") + stale[i];
        diag.note(path + ": ignored " + std::to_string(stale.size()) +
                  " stale propert" + (stale.size() == 1 ? "y" : "ies") + " HBToon does not use: " + list);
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
