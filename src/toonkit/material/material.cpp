#include "toonkit/material/material.h"

#include <cmath>
#include <glm/glm.hpp>
#include <sstream>

namespace toonkit {

std::string_view toString(OutlineSpace s) {
    switch (s) {
        case OutlineSpace::Object:
            return "object";
        case OutlineSpace::World:
            return "world";
        case OutlineSpace::Screen:
            return "screen";
    }
    return "object";
}

std::string_view toString(OutlineNormals n) {
    return n == OutlineNormals::Smooth ? "smooth" : "vertex";
}

std::optional<OutlineSpace> parseOutlineSpace(std::string_view s) {
    if (s == "object") return OutlineSpace::Object;
    if (s == "world") return OutlineSpace::World;
    if (s == "screen") return OutlineSpace::Screen;
    return std::nullopt;
}

std::optional<OutlineNormals> parseOutlineNormals(std::string_view s) {
    if (s == "vertex") return OutlineNormals::Vertex;
    if (s == "smooth") return OutlineNormals::Smooth;
    return std::nullopt;
}

std::string_view toString(TextureWrap w) {
    switch (w) {
        case TextureWrap::Repeat:
            return "repeat";
        case TextureWrap::ClampToEdge:
            return "clamp";
        case TextureWrap::MirroredRepeat:
            return "mirror";
    }
    return "repeat";
}

std::optional<TextureWrap> parseTextureWrap(std::string_view s) {
    if (s == "repeat") return TextureWrap::Repeat;
    if (s == "clamp") return TextureWrap::ClampToEdge;
    if (s == "mirror") return TextureWrap::MirroredRepeat;
    return std::nullopt;
}

glm::mat3x2 TextureRef::textureFromMeshUv() const {
    // Unity's V-up TRANSFORM_TEX seen from glTF's V-down uv: u' = u*sx + ox,
    // v' = 1 - ((1 - v)*sy + oy) = v*sy + (1 - sy - oy).
    glm::mat3x2 unity(1.0f);
    unity[0] = {scale.x, 0};
    unity[1] = {0, scale.y};
    unity[2] = {offset.x, 1 - scale.y - offset.y};
    glm::mat3 a(glm::vec3(unity[0], 0), glm::vec3(unity[1], 0), glm::vec3(unity[2], 1));
    glm::mat3 b(glm::vec3(gltfTransform[0], 0), glm::vec3(gltfTransform[1], 0),
                glm::vec3(gltfTransform[2], 1));
    glm::mat3 ab = a * b;
    return glm::mat3x2(glm::vec2(ab[0]), glm::vec2(ab[1]), glm::vec2(ab[2]));
}

namespace {
using K = ParamInfo::Kind;
using M = Material;
const ParamInfo kParams[] = {
    {"_Color", K::Color, 0, 1, nullptr, &M::color, nullptr, "base colour"},
    {"_AmbientColor", K::Color, 0, 1, nullptr, &M::ambientColor, nullptr,
     "ambient colour, added last"},
    {"_EnableShadows", K::Toggle, 0, 1, nullptr, nullptr, &M::enableShadows,
     "toon diffuse lighting on; off = flat colour"},
    {"_ShadowThreshold", K::Float, -1, 1, &M::shadowThreshold, nullptr, nullptr,
     "where the light/shadow border sits, in N.L"},
    {"_ShadowSmoothness", K::Float, 0.01f, 0.5f, &M::shadowSmoothness, nullptr, nullptr,
     "half-width of the smoothstep around the threshold"},
    {"_EnableSpecularLight", K::Toggle, 0, 1, nullptr, nullptr, &M::enableSpecular,
     "specular highlight"},
    {"_SpecularColor", K::Color, 0, 1, nullptr, &M::specularColor, nullptr,
     "specular colour (only red shapes the highlight)"},
    {"_SpecularSmoothness", K::Float, 0.001f, 0.02f, &M::specularSmoothness, nullptr, nullptr,
     "half-width of the highlight's smoothstep"},
    {"_SpecularIntensity", K::Float, 0, 32, &M::specularIntensity, nullptr, nullptr,
     "the Blinn-Phong exponent is its square"},
    {"_EnableRimlight", K::Toggle, 0, 1, nullptr, nullptr, &M::enableRim, "rim light"},
    {"_RimColor", K::Color, 0, 1, nullptr, &M::rimColor, nullptr, "rim colour"},
    {"_RimSmoothness", K::Float, 0.01f, 0.5f, &M::rimSmoothness, nullptr, nullptr,
     "half-width of the rim's smoothstep"},
    {"_RimAmount", K::Float, 0, 1, &M::rimAmount, nullptr, nullptr, "how much of the rim is lit"},
    {"_RimIntensity", K::Float, 0, 1, &M::rimIntensity, nullptr, nullptr, "rim strength"},
    {"_EnableOutline", K::Toggle, 0, 1, nullptr, nullptr, &M::enableOutline,
     "inverted-hull outline", ParamInfo::Group::Outline},
    {"_OutlineSize", K::Float, 0, 0.1f, &M::outlineSize, nullptr, nullptr,
     "distance the hull is pushed out along the normal", ParamInfo::Group::Outline},
    {"_OutlineColor", K::Color, 0, 1, nullptr, &M::outlineColor, nullptr, "outline colour",
     ParamInfo::Group::Outline},
    {"_DepthOffset", K::Float, 0, 0.2f, &M::depthOffset, nullptr, nullptr,
     "clip-space z by which the hull is pushed back", ParamInfo::Group::Outline},
    {"_EnableCastShadows", K::Toggle, 0, 1, nullptr, nullptr, &M::receiveShadows,
     "this material receives shadow-map shadows"},
};
}  // namespace

std::span<const ParamInfo> hbtoonParams() { return kParams; }

float ParamInfo::defaultNumber() const {
    static const Material kDefaults;
    if (kind == Kind::Toggle) return kDefaults.*toggleMember ? 1.0f : 0.0f;
    return kind == Kind::Float ? kDefaults.*floatMember : 0.0f;
}

glm::vec4 ParamInfo::defaultColor() const {
    static const Material kDefaults;
    return kind == Kind::Color ? kDefaults.*colorMember : glm::vec4(0);
}

const ParamInfo* findParam(std::string_view unityName) {
    for (const auto& p : kParams)
        if (unityName == p.unityName) return &p;
    return nullptr;
}

static std::string fmt(double v) {
    std::ostringstream ss;
    ss << v;
    return ss.str();
}

void setFloatParam(Material& m, const ParamInfo& p, double value, const std::string& where,
                   Diagnostics& diag) {
    if (!std::isfinite(value))
        throw Error(where + ": " + p.unityName + " is " + fmt(value) +
                    "; only finite numbers are allowed");
    if (p.kind == ParamInfo::Kind::Color)
        throw Error(where + ": " + p.unityName + " is a colour, not a number");
    // Compared in float, the precision the shader has: 0.001 in a file is the slider's 0.001.
    const float asFloat = static_cast<float>(value);
    const float clamped = std::min(std::max(asFloat, p.minValue), p.maxValue);
    if (clamped != asFloat)
        diag.warn(where + ": " + p.unityName + " = " + fmt(value) + " is outside its range [" +
                  fmt(p.minValue) + ", " + fmt(p.maxValue) + "]; clamped to " + fmt(clamped));
    if (p.kind == ParamInfo::Kind::Toggle)
        m.*p.toggleMember = clamped != 0.0;
    else
        m.*p.floatMember = clamped;
}

void setColorParam(Material& m, const ParamInfo& p, const double rgba[4], const std::string& where,
                   Diagnostics& diag) {
    if (p.kind != ParamInfo::Kind::Color)
        throw Error(where + ": " + p.unityName + " is a number, not a colour");
    glm::vec4 c;
    static const char* comp = "rgba";
    for (int i = 0; i < 4; ++i) {
        if (!std::isfinite(rgba[i]))
            throw Error(where + ": " + p.unityName + "." + comp[i] + " is " + fmt(rgba[i]) +
                        "; only finite numbers are allowed");
        const float v = static_cast<float>(rgba[i]);
        // Unity's colour pickers allow HDR values above 1, but HBToon's are plain colours.
        const float clamped = std::min(std::max(v, 0.0f), 1.0f);
        if (clamped != v)
            diag.warn(where + ": " + p.unityName + "." + comp[i] + " = " + fmt(v) +
                      " is outside [0, 1]; clamped to " + fmt(clamped));
        c[i] = clamped;
    }
    m.*p.colorMember = c;
}

Material defaultMaterialWithColor(const std::string& name, const glm::vec4& baseColor) {
    Material m;
    m.name = name;
    m.color = glm::clamp(baseColor, glm::vec4(0), glm::vec4(1));
    return m;
}

}  // namespace toonkit
