#include "toonkit/export/pov_exporter.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <glm/gtc/matrix_inverse.hpp>
#include <optional>
#include <ostream>
#include <sstream>

#include "toonkit/export/parameter_text.h"
#include "toonkit/export/texture_files.h"
#include "toonkit/model/outline.h"
#include "toonkit/model/texture.h"
#include "toonkit/scene/frame.h"
#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"

namespace toonkit {

namespace {

// The shortest text that reads back as the same float.
std::string num(float v) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}
std::string vec(const glm::vec3& v) {
    return "<" + num(v.x) + ", " + num(v.y) + ", " + num(v.z) + ">";
}
std::string rgb(const glm::vec4& c) { return vec(glm::vec3(c)); }

// ASCII letters, digits and '_' only, so a name can never become SDL; the index keeps two
// names that agree on those unique.
std::string identifier(const std::string& name, size_t index) {
    return "TK_" + fileNameStem(name, 40) + "_" + std::to_string(index);
}

// An SDL string naming an include beside the scene. Only names toonkit chose reach here; any
// other character than these could end the string or start an escape.
std::string includeString(const std::string& file) {
    if (file.empty() || file.find_first_not_of(
                            "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-") !=
                            std::string::npos)
        throw Error("POV-Ray export: include name " + commentText(file) +
                    " is not a plain file name");
    return "\"" + file + "\"";
}

// The largest 1 - n_a.n_b between two vertex normals of a triangle: how far HBToon's
// interpolated normal (not renormalised) falls short of unit length, |N|^2 >= 1 - k/2.
float maxNormalSpread(const std::vector<glm::vec3>& normals, const std::vector<uint32_t>& indices) {
    float k = 0;
    for (size_t t = 0; t < indices.size(); t += 3)
        for (int e = 0; e < 3; ++e)
            k = std::max(k,
                         1 - glm::dot(normals[indices[t + e]], normals[indices[t + (e + 1) % 3]]));
    return k;
}

// HBToon__NormalLength's encoding (hbtoon.inc): each triangle its own uv cell, whose integer
// parts hold k_ij = 1 - n_i.n_j of its corners in steps of 1e-4 (0 to 20000, 15 bits) and
// whose fractions give the barycentric weights. mesh2 wants the uv_vectors before
// face_indices, the uv_indices after them.
// POV-Ray's Mesh::UVCoord() sums the three corners' uv with weights it computes one by one,
// which need not sum to 1, so the error grows with the cell's coordinates. Splitting n12
// between U and V keeps both under 2^23. (Packing all of n12 into U, with k in 1e-5 steps,
// put U near 5e10 on FlightHelmet: whole patches read the wrong cell and lost their
// highlight.) Corners at .25 and .75 keep floor() a quarter cell from the point's value.
void writeNormalLengthUV(std::ostream& out, const std::vector<glm::vec3>& normals,
                         const std::vector<uint32_t>& indices) {
    auto step = [&](uint32_t a, uint32_t b) {
        float k = std::clamp(1 - glm::dot(normals[a], normals[b]), 0.0f, 2.0f);
        return static_cast<long long>(std::lround(k * 1e4f));
    };
    out << "  uv_vectors { " << indices.size();
    for (size_t t = 0; t < indices.size(); t += 3) {
        long long n01 = step(indices[t], indices[t + 1]), n02 = step(indices[t], indices[t + 2]),
                  n12 = step(indices[t + 1], indices[t + 2]);
        std::string u = std::to_string(n01 + 32768 * (n12 >> 7)),
                    v = std::to_string(n02 + 32768 * (n12 & 127));
        out << ((t / 3) % 2 ? ", " : ",\n    ") << "<" << u << ".25, " << v << ".25>, <" << u
            << ".75, " << v << ".25>, <" << u << ".25, " << v << ".75>";
    }
    out << "\n  }\n";
}
void writeNormalLengthUVIndices(std::ostream& out, const std::vector<uint32_t>& indices) {
    out << "  uv_indices { " << indices.size() / 3;
    for (size_t t = 0; t < indices.size(); t += 3)
        out << ((t / 3) % 6 ? ", " : ",\n    ") << "<" << t << ", " << t + 1 << ", " << t + 2
            << ">";
    out << "\n  }\n";
}

// A textured mesh's uv coordinates, glTF's (origin top-left, V downward), one per vertex:
// mesh2 then takes face_indices for them too.
void writeTextureUV(std::ostream& out, const std::vector<glm::vec2>& uv) {
    out << "  uv_vectors { " << uv.size();
    for (size_t i = 0; i < uv.size(); ++i)
        out << (i % 6 ? ", " : ",\n    ") << "<" << num(uv[i].x) << ", " << num(uv[i].y) << ">";
    out << "\n  }\n";
}

void writeMesh2(std::ostream& out, const std::string& id, const std::vector<glm::vec3>& positions,
                const std::vector<glm::vec3>* normals, const std::vector<uint32_t>& indices,
                bool normalLengthUV = false, const std::vector<glm::vec2>* textureUV = nullptr) {
    out << "#declare " << id << " = mesh2 {\n  vertex_vectors { " << positions.size();
    for (size_t i = 0; i < positions.size(); ++i)
        out << (i % 4 ? ", " : ",\n    ") << vec(positions[i]);
    out << "\n  }\n";
    if (normals) {
        out << "  normal_vectors { " << normals->size();
        for (size_t i = 0; i < normals->size(); ++i)
            out << (i % 4 ? ", " : ",\n    ") << vec((*normals)[i]);
        out << "\n  }\n";
    }
    if (textureUV)
        writeTextureUV(out, *textureUV);
    else if (normalLengthUV && normals)
        writeNormalLengthUV(out, *normals, indices);
    out << "  face_indices { " << indices.size() / 3;
    for (size_t t = 0; t < indices.size(); t += 3)
        out << ((t / 3) % 6 ? ", " : ",\n    ") << "<" << indices[t] << ", " << indices[t + 1]
            << ", " << indices[t + 2] << ">";
    out << "\n  }\n";
    if (normalLengthUV && normals && !textureUV) writeNormalLengthUVIndices(out, indices);
    out << "}\n";
}

int povWrap(TextureWrap w) {
    switch (w) {
        case TextureWrap::Repeat:
            return 0;
        case TextureWrap::ClampToEdge:
            return 1;
        case TextureWrap::MirroredRepeat:
            return 2;
    }
    return 0;
}

std::string textureId(size_t k) { return "TK_Tex" + std::to_string(k); }

// `id` declared as the image_map pigment of `quotedFile` (a POV-Ray string): interpolate 2
// is bilinear between texel centres; hbtoon.inc reads only its colour channels.
std::string imageMapDeclaration(const std::string& id, const std::string& type,
                                const std::string& quotedFile, const std::string& referencedBy) {
    return "#declare " + id + " = pigment { image_map { " + type + " " + quotedFile +
           " interpolate 2 } }  // " + commentText(referencedBy) + "\n";
}

// hbtoon.inc's HBToon_SetAlbedo for the next texture: the image, the columns of
// textureFromMeshUv() and the wrap modes.
std::string setAlbedo(const std::string& pigmentId, const TextureRef& t) {
    const glm::mat3x2 m = t.textureFromMeshUv();
    auto col = [](const glm::vec2& c) { return "<" + num(c.x) + ", " + num(c.y) + ", 0>"; };
    return "HBToon_SetAlbedo(" + pigmentId + ", " + col(m[0]) + ", " + col(m[1]) + ", " +
           col(m[2]) + ", " + std::to_string(povWrap(t.wrapS)) + ", " +
           std::to_string(povWrap(t.wrapT)) + ")\n";
}
std::string setAlbedo(size_t file, const TextureRef& t) { return setAlbedo(textureId(file), t); }

// `pigmentId` declared as the image_map of FOLDER/FILE (plain names) and hbtoon.inc's
// HBToon_SetAlbedo call for the texture declared next; a comment instead when POV-Ray cannot
// read the format.
std::string libraryAlbedo(const std::string& pigmentId, const std::string& folder,
                          const std::string& file, const TextureRef& t) {
    const std::string type = povImageType(file);
    if (type.empty())
        return "// _MainTex " + commentText(folder + "/" + file) +
               ": POV-Ray 3.7 does not read this format; untextured here\n";
    includeString(folder);  // both plain names, or an Error
    includeString(file);
    return imageMapDeclaration(pigmentId, type, "\"" + folder + "/" + file + "\"", t.referencedBy) +
           setAlbedo(pigmentId, t);
}

}  // namespace

// HBToon_Texture's surface arguments in the parameter table's order; a new line before
// each toggle after the first, as the macro's signature is laid out.
std::string povMaterialArguments(const Material& m) {
    std::string out;
    bool firstToggle = true;
    for (const ParamInfo& p : hbtoonParams()) {
        if (p.group != ParamInfo::Group::Surface) continue;
        if (!out.empty())
            out += p.kind == ParamInfo::Kind::Toggle && !firstToggle ? ",\n    " : ", ";
        switch (p.kind) {
            case ParamInfo::Kind::Color:
                out += rgb(m.*p.colorMember);
                break;
            case ParamInfo::Kind::Float:
                out += num(m.*p.floatMember);
                break;
            case ParamInfo::Kind::Toggle:
                out += std::to_string(m.*p.toggleMember);
                firstToggle = false;
                break;
        }
    }
    return out;
}

std::string povColor(const glm::vec4& c) { return rgb(c); }

std::vector<std::string> writePovFiles(const std::string& scenePath, const Scene& s,
                                       const std::vector<Material>& materials, PovExportOptions o) {
    namespace fs = std::filesystem;
    const fs::path out(scenePath);
    const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
    size_t vertices = 0;
    for (const auto& m : s.meshes) vertices += m.objectPositions.size();
    if (vertices > kPovInlineVertexLimit)
        o.meshInclude = fileNameStem(out.stem().string(), 100) + "_meshes.inc";
    o.textureStem = out.stem().string();
    std::ostringstream scene, meshes;
    writePovScene(scene, &meshes, s, materials, o);
    // The macros and textures first, so the scene never names a file that is not there.
    std::vector<std::string> written = {(dir / o.macrosInclude).string()};
    const TexturePlan textures = planTextures(s, materials, o.textureStem);
    writeTextureFiles(textures, s, dir.string());
    writeTextFileAtomically(written.back(), povMacrosInclude());
    for (const auto& t : textures.files) written.push_back((dir / t.file).string());
    if (!o.meshInclude.empty()) {
        written.push_back((dir / o.meshInclude).string());
        writeTextFileAtomically(written.back(), meshes.str());
    }
    writeTextFileAtomically(scenePath, scene.str());
    written.insert(written.begin(), scenePath);
    return written;
}

glm::vec3 povHighlightHalfVector(const MeshInstance& mesh, const glm::vec3& cameraPosition,
                                 const glm::vec3& L) {
    glm::mat3 normalFromObject = glm::inverseTranspose(glm::mat3(mesh.worldFromObject));
    glm::vec3 best =
        glm::normalize(L + glm::normalize(cameraPosition - glm::vec3(mesh.worldFromObject[3])));
    float bestDot = -2;
    for (size_t v = 0; v < mesh.objectPositions.size(); ++v) {
        glm::vec3 p = glm::vec3(mesh.worldFromObject * glm::vec4(mesh.objectPositions[v], 1));
        glm::vec3 n = glm::normalize(normalFromObject * mesh.objectNormals[v]);
        glm::vec3 V = glm::normalize(cameraPosition - p);
        if (glm::dot(n, V) <= 0) continue;
        glm::vec3 H = glm::normalize(L + V);
        float d = glm::dot(n, H);
        if (d > bestDot) {
            bestDot = d;
            best = H;
        }
    }
    return best;
}

// An orthographic camera: POV-Ray's view is as wide and high as `right` and `up` are long.
static std::string orthographicPovCamera(const FrameSetup& f, glm::vec3 right, glm::vec3 up,
                                         glm::vec3 forward) {
    return "camera {\n  orthographic\n  location " + vec(f.cameraPosition) + "\n  right " +
           vec(right * (2 * f.xmag)) + "\n  up " + vec(up * (2 * f.ymag)) + "\n  direction " +
           vec(forward) + "\n}\n";
}

void writePovScene(std::ostream& out, std::ostream* meshesOut, const Scene& s,
                   const std::vector<Material>& materials, const PovExportOptions& o) {
    const FrameSetup f = computeFrameSetup(s, o.width, o.height, kDefaultShadowMapSize);
    const glm::mat4 worldFromView = glm::inverse(f.viewFromWorld);
    const glm::vec3 right = glm::normalize(glm::vec3(worldFromView[0]));
    const glm::vec3 up = glm::normalize(glm::vec3(worldFromView[1]));
    const glm::vec3 forward = -glm::normalize(glm::vec3(worldFromView[2]));
    const glm::vec3 L = s.light.towardsLight;
    const Bounds b = s.worldBounds();

    out << "// Exported by toonkit from " << commentText(s.path) << " (" << o.width << "x"
        << o.height << ").\n"
        << "// Render: povray +I<this file> +O<image>.png +W" << o.width << " +H" << o.height
        << " -D\n"
        << "// '#version 3.6' with no assumed_gamma turns POV-Ray's gamma correction off, so the\n"
        << "// image holds the HBToon model's own numbers (Unity's Gamma colour space) whatever\n"
        << "// File_Gamma says; POV-Ray reports it as a parse warning. Keep antialiasing off (-A)\n"
        << "// for pixel comparisons.\n"
        << (s.pose.empty()
                ? std::string()
                : "// The meshes are baked in their posed state: " + commentText(s.pose) + ".\n")
        << "#version 3.6;\n"
        << "global_settings { ambient_light 1 max_trace_level 64 }\n"
        << "#include " << includeString(o.macrosInclude) << "\n";
    if (!o.meshInclude.empty()) out << "#include " << includeString(o.meshInclude) << "\n";
    out << "\n// toonkit's camera: the same position, field of view and aspect.\n"
        << (f.orthographic
                ? orthographicPovCamera(f, right, up, forward)
                : "camera {\n  perspective\n  location " + vec(f.cameraPosition) + "\n  right " +
                      vec(right * f.aspect) + "\n  up " + vec(up) + "\n  direction " +
                      vec(forward * (0.5f / std::tan(f.yfov / 2))) + "\n}\n");
    if (o.background)
        out << "background { color rgb " << vec(*o.background) << " }\n";
    else
        out << "background { color rgbt <0, 0, 0, 1> }\n";
    float far = std::max(b.radius(), 1.0f) * 100;
    out << "\n// Light: " << commentText(s.light.rule) << "\n"
        << "// The light is white: its colour x intensity " << vec(s.light.radiance())
        << " is part of each HBToon texture.\n"
        << "#declare TK_LightDir = " << vec(L) << ";\n"
        << "#declare TK_LightColor = " << vec(s.light.radiance()) << ";\n"
        << "light_source { " << vec(b.center()) << " + TK_LightDir * " << num(far)
        << " color rgb 1 parallel point_at " << vec(b.center()) << " }\n";
    const TexturePlan textures = planTextures(s, materials, o.textureStem);
    if (!textures.files.empty())
        out << "\n// Albedo textures (_MainTex), copied beside the scene. interpolate 2 is "
               "bilinear\n"
            << "// between texel centres; hbtoon.inc reads only their colour channels.\n";
    for (size_t k = 0; k < textures.files.size(); ++k)
        out << imageMapDeclaration(textureId(k), textures.files[k].povType,
                                   includeString(textures.files[k].file),
                                   textures.files[k].referencedBy);

    std::ostream& meshes = meshesOut && !o.meshInclude.empty() ? *meshesOut : out;
    if (&meshes != &out)
        meshes << "// Meshes for the toonkit export of " << commentText(s.path)
               << " (world space).\n";
    for (size_t i = 0; i < s.meshes.size(); ++i) {
        const MeshInstance& mesh = s.meshes[i];
        const Material& m = materials[mesh.materialSlot];
        glm::mat3 normalFromObject = glm::inverseTranspose(glm::mat3(mesh.worldFromObject));
        std::vector<glm::vec3> positions(mesh.objectPositions.size()),
            normals(mesh.objectPositions.size());
        for (size_t v = 0; v < positions.size(); ++v) {
            positions[v] = glm::vec3(mesh.worldFromObject * glm::vec4(mesh.objectPositions[v], 1));
            normals[v] = glm::normalize(normalFromObject * mesh.objectNormals[v]);
        }
        // A mirroring transform flips the winding; the hull's inside must stay inside.
        std::vector<uint32_t> indices = mesh.indices;
        if (glm::determinant(glm::mat3(mesh.worldFromObject)) < 0)
            for (size_t t = 0; t < indices.size(); t += 3)
                std::swap(indices[t + 1], indices[t + 2]);
        std::string id = identifier(mesh.name, i);
        // Hard-edged meshes (every triangle's three normals equal) are split by normal, so
        // each flat part gets an exact per-point highlight (HBToon_TextureFlat).
        std::vector<std::pair<glm::vec3, std::vector<uint32_t>>> parts;
        bool flat = true;
        for (size_t t = 0; t < indices.size() && flat; t += 3) {
            const glm::vec3 &a = normals[indices[t]], &b = normals[indices[t + 1]],
                            &c = normals[indices[t + 2]];
            flat = glm::length(a - b) < 1e-5f && glm::length(a - c) < 1e-5f;
        }
        if (flat) {
            for (size_t t = 0; t < indices.size() && parts.size() <= kPovMaxFlatParts; t += 3) {
                const glm::vec3& n = normals[indices[t]];
                auto it = std::find_if(parts.begin(), parts.end(), [&](const auto& p) {
                    return glm::length(p.first - n) < 1e-4f;
                });
                if (it == parts.end()) {
                    parts.push_back({n, {}});
                    it = parts.end() - 1;
                }
                it->second.insert(it->second.end(), {indices[t], indices[t + 1], indices[t + 2]});
            }
        }
        // Each part costs POV-Ray a texture to parse (about 0.1 s): a faceted sphere with a
        // normal per face falls back to one half vector for the whole mesh.
        if (parts.empty() || parts.size() > kPovMaxFlatParts) {
            parts.clear();
            parts.push_back({glm::vec3(0), indices});
        }
        const glm::vec3 H = povHighlightHalfVector(mesh, f.shadingEye, L);
        // A textured mesh's uv_vectors are the texture's, so it goes without the normal-length
        // encoding (HBToon_TextureAtMesh): its highlight uses the renormalised normal.
        const int texFile = textures.byMaterial[mesh.materialSlot];
        std::optional<std::vector<glm::vec2>> uv;
        if (texFile >= 0) uv = meshTextureUv(mesh, *m.mainTex);
        const std::string albedo = texFile >= 0 ? setAlbedo(texFile, *m.mainTex) : "";
        out << "\n// " << commentText(mesh.name) << ": HBToon material " << commentText(m.name)
            << (parts.size() > 1 ? ", hard-edged: " + std::to_string(parts.size()) + " flat parts"
                                 : std::string())
            << "\n";
        for (size_t p = 0; p < parts.size(); ++p) {
            std::string partId = parts.size() > 1 ? id + "_part" + std::to_string(p) : id;
            // A smooth mesh gets the exact per-point N.H (HBToon_TextureAt), a flat part its own.
            // Where vertex normals spread enough for HBToon's unnormalised interpolation to move
            // a highlight (|N| below 1 - 1e-5), the mesh carries uv coordinates that give
            // POV-Ray |N| (HBToon_TextureAtMesh).
            const bool smooth = parts[p].first == glm::vec3(0);
            const bool lengthUV =
                smooth && !uv && maxNormalSpread(normals, parts[p].second) > kPovNormalSpreadForUV;
            writeMesh2(meshes, partId, positions, &normals, parts[p].second, lengthUV,
                       uv ? &*uv : nullptr);
            out << albedo;
            if (smooth)
                out << "object { " << partId << "\n  texture { HBToon_TextureAt"
                    << (lengthUV ? "Mesh(" : "(") << povMaterialArguments(m)
                    << ", TK_LightDir, TK_LightColor, " << vec(f.shadingEye) << ") }\n}\n";
            else
                out << "object { " << partId << "\n  texture { HBToon_TextureFlat("
                    << povMaterialArguments(m) << ", TK_LightDir, TK_LightColor, " << vec(H) << ", "
                    << vec(parts[p].first) << ", " << vec(f.shadingEye) << ") }\n}\n";
        }
        if (m.enableOutline) {
            std::string hullId = id + "_hull";
            std::vector<glm::vec3> hull =
                outlineHullWorldPositions(mesh, m, f.clipFromWorld, f.aspect);
            // Only the hull's back faces as seen from the camera: what toonkit's front-face-culled
            // hull draws. The front faces, transparent in POV-Ray, would let a ray pass through
            // them and then miss the mesh where it lies within POV-Ray's intersection tolerance
            // behind them, showing a back face of the hull there instead: outline-coloured dots
            // on lit surfaces (pov.skinned_posed, pov.outline_modes).
            // POV-Ray's triangle normal is (p1 - p2) x ... the other way round from glTF's
            // counter-clockwise front, so the hull is written clockwise: its normals then
            // point out, and interior_texture is what a ray sees on the hull's back faces.
            std::vector<uint32_t> hullIndices;
            for (size_t t = 0; t < indices.size(); t += 3) {
                const glm::vec3 &a = hull[indices[t]], &b = hull[indices[t + 1]],
                                &c = hull[indices[t + 2]];
                const glm::vec3 towardsCamera = f.orthographic ? -forward : f.cameraPosition - a;
                if (glm::dot(glm::cross(b - a, c - a), towardsCamera) > 0) continue;
                hullIndices.insert(hullIndices.end(), {indices[t], indices[t + 2], indices[t + 1]});
            }
            if (hullIndices.empty()) continue;
            writeMesh2(meshes, hullId, hull, nullptr, hullIndices);
            out << "// Outline hull built by toonkit: _OutlineSpace " << toString(m.outlineSpace)
                << ", _OutlineNormals " << toString(m.outlineNormals) << ", _OutlineSize "
                << num(m.outlineSize) << ", _DepthOffset " << num(m.depthOffset)
                << " (as a move along the camera ray).\n"
                << "object { " << hullId << " HBToon_OutlineTexture(" << rgb(m.outlineColor)
                << ") no_shadow }\n";
        }
    }
}

void writePovLibrary(std::ostream& out, const std::vector<PovLibraryEntry>& entries) {
    out << "// toonkit HBToon material library: " << entries.size()
        << " materials as POV-Ray textures.\n"
        << "// Declare the scene's light (HBToon_LightDir, towards it; HBToon_LightColor) and, "
           "per object if\n"
        << "// you can, HBToon_Half (the half vector at the highlight) before including this "
           "file; see\n"
        << "// hbtoon.inc for the scene setup. Each texture is HBToon_Mat_<name>:\n"
        << "//   object { MyMesh texture { HBToon_Mat_Ball } }\n"
        << "// A textured material (_MainTex) reads its image from textures/ through the "
           "mesh2's\n"
        << "// uv_vectors (glTF's uv: origin top-left); render from this folder or give POV-Ray "
           "+L<it>.\n"
        << "#ifndef (HBToon_Materials_Inc_Temp)\n#declare HBToon_Materials_Inc_Temp = version;\n"
        << "#include \"hbtoon.inc\"\n";
    for (const auto& e : entries) {
        const Material& m = e.material;
        out << "\n// " << commentText(m.name) << " (from " << commentText(e.source) << ")\n";
        if (m.mainTex)
            out << libraryAlbedo("HBToon_Albedo_" + e.id, "textures",
                                 std::filesystem::path(m.mainTex->path).filename().string(),
                                 *m.mainTex);
        out << "#declare HBToon_Mat_" << e.id << " = texture { HBToon_Texture("
            << povMaterialArguments(m) << ", HBToon_LightDir, HBToon_LightColor, HBToon_Half) }\n";
        if (m.enableOutline)
            out << "#declare HBToon_Outline_" << e.id << " = " << povColor(m.outlineColor)
                << ";  // _OutlineSize " << m.outlineSize << ": HBToon_OutlineHull(V, N, F, "
                << m.outlineSize << ", HBToon_Outline_" << e.id << ")\n";
    }
    out << "\n#version HBToon_Materials_Inc_Temp;\n#end\n";
}

}  // namespace toonkit
