#pragma once
// The HBToon material: the parameters of the Unity shader "Custom/HBToon" with their
// slider ranges and defaults (docs: ../shared/docs/hbtoon-model.md, "Parameters"), plus
// toonkit's two outline options.

#include <glm/vec4.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "toonkit/util/error.h"

namespace toonkit {

enum class OutlineSpace { Object, World, Screen };
enum class OutlineNormals { Vertex, Smooth };

std::string_view toString(OutlineSpace s);
std::string_view toString(OutlineNormals n);
std::optional<OutlineSpace> parseOutlineSpace(std::string_view s);
std::optional<OutlineNormals> parseOutlineNormals(std::string_view s);

struct Material {
    std::string name = "HBToon";

    glm::vec4 color{1, 1, 1, 1};
    glm::vec4 ambientColor{0.5f, 0.5f, 0.5f, 1};
    bool enableShadows = true;
    float shadowThreshold = 0;
    float shadowSmoothness = 0.01f;
    bool enableSpecular = false;
    glm::vec4 specularColor{1, 1, 1, 1};
    float specularSmoothness = 0.001f;
    float specularIntensity = 32;
    bool enableRim = false;
    glm::vec4 rimColor{1, 1, 1, 1};
    float rimSmoothness = 0.01f;
    float rimAmount = 0.5f;
    float rimIntensity = 1;
    bool enableOutline = false;
    float outlineSize = 0;
    glm::vec4 outlineColor{0, 0, 0, 1};
    float depthOffset = 0;
    bool receiveShadows = true;  // Unity's _EnableCastShadows: whether the shadow map darkens it
    OutlineSpace outlineSpace = OutlineSpace::Object;
    OutlineNormals outlineNormals = OutlineNormals::Vertex;

    bool operator==(const Material&) const = default;
};

// One row of the parameter table: the Unity name, its kind, where the value lives (its
// default is that member's in Material), the slider range and what it does. The readers,
// the writers and the exporters' parameter lists (the Blender group's inputs, POV-Ray's
// defaults, clamps and macro arguments) are all made from this table.
struct ParamInfo {
    enum class Kind { Color, Float, Toggle };
    // Surface: an input of the toon shading (HBToon_Texture, the Blender "HBToon" group);
    // Outline: of the inverted hull, which toonkit builds itself.
    enum class Group { Surface, Outline };
    const char* unityName;
    Kind kind;
    float minValue, maxValue;  // the shader's slider range (Float), or 0..1 (Toggle)
    float Material::*floatMember = nullptr;
    glm::vec4 Material::*colorMember = nullptr;
    bool Material::*toggleMember = nullptr;
    const char* description = "";
    Group group = Group::Surface;

    // The value HBToon starts from: a Float's, a Toggle's as 0 or 1.
    float defaultNumber() const;
    glm::vec4 defaultColor() const;  // a Color's
};

// The 19 HBToon properties in the shader's order.
std::span<const ParamInfo> hbtoonParams();
const ParamInfo* findParam(std::string_view unityName);

// Sets one property from a raw value read at `where` (file, or "file: key"), clamping to the
// slider range with a warning and refusing NaN and infinity. Toggles are on when non-zero,
// as in Cg's `if (_EnableX)`.
void setFloatParam(Material& m, const ParamInfo& p, double value, const std::string& where,
                   Diagnostics& diag);
void setColorParam(Material& m, const ParamInfo& p, const double rgba[4], const std::string& where,
                   Diagnostics& diag);

// Applies HBToon's defaults with `_Color` from a glTF baseColorFactor.
Material defaultMaterialWithColor(const std::string& name, const glm::vec4& baseColor);

}  // namespace toonkit
