#pragma once
// The HBToon material: the parameters of the Unity shader "Custom/HBToon" with their
// slider ranges and defaults (docs: ../shared/docs/hbtoon-model.md, "Parameters"), plus
// toonkit's two outline options.

#include <glm/mat3x2.hpp>
#include <glm/vec2.hpp>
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

enum class TextureWrap { Repeat, ClampToEdge, MirroredRepeat };
std::string_view toString(TextureWrap w);  // "repeat", "clamp", "mirror"
std::optional<TextureWrap> parseTextureWrap(std::string_view s);

// HBToon's `_MainTex`: albedo = _Color × texture(uv) in the lit/shadowed diffuse term
// (docs/hbtoon-model.md, "Beyond the seed: albedo texture"). Texels are used as stored (no sRGB
// decoding), bilinear between texel centres, no mipmaps.
struct TextureRef {
    // The image file, as the reader resolved it (relative paths made relative to the
    // referencing file's folder); empty when `gltfImage` names an image of the scene file.
    std::string path;
    int gltfImage = -1;  // index into Scene::images when the image is inside the glTF
    int texCoord = 0;    // which TEXCOORD_n of the mesh
    // Unity's TRANSFORM_TEX (m_Scale, m_Offset), in Unity's convention where V runs upward:
    // v_unity = 1 - v_gltf, uv_unity * scale + offset, and back. Identity: (1,1), (0,0).
    glm::vec2 scale{1, 1};
    glm::vec2 offset{0, 0};
    // KHR_texture_transform, in glTF's convention (origin at the image's top-left, V
    // downward), applied before scale/offset: uv' = gltfTransform * (u, v, 1).
    glm::mat3x2 gltfTransform{1.0f};
    TextureWrap wrapS = TextureWrap::Repeat;  // along u
    TextureWrap wrapT = TextureWrap::Repeat;  // along v
    std::string referencedBy;  // who named it ("a.mat: _MainTex", "scene.gltf: material 'x'")
    bool operator==(const TextureRef&) const = default;

    // The whole mapping from a mesh's glTF uv to the texture's glTF-convention uv (before
    // wrapping): every renderer and exporter uses this one matrix.
    glm::mat3x2 textureFromMeshUv() const;
};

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
    std::optional<TextureRef> mainTex;  // _MainTex; none: albedo is _Color alone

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
