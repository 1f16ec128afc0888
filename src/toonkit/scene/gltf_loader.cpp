// The one translation unit that compiles tinygltf.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>

#include "toonkit/material/io.h"
#include "toonkit/scene/accessor.h"
#include "toonkit/scene/deform.h"
#include "toonkit/scene/draco.h"
#include "toonkit/scene/scene.h"
#include "toonkit/scene/topology.h"
#include "toonkit/util/fileutil.h"
#include "toonkit/util/text.h"
#include "toonkit/util/threadpool.h"

namespace toonkit {

namespace {

// Images are not decoded here (the renderer decodes the ones it samples): a data URI's
// decoded bytes are kept as the encoded file; bufferView images are read, bounds-checked,
// in readImages().
bool keepEncodedImage(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
    if (image->bufferView < 0 && bytes && size > 0) image->image.assign(bytes, bytes + size);
    return true;
}

std::string percentDecoded(const std::string& uri) {
    std::string out;
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit((unsigned char)uri[i + 1]) &&
            std::isxdigit((unsigned char)uri[i + 2])) {
            out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += uri[i];
        }
    }
    return out;
}

// Scene::images: external files resolved against the glTF's folder, embedded ones as bytes.
std::vector<SceneImage> readImages(const tinygltf::Model& model, const std::string& path,
                                   const std::string& baseDir) {
    std::vector<SceneImage> out;
    for (size_t i = 0; i < model.images.size(); ++i) {
        const auto& im = model.images[i];
        SceneImage si;
        si.name = im.name.empty() ? "image " + std::to_string(i)
                                  : "image " + std::to_string(i) + " '" + im.name + "'";
        si.mimeType = im.mimeType;
        if (im.bufferView >= 0) {
            if (im.bufferView >= static_cast<int>(model.bufferViews.size()))
                fail(path, si.name + " refers to bufferView " + std::to_string(im.bufferView) +
                               ", which does not exist");
            const auto& view = model.bufferViews[im.bufferView];
            if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()) ||
                view.byteOffset + view.byteLength > model.buffers[view.buffer].data.size())
                fail(path, si.name + ": its bufferView " + std::to_string(im.bufferView) +
                               " lies outside its buffer");
            const auto* d = model.buffers[view.buffer].data.data() + view.byteOffset;
            si.bytes.assign(reinterpret_cast<const char*>(d), view.byteLength);
        } else if (!im.image.empty()) {
            si.bytes.assign(im.image.begin(), im.image.end());
        } else if (im.uri.rfind("data:", 0) == 0) {
            // A data URI whose type tinygltf does not decode (it knows PNG, JPEG, BMP, GIF).
            const size_t comma = im.uri.find(',');
            const std::string header = im.uri.substr(0, comma);
            if (comma == std::string::npos || header.size() < 12 ||
                header.compare(header.size() - 7, 7, ";base64") != 0)
                fail(path,
                     si.name + ": a data URI that is not base64 (" + header.substr(0, 60) + ")");
            si.mimeType = header.substr(5, header.size() - 12);
            si.bytes = tinygltf::base64_decode(im.uri.substr(comma + 1));
        } else if (!im.uri.empty()) {
            si.path = pathRelativeTo(baseDir, percentDecoded(im.uri));
        }
        out.push_back(std::move(si));
    }
    return out;
}

TextureWrap wrapFromGltf(int mode) {
    if (mode == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE) return TextureWrap::ClampToEdge;
    if (mode == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT) return TextureWrap::MirroredRepeat;
    return TextureWrap::Repeat;
}

// KHR_texture_transform as Blender's importer and Khronos's TextureTransformTest apply it:
// u' = cos·sx·u + sin·sy·v + ox, v' = −sin·sx·u + cos·sy·v + oy.
glm::mat3x2 khrTextureTransform(const tinygltf::Value& ext) {
    auto num = [&](const char* key, int i, double fallback) {
        if (!ext.Has(key)) return fallback;
        const auto& v = ext.Get(key);
        if (i < 0) return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
        if (!v.IsArray() || static_cast<int>(v.ArrayLen()) <= i || !v.Get(i).IsNumber())
            return fallback;
        return v.Get(i).GetNumberAsDouble();
    };
    const double r = num("rotation", -1, 0), sx = num("scale", 0, 1), sy = num("scale", 1, 1);
    const double ox = num("offset", 0, 0), oy = num("offset", 1, 0);
    const double c = std::cos(r), s = std::sin(r);
    return glm::mat3x2(glm::vec2(c * sx, -s * sx), glm::vec2(s * sy, c * sy), glm::vec2(ox, oy));
}

// pbrMetallicRoughness.baseColorTexture as a TextureRef; none when the material has none.
std::optional<TextureRef> baseColorTexture(const tinygltf::Model& model, int materialIndex,
                                           const std::string& slotName, const std::string& path,
                                           const std::vector<SceneImage>& images) {
    const auto& info = model.materials[materialIndex].pbrMetallicRoughness.baseColorTexture;
    if (info.index < 0) return std::nullopt;
    const std::string who = path + ": material '" + slotName + "' baseColorTexture";
    if (info.index >= static_cast<int>(model.textures.size()))
        fail(path, "material '" + slotName + "' refers to texture " + std::to_string(info.index) +
                       ", which does not exist");
    const auto& tex = model.textures[info.index];
    if (tex.source < 0 || tex.source >= static_cast<int>(images.size()))
        fail(path, "texture " + std::to_string(info.index) + " (of material '" + slotName +
                       "') has no image toonkit can read (source " + std::to_string(tex.source) +
                       ")");
    TextureRef ref;
    ref.gltfImage = tex.source;
    ref.path = images[tex.source].path;
    ref.texCoord = info.texCoord;
    ref.referencedBy = who;
    if (tex.sampler >= 0 && tex.sampler < static_cast<int>(model.samplers.size())) {
        ref.wrapS = wrapFromGltf(model.samplers[tex.sampler].wrapS);
        ref.wrapT = wrapFromGltf(model.samplers[tex.sampler].wrapT);
    }
    auto ext = info.extensions.find("KHR_texture_transform");
    if (ext != info.extensions.end()) {
        ref.gltfTransform = khrTextureTransform(ext->second);
        if (ext->second.Has("texCoord") && ext->second.Get("texCoord").IsNumber())
            ref.texCoord = ext->second.Get("texCoord").GetNumberAsInt();
    }
    return ref;
}

std::string oneLine(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    for (auto& c : s)
        if (c == '\n') c = ';';
    return s;
}

class Loader {
  public:
    Loader(const tinygltf::Model& model, const std::string& path, Diagnostics& diag)
        : model_(model), path_(path), diag_(diag) {}

    // Records an unused feature of the file for warnUnused(): one line per feature.
    void drop(const std::string& feature, const std::string& object) {
        for (auto& d : dropped_)
            if (d.first == feature) {
                for (const auto& o : d.second)
                    if (o == object) return;
                d.second.push_back(object);
                return;
            }
        dropped_.push_back({feature, {object}});
    }

    void addPrimitive(Scene& scene, const tinygltf::Node& node, int meshIndex, int primIndex,
                      const glm::dmat4& worldFromObject) {
        using namespace gltf_ct;
        const auto& mesh = model_.meshes[meshIndex];
        const auto& prim = mesh.primitives[primIndex];
        std::string label = "mesh " + std::to_string(meshIndex) +
                            (mesh.name.empty() ? "" : " '" + mesh.name + "'") + " primitive " +
                            std::to_string(primIndex);
        const std::string objectName =
            node.name.empty() ? (mesh.name.empty() ? label : mesh.name) : node.name;
        int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            mode != TINYGLTF_MODE_TRIANGLE_FAN) {
            drop("points and lines are not drawn (toonkit draws triangles)",
                 "'" + objectName + "' (" + label + ")");
            return;
        }
        for (const auto& [attr, acc] : prim.attributes)
            if (attr.rfind("COLOR_", 0) == 0)
                drop("vertex colours are not used (HBToon has no vertex colour input)",
                     "'" + objectName + "'");
        auto posIt = prim.attributes.find("POSITION");
        if (posIt == prim.attributes.end()) fail(path_, label + " has no POSITION");
        // Every instance holds its own copy, so the cap counts instanced vertices.
        if (posIt->second >= 0 && posIt->second < static_cast<int>(model_.accessors.size())) {
            instancedVertices_ += model_.accessors[posIt->second].count;
            if (instancedVertices_ > kMaxSceneVertices)
                fail(path_, "the scene instances more than " + std::to_string(kMaxSceneVertices) +
                                " vertices, the cap on what one render may take");
        }
        MeshInstance inst;
        inst.name = objectName;
        // Positions and normals in double until they are rebased (rebaseObject()).
        std::vector<glm::dvec3> positions, normals;
        {
            std::vector<float> f =
                reader_.readFloats(posIt->second, TINYGLTF_TYPE_VEC3,
                                   {kFloat, kByte, kUByte, kShort, kUShort}, label + " POSITION");
            positions.resize(f.size() / 3);
            forBlocks(positions.size(), kBlock, pool_, [&](size_t first, size_t count) {
                for (size_t i = first; i < first + count; ++i)
                    positions[i] = glm::dvec3(f[3 * i], f[3 * i + 1], f[3 * i + 2]);
            });
        }
        const size_t vertexCount = positions.size();
        auto nIt = prim.attributes.find("NORMAL");
        const bool hasNormals = nIt != prim.attributes.end();
        if (hasNormals) {
            std::vector<float> f = reader_.readFloats(nIt->second, TINYGLTF_TYPE_VEC3,
                                                      {kFloat, kByte, kShort}, label + " NORMAL");
            if (f.size() / 3 != vertexCount)
                fail(path_, label + ": NORMAL has " + std::to_string(f.size() / 3) +
                                " elements, POSITION " + std::to_string(vertexCount));
            normals.resize(vertexCount);
            forBlocks(vertexCount, kBlock, pool_, [&](size_t first, size_t count) {
                for (size_t i = first; i < first + count; ++i)
                    normals[i] = glm::dvec3(f[3 * i], f[3 * i + 1], f[3 * i + 2]);
            });
        }
        std::vector<std::vector<glm::vec2>> texcoords = readTexcoords(prim, label, vertexCount);
        if (!prim.targets.empty()) {
            const auto& weights = !node.weights.empty() ? node.weights : mesh.weights;
            if (applyMorphTargets(reader_, prim, weights, label, positions,
                                  hasNormals ? &normals : nullptr))
                posed_.push_back("'" + objectName + "' morphed");
        }
        glm::dmat4 world = worldFromObject;
        if (node.skin >= 0) {
            applySkin(reader_, model_, prim, node.skin, nodeWorld_, path_, label, positions,
                      hasNormals ? &normals : nullptr);
            world = glm::dmat4(
                1);  // the skin's joints place the mesh; the node's own transform does not apply
            posed_.push_back("'" + objectName + "' skinned");
        }

        std::vector<uint32_t> raw;
        if (prim.indices >= 0) {
            raw = reader_.readUints(prim.indices, TINYGLTF_TYPE_SCALAR, {kUByte, kUShort, kUInt},
                                    label + " indices");
            // The largest index first (a maximum vectorizes), the one to name only if needed.
            uint32_t largest = 0;
            for (const uint32_t v : raw) largest = std::max(largest, v);
            if (largest >= vertexCount)
                for (size_t i = 0; i < raw.size(); ++i)
                    if (raw[i] >= vertexCount)
                        fail(path_, label + " index " + std::to_string(i) + " is " +
                                        std::to_string(raw[i]) + ", but there are only " +
                                        std::to_string(vertexCount) + " vertices");
        } else {
            raw.resize(vertexCount);
            for (uint32_t i = 0; i < vertexCount; ++i) raw[i] = i;
        }
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (raw.size() % 3)
                diag_.warn(path_ + ": " + label +
                           " has a vertex count that is not a multiple of 3; the rest is ignored");
            raw.resize(raw.size() / 3 * 3);
            inst.indices = std::move(raw);
        } else {
            for (size_t i = 2; i < raw.size(); ++i) {
                if (mode == TINYGLTF_MODE_TRIANGLE_FAN)
                    inst.indices.insert(inst.indices.end(), {raw[0], raw[i - 1], raw[i]});
                else if (i % 2 == 0)
                    inst.indices.insert(inst.indices.end(), {raw[i - 2], raw[i - 1], raw[i]});
                else
                    inst.indices.insert(inst.indices.end(), {raw[i - 1], raw[i - 2], raw[i]});
            }
        }

        if (!hasNormals) {
            // The glTF spec: without NORMAL, flat normals. Each triangle gets its own three
            // vertices, with its face normal (computed on the posed positions).
            std::vector<glm::dvec3> flatPositions(inst.indices.size());
            normals.assign(inst.indices.size(), glm::dvec3(0, 0, 1));
            for (size_t t = 0; t < inst.indices.size(); t += 3) {
                const glm::dvec3 a = positions[inst.indices[t]], b = positions[inst.indices[t + 1]],
                                 c = positions[inst.indices[t + 2]];
                const glm::dvec3 face = glm::cross(b - a, c - a);
                const double len = glm::length(face);
                for (int k = 0; k < 3; ++k) {
                    flatPositions[t + k] = positions[inst.indices[t + k]];
                    if (len > 0) normals[t + k] = face / len;
                }
            }
            positions = std::move(flatPositions);
            for (auto& set : texcoords) {
                if (set.empty()) continue;
                std::vector<glm::vec2> flat(inst.indices.size());
                for (size_t i = 0; i < inst.indices.size(); ++i) flat[i] = set[inst.indices[i]];
                set = std::move(flat);
            }
            for (size_t i = 0; i < inst.indices.size(); ++i)
                inst.indices[i] = static_cast<uint32_t>(i);
            diag_.note(path_ + ": " + label +
                       " has no NORMAL; flat normals, as the glTF spec says");
        }
        pendingWorld_.push_back(rebaseObject(positions, world));
        inst.objectPositions.resize(positions.size());
        inst.objectNormals.resize(normals.size());
        forBlocks(positions.size(), kBlock, pool_, [&](size_t first, size_t count) {
            for (size_t i = first; i < first + count; ++i)
                inst.objectPositions[i] = glm::vec3(positions[i]);
            for (size_t i = first; i < std::min(first + count, normals.size()); ++i)
                inst.objectNormals[i] = glm::vec3(normals[i]);
        });
        inst.texcoords = std::move(texcoords);
        if (hasNormals) repairNormals(inst, label);

        const size_t triangles = inst.indices.size() / 3;
        std::vector<size_t> degenerateIn((triangles + kBlock - 1) / kBlock, 0);
        forBlocks(triangles, kBlock, pool_, [&](size_t first, size_t count) {
            size_t d = 0;
            for (size_t t = first; t < first + count; ++t) {
                const auto& a = inst.objectPositions[inst.indices[3 * t]];
                const auto& b = inst.objectPositions[inst.indices[3 * t + 1]];
                const auto& c = inst.objectPositions[inst.indices[3 * t + 2]];
                const glm::vec3 n = glm::cross(b - a, c - a);
                d += glm::dot(n, n) == 0;  // length() == 0, without the root
            }
            degenerateIn[first / kBlock] = d;
        });
        size_t degenerate = 0;
        for (const size_t d : degenerateIn) degenerate += d;
        if (degenerate)
            diag_.note(path_ + ": " + label + " has " + std::to_string(degenerate) +
                       " degenerate triangle(s); they draw nothing");

        std::string slotName;
        glm::vec4 baseColor(1);
        std::optional<TextureRef> texture;
        std::string alphaMode = "OPAQUE";
        if (prim.material >= 0) {
            if (prim.material >= static_cast<int>(model_.materials.size()))
                fail(path_, label + " refers to material " + std::to_string(prim.material) +
                                ", which does not exist");
            const auto& gm = model_.materials[prim.material];
            slotName = gm.name.empty() ? "material" + std::to_string(prim.material) : gm.name;
            const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
            if (f.size() == 4) baseColor = glm::vec4(f[0], f[1], f[2], f[3]);
            texture = baseColorTexture(model_, prim.material, slotName, path_, scene.images);
            if (!gm.alphaMode.empty()) alphaMode = gm.alphaMode;
            if (texture) requireTexcoords(inst, texture->texCoord, label, slotName);
        }
        inst.materialSlot = -1;
        for (size_t s = 0; s < scene.materialSlots.size(); ++s)
            if (scene.materialSlots[s].name == slotName) inst.materialSlot = static_cast<int>(s);
        if (inst.materialSlot < 0) {
            inst.materialSlot = static_cast<int>(scene.materialSlots.size());
            scene.materialSlots.push_back({slotName, baseColor, texture, alphaMode});
        }
        deriveTopology(inst, pool_);
        if (inst.reordered)
            diag_.note(path_ + ": " + label +
                       ": triangles and vertices put in a local order at load (the file's "
                       "order spreads each run of 64 triangles over the mesh)");
        // HBToon culls back faces; on a closed surface (or one closed once its seams are
        // welded) they are hidden anyway, on an open one (a plane, a cloth, a shell with holes)
        // a glTF viewer shows them.
        if (!inst.closedForShadows() && prim.material >= 0 &&
            model_.materials[prim.material].doubleSided)
            drop(
                "doubleSided is not honoured (HBToon culls back faces): the back of these "
                "open surfaces is not drawn",
                "'" + objectName + "' (material '" + slotName + "')");
        if (!inst.indices.empty())
            scene.meshes.push_back(std::move(inst));
        else
            pendingWorld_.pop_back();
    }

    // A texture's TEXCOORD set the primitive lacks: every vertex samples (0, 0), as GPUs
    // read a missing attribute as zeros, with a warning.
    void requireTexcoords(MeshInstance& inst, int set, const std::string& label,
                          const std::string& slotName) {
        if (set < 0 || set > 255)
            fail(path_, label + ": texCoord " + std::to_string(set) + " is out of range");
        if (static_cast<int>(inst.texcoords.size()) <= set) inst.texcoords.resize(set + 1);
        if (!inst.texcoords[set].empty()) return;
        drop("textured primitives without the texture's TEXCOORD set sample texel (0, 0)",
             "'" + inst.name + "' (" + label + ", material '" + slotName + "', TEXCOORD_" +
                 std::to_string(set) + ")");
        inst.texcoords[set].assign(inst.objectPositions.size(), glm::vec2(0));
    }

    // TEXCOORD_0, _1, … (every component type the spec and KHR_mesh_quantization allow,
    // normalised); a set the primitive lacks stays empty.
    std::vector<std::vector<glm::vec2>> readTexcoords(const tinygltf::Primitive& prim,
                                                      const std::string& label,
                                                      size_t vertexCount) const {
        using namespace gltf_ct;
        std::vector<std::vector<glm::vec2>> sets;
        for (const auto& [attr, acc] : prim.attributes) {
            if (attr.rfind("TEXCOORD_", 0) != 0) continue;
            const std::string n = attr.substr(9);
            if (n.empty() || n.size() > 3 || n.find_first_not_of("0123456789") != std::string::npos)
                continue;
            const size_t set = std::stoul(n);
            std::vector<float> f =
                reader_.readFloats(acc, TINYGLTF_TYPE_VEC2,
                                   {kFloat, kByte, kUByte, kShort, kUShort}, label + " " + attr);
            if (f.size() / 2 != vertexCount)
                fail(path_, label + ": " + attr + " has " + std::to_string(f.size() / 2) +
                                " elements, POSITION " + std::to_string(vertexCount));
            if (sets.size() <= set) sets.resize(set + 1);
            sets[set].resize(vertexCount);
            for (size_t i = 0; i < vertexCount; ++i) sets[set][i] = {f[2 * i], f[2 * i + 1]};
        }
        return sets;
    }

    // Area-weighted over shared vertices.
    static std::vector<glm::vec3> computedNormals(const MeshInstance& inst) {
        std::vector<glm::vec3> computed(inst.objectPositions.size(), glm::vec3(0));
        for (size_t t = 0; t < inst.indices.size(); t += 3) {
            uint32_t i0 = inst.indices[t], i1 = inst.indices[t + 1], i2 = inst.indices[t + 2];
            glm::vec3 face = glm::cross(inst.objectPositions[i1] - inst.objectPositions[i0],
                                        inst.objectPositions[i2] - inst.objectPositions[i0]);
            computed[i0] += face;
            computed[i1] += face;
            computed[i2] += face;
        }
        for (auto& c : computed) {
            float len = glm::length(c);
            c = len > 0 ? c / len : glm::vec3(0, 0, 1);
        }
        return computed;
    }

    // Computes missing normals and repairs zero or non-finite ones the same way, saying so.
    void repairNormals(MeshInstance& inst, const std::string& label) {
        const size_t n = inst.objectPositions.size();
        if (inst.objectNormals.empty()) {
            inst.objectNormals = computedNormals(inst);
            diag_.note(path_ + ": " + label + " has no NORMAL; computed smooth vertex normals");
            return;
        }
        // In blocks on the pool: every normal of non-zero length normalized, the others listed;
        // those are replaced by computed ones, computed only when some normal needs it (a
        // 1M-triangle mesh seldom does).
        std::vector<std::vector<uint32_t>> zero((n + kBlock - 1) / kBlock);
        forBlocks(n, kBlock, pool_, [&](size_t first, size_t count) {
            for (size_t i = first; i < first + count; ++i) {
                const float len = glm::length(inst.objectNormals[i]);
                if (len > 1e-12f)
                    inst.objectNormals[i] /= len;
                else
                    zero[first / kBlock].push_back(static_cast<uint32_t>(i));
            }
        });
        std::vector<glm::vec3> computed;
        size_t repaired = 0;
        for (const auto& block : zero)
            for (const uint32_t i : block) {
                if (computed.empty()) computed = computedNormals(inst);
                inst.objectNormals[i] = computed[i];
                ++repaired;
            }
        if (repaired)
            diag_.warn(path_ + ": " + label + " has " + std::to_string(repaired) +
                       " zero-length normal(s); replaced by computed ones");
    }

    // Positions of one primitive, far from its own origin (vertex data itself at 1e5), are
    // rebased to their centre in double, so that float keeps their detail; returns the
    // object's new world matrix. Near ones are kept as they are, bit for bit.
    static glm::dmat4 rebaseObject(std::vector<glm::dvec3>& positions, const glm::dmat4& world) {
        if (positions.empty()) return world;
        glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        for (const auto& p : positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
        const glm::dvec3 c = (lo + hi) * 0.5;
        const double radius = glm::length(hi - lo) * 0.5;
        if (!(glm::length(c) > kRebaseRatio * radius)) return world;
        for (auto& p : positions) p -= c;
        return world * glm::translate(glm::dmat4(1), c);
    }

    void visit(Scene& scene, int nodeIndex, const glm::dmat4& parent, int depth) {
        if (nodeIndex < 0 || nodeIndex >= static_cast<int>(model_.nodes.size()))
            fail(path_, "node " + std::to_string(nodeIndex) + " does not exist");
        if (depth > 1000) fail(path_, "the node hierarchy is deeper than 1000 or has a cycle");
        if (++visits_ > kMaxNodeVisits)
            fail(path_, "the node hierarchy instances more than " + std::to_string(kMaxNodeVisits) +
                            " nodes (shared children nested too deep); refused");
        const auto& node = model_.nodes[nodeIndex];
        glm::dmat4 world = parent * nodeLocalMatrix(node);
        bool finite = true;
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r)
                finite &= std::isfinite(world[c][r]) && std::abs(world[c][r]) < 1e30;
        if (!finite)
            fail(path_,
                 "node " + std::to_string(nodeIndex) + " has a transform that is not finite");
        if (node.mesh >= 0 && node.skin < 0 &&
            std::abs(glm::determinant(glm::dmat3(world))) < 1e-30) {
            diag_.warn(path_ + ": node " + std::to_string(nodeIndex) +
                       (node.name.empty() ? "" : " '" + node.name + "'") +
                       " has a degenerate transform (a scale of 0); its mesh is skipped");
        } else if (node.mesh >= 0) {
            if (node.mesh >= static_cast<int>(model_.meshes.size()))
                fail(path_, "node " + std::to_string(nodeIndex) + " refers to mesh " +
                                std::to_string(node.mesh) + ", which does not exist");
            for (size_t p = 0; p < model_.meshes[node.mesh].primitives.size(); ++p)
                addPrimitive(scene, node, node.mesh, static_cast<int>(p), world);
        }
        if (node.camera >= 0 && node.camera < static_cast<int>(model_.cameras.size()))
            cameras_.push_back({nodeIndex, node.camera, world});
        auto ext = node.extensions.find("KHR_lights_punctual");
        if (ext != node.extensions.end() && ext->second.Has("light")) {
            int li = ext->second.Get("light").GetNumberAsInt();
            if (li >= 0 && li < static_cast<int>(model_.lights.size()))
                lights_.push_back({nodeIndex, li, world});
        }
        for (int child : node.children) visit(scene, child, world, depth + 1);
    }

    struct Placed {
        int node, index;  // the node, and the camera or light it holds
        glm::dmat4 world;
    };
    // A far-away scene (its camera or bounds more than this many radii from the origin) is
    // rebased so that the camera, or the bounds' centre, is the origin.
    static constexpr double kRebaseRatio = 64;
    static constexpr size_t kMaxNodeVisits = 1000000;
    static constexpr size_t kMaxSceneVertices = 60000000;
    size_t instancedVertices_ = 0;
    size_t visits_ = 0;
    std::vector<Placed> cameras_, lights_;
    std::vector<glm::dmat4> pendingWorld_;  // per scene.meshes entry, before the scene is rebased
    std::vector<glm::dmat4> nodeWorld_;     // every node's world matrix, for the joints of skins
    std::vector<std::pair<std::string, std::vector<std::string>>> dropped_;
    ThreadPool* pool_ = nullptr;
    static constexpr size_t kBlock = 1 << 16;  // vertices or triangles a task of pool_
    std::vector<std::string> posed_;

  private:
    const tinygltf::Model& model_;
    std::string path_;
    Diagnostics& diag_;
    AccessorReader reader_{model_, path_};
};

glm::mat4 withoutScale(const glm::mat4& m) {
    glm::mat4 r(1);
    for (int c = 0; c < 3; ++c) r[c] = glm::vec4(glm::normalize(glm::vec3(m[c])), 0);
    r[3] = m[3];
    return r;
}

// --camera NAME|INDEX (empty: the lowest-index camera a node uses); null when none.
const Loader::Placed* chooseCamera(const tinygltf::Model& model,
                                   const std::vector<Loader::Placed>& placed,
                                   const std::string& wanted, const std::string& path) {
    const Loader::Placed* best = nullptr;
    if (wanted.empty()) {
        for (const auto& p : placed)
            if (!best || p.index < best->index) best = &p;
        return best;
    }
    for (const auto& p : placed)
        if (!best && (model.cameras[p.index].name == wanted || model.nodes[p.node].name == wanted))
            best = &p;
    if (!best && wanted.find_first_not_of("0123456789") == std::string::npos && wanted.size() < 9)
        for (const auto& p : placed)
            if (!best && p.index == std::stoi(wanted)) best = &p;
    if (!best) {
        std::string names;
        for (const auto& p : placed)
            names +=
                (names.empty() ? "" : ", ") + std::to_string(p.index) +
                (model.cameras[p.index].name.empty() ? ""
                                                     : " '" + model.cameras[p.index].name + "'");
        fail(path,
             "--camera " + wanted +
                 ": no camera of that name or index is used by a node of the scene (it has: " +
                 (names.empty() ? "none" : names) + ")");
    }
    return best;
}

// One warning line per glTF feature the frame does not use, naming what it affects.
void warnUnusedFeatures(const tinygltf::Model& model, const std::string& path,
                        std::vector<std::pair<std::string, std::vector<std::string>>> dropped,
                        Diagnostics& diag) {
    auto add = [&](const std::string& feature, const std::string& object) {
        for (auto& d : dropped)
            if (d.first == feature) {
                d.second.push_back(object);
                return;
            }
        dropped.push_back({feature, {object}});
    };
    for (size_t m = 0; m < model.materials.size(); ++m) {
        const auto& mat = model.materials[m];
        const std::string name =
            "'" + (mat.name.empty() ? "material" + std::to_string(m) : mat.name) + "'";
        const auto& pbr = mat.pbrMetallicRoughness;
        std::string unusedTextures;
        auto unused = [&](int index, const char* what) {
            if (index >= 0)
                unusedTextures += (unusedTextures.empty() ? "" : ", ") + std::string(what);
        };
        unused(pbr.metallicRoughnessTexture.index, "metallicRoughness");
        unused(mat.normalTexture.index, "normal");
        unused(mat.occlusionTexture.index, "occlusion");
        unused(mat.emissiveTexture.index, "emissive");
        if (!unusedTextures.empty())
            add("normal, occlusion, emissive and metallicRoughness textures are not used "
                "(HBToon's one texture is the albedo, baseColorTexture)",
                "material " + name + " (" + unusedTextures + ")");
        // A glowing material (Blender exports Emission so) looks unlit-dark in HBToon. With an
        // emissive texture the factor is its multiplier, and the texture is named above.
        const auto& e = mat.emissiveFactor;
        if (mat.emissiveTexture.index < 0 && e.size() == 3 && (e[0] > 0 || e[1] > 0 || e[2] > 0)) {
            std::ostringstream factor;
            factor << e[0] << ", " << e[1] << ", " << e[2];
            add("emissiveFactor is not used (HBToon has no emission term)",
                "material " + name + " (" + factor.str() + ")");
        }
        // toonkit samples the full-size image bilinearly: a pixel-art texture asks for NEAREST
        // magnification, and Blender's exporter (among others) for mipmaps when minified.
        const int baseTex = pbr.baseColorTexture.index;
        if (baseTex >= 0 && baseTex < static_cast<int>(model.textures.size())) {
            const int sampler = model.textures[baseTex].sampler;
            const std::string texture =
                "material " + name + " (texture " + std::to_string(baseTex) + ")";
            if (sampler >= 0 && sampler < static_cast<int>(model.samplers.size())) {
                const tinygltf::Sampler& s = model.samplers[sampler];
                if (s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST)
                    add("the sampler's magFilter NEAREST is not used (toonkit samples textures "
                        "bilinearly)",
                        texture);
                if (s.minFilter >= TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST &&
                    s.minFilter <= TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR)
                    add("the sampler's mipmapped minFilter is not used (toonkit samples the "
                        "full-size texture bilinearly)",
                        texture);
            }
        }
        if (mat.alphaMode == "MASK" || mat.alphaMode == "BLEND")
            add("alphaMode MASK and BLEND are drawn opaque (toonkit ignores texture and colour "
                "alpha)",
                "material " + name + " (" + mat.alphaMode + ")");
        for (const auto& [ext, value] : mat.extensions)
            add("the material extension " + ext + " is not used", "material " + name);
    }
    const int shown = model.defaultScene >= 0 ? model.defaultScene : 0;
    for (size_t s = 0; s < model.scenes.size(); ++s)
        if (static_cast<int>(s) != shown)
            add("scenes other than the default one (scene " + std::to_string(shown) +
                    ") are not drawn",
                "scene " + std::to_string(s) +
                    (model.scenes[s].name.empty() ? "" : " '" + model.scenes[s].name + "'"));
    // Every other extension the file uses, with the objects that carry it (a material's are
    // named above); "the whole file" when only the root, or nothing toonkit reads, has it.
    static const char* kUsed[] = {
        "KHR_lights_punctual",
        "KHR_mesh_quantization",
        "KHR_draco_mesh_compression",
        "KHR_texture_transform",
#if defined(TOONKIT_HAVE_MESHOPT)
        "EXT_meshopt_compression",
#endif
    };
    for (const auto& ext : model.extensionsUsed) {
        bool known = false;
        for (const char* k : kUsed) known |= ext == k;
        if (known) continue;
        bool onMaterial = false;
        for (const auto& mat : model.materials) onMaterial |= mat.extensions.count(ext) > 0;
        std::vector<std::string> carriers;
        auto named = [](const std::string& kind, size_t i, const std::string& name) {
            return kind + " " + std::to_string(i) + (name.empty() ? "" : " '" + name + "'");
        };
        // Objects of one kind whose own extensions hold `ext`.
        auto carried = [&](const char* kind, const auto& objects) {
            for (size_t i = 0; i < objects.size(); ++i)
                if (objects[i].extensions.count(ext))
                    carriers.push_back(named(kind, i, objects[i].name));
        };
        carried("node", model.nodes);
        for (size_t i = 0; i < model.meshes.size(); ++i) {
            const auto& mesh = model.meshes[i];
            if (mesh.extensions.count(ext)) carriers.push_back(named("mesh", i, mesh.name));
            for (size_t p = 0; p < mesh.primitives.size(); ++p)
                if (mesh.primitives[p].extensions.count(ext))
                    carriers.push_back(named("mesh", i, mesh.name) + " primitive " +
                                       std::to_string(p));
        }
        carried("texture", model.textures);
        carried("image", model.images);
        for (size_t i = 0; i < model.animations.size(); ++i) {
            bool has = model.animations[i].extensions.count(ext) > 0;
            for (const auto& c : model.animations[i].channels)
                has |= c.target_extensions.count(ext) > 0;
            if (has) carriers.push_back(named("animation", i, model.animations[i].name));
        }
        carried("camera", model.cameras);
        carried("skin", model.skins);
        // Declared but on no material: a material extension then changes nothing.
        if (carriers.empty() && !onMaterial &&
            (model.extensions.count(ext) || ext.rfind("KHR_materials_", 0) != 0))
            carriers.push_back("the whole file");
        for (const auto& c : carriers) add("the extension " + ext + " is not used", c);
    }
    for (const auto& [feature, objects] : dropped) {
        std::string list;
        for (size_t i = 0; i < objects.size() && i < 12; ++i) list += (i ? ", " : "") + objects[i];
        if (objects.size() > 12) list += " and " + std::to_string(objects.size() - 12) + " more";
        diag.warn(path + ": " + feature + ": " + list);
    }
}

// `releasableInput`, when given, is `bytesIn` itself, freed once tinygltf holds its own copy
// of the buffers: the meshes built next then reuse its memory instead of faulting in fresh
// pages (28 MB for the seamed headline scene).
Scene loadGltfBytes(const std::string& bytesIn, std::string* releasableInput,
                    const std::string& path, const std::string& baseDir, bool binary,
                    const SceneLoadOptions& options, Diagnostics& diag) {
    if (bytesIn.empty()) fail(path, "empty file, not a glTF scene");
    GltfPrepass prepass = prepareGltf(bytesIn, binary, path);
    const std::string& bytes = prepass.bytes(bytesIn);
    tinygltf::TinyGLTF gltf;
    gltf.SetImageLoader(keepEncodedImage, nullptr);
    tinygltf::Model model;
    std::string err, warn;
    bool ok = false;
    try {
        const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
        ok = binary ? gltf.LoadBinaryFromMemory(&model, &err, &warn, data,
                                                static_cast<unsigned int>(bytes.size()), baseDir)
                    : gltf.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                               static_cast<unsigned int>(bytes.size()), baseDir);
    } catch (const std::exception& e) {
        fail(path, std::string("not a valid glTF file: ") + e.what());
    }
    if (!warn.empty()) diag.warn(path + ": " + oneLine(warn));
    if (!ok)
        fail(path, "cannot load glTF: " +
                       oneLine(err.empty() ? "tinygltf refused it without saying why (the Khronos "
                                             "glTF validator names the problem)"
                                           : err));
    std::string().swap(prepass.rewritten);
    if (releasableInput) std::string().swap(*releasableInput);  // bytesIn is gone from here

    checkRequiredExtensions(model, path);
    restoreBufferlessIndices(model, prepass);
    decodeMeshoptBufferViews(model, prepass, path);
    decodeDracoPrimitives(model, prepass, path);
    const std::string animated =
        applyAnimation(model, {options.animation, options.time}, path, diag);
    if (!animated.empty()) diag.note(path + ": " + animated);

    Scene scene;
    scene.path = path;
    scene.generator = model.asset.generator;
    scene.images = readImages(model, path, baseDir);
    Loader loader(model, path, diag);
    loader.pool_ = options.pool;
    if (!model.skins.empty()) loader.nodeWorld_ = nodeWorldMatrices(model, path);
    std::vector<int> roots;
    int sceneIndex = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (sceneIndex < static_cast<int>(model.scenes.size())) {
        roots = model.scenes[sceneIndex].nodes;
    } else {
        std::vector<bool> isChild(model.nodes.size());
        for (const auto& n : model.nodes)
            for (int c : n.children)
                if (c >= 0 && c < static_cast<int>(isChild.size())) isChild[c] = true;
        for (size_t i = 0; i < model.nodes.size(); ++i)
            if (!isChild[i]) roots.push_back(static_cast<int>(i));
    }
    for (int r : roots) loader.visit(scene, r, glm::dmat4(1), 0);
    if (scene.meshes.empty()) {
        // Say what was there instead: a file of points or lines is not an empty file.
        std::string skipped;
        for (const auto& [feature, objects] : loader.dropped_)
            if (feature.rfind("points and lines", 0) == 0)
                skipped = " (" + std::to_string(objects.size()) + " primitive" +
                          (objects.size() == 1 ? "" : "s") +
                          " of points or lines, which toonkit does not draw: " + objects.front() +
                          (objects.size() > 1 ? ", …" : "") + ")";
        fail(path, "the scene has no triangle meshes to draw" + skipped);
    }
    warnUnusedFeatures(model, path, loader.dropped_, diag);
    scene.pose = animated;
    if (!loader.posed_.empty()) {
        std::string list;
        for (const auto& p : loader.posed_) list += (list.empty() ? "" : ", ") + p;
        diag.note(path + ": posed meshes: " + list);
        scene.pose += (scene.pose.empty() ? "" : "; ") + list;
    }

    const Loader::Placed* cam = chooseCamera(model, loader.cameras_, options.camera, path);
    // Rebasing: a scene far from the origin gets the camera (or, without one, the bounds'
    // centre) as its origin, in double, before its matrices become float.
    {
        glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        for (size_t m = 0; m < scene.meshes.size(); ++m) {
            Bounds ob;
            for (const auto& p : scene.meshes[m].objectPositions) ob.extend(p);
            for (int i = 0; i < 8; ++i) {
                glm::dvec3 c((i & 1) ? ob.hi.x : ob.lo.x, (i & 2) ? ob.hi.y : ob.lo.y,
                             (i & 4) ? ob.hi.z : ob.lo.z);
                glm::dvec3 w(loader.pendingWorld_[m] * glm::dvec4(c, 1));
                lo = glm::min(lo, w);
                hi = glm::max(hi, w);
            }
        }
        const double radius = std::max(glm::length(hi - lo) * 0.5, 1e-300);
        const glm::dvec3 candidate = cam ? glm::dvec3(cam->world[3]) : (lo + hi) * 0.5;
        if (glm::length(candidate) > Loader::kRebaseRatio * radius) scene.worldOrigin = candidate;
        const glm::dmat4 rebased = glm::translate(glm::dmat4(1), -scene.worldOrigin);
        for (size_t m = 0; m < scene.meshes.size(); ++m)
            scene.meshes[m].worldFromObject = glm::mat4(rebased * loader.pendingWorld_[m]);
        if (scene.worldOrigin != glm::dvec3(0))
            diag.note(path + ": the scene is far from the origin; rebased to (" +
                      std::to_string(scene.worldOrigin.x) + ", " +
                      std::to_string(scene.worldOrigin.y) + ", " +
                      std::to_string(scene.worldOrigin.z) + ") in double precision");
    }

    if (cam) {
        const auto& c = model.cameras[cam->index];
        const glm::dmat4 world = glm::translate(glm::dmat4(1), -scene.worldOrigin) * cam->world;
        const std::string name =
            "camera " + std::to_string(cam->index) + (c.name.empty() ? "" : " '" + c.name + "'");
        scene.camera.fromFile = true;
        for (int k = 0; k < 3; ++k)
            if (!(glm::length(glm::dvec3(world[k])) > 1e-12))
                fail(path, "the camera's node has a degenerate transform (a scale of 0)");
        scene.camera.worldFromCamera = withoutScale(glm::mat4(world));
        if (c.type == "orthographic") {
            const auto& o = c.orthographic;
            scene.camera.orthographic = true;
            scene.camera.xmag = static_cast<float>(std::abs(o.xmag));
            scene.camera.ymag = static_cast<float>(std::abs(o.ymag));
            scene.camera.znear = static_cast<float>(o.znear);
            scene.camera.zfar = static_cast<float>(o.zfar);
            if (!(scene.camera.xmag > 0 && scene.camera.ymag > 0 &&
                  std::isfinite(scene.camera.xmag) && std::isfinite(scene.camera.ymag)))
                fail(path, name + " has xmag " + std::to_string(o.xmag) + ", ymag " +
                               std::to_string(o.ymag) + "; both must be finite and non-zero");
            if (!(scene.camera.znear >= 0)) fail(path, name + " has znear < 0");
            if (!(scene.camera.zfar > scene.camera.znear)) fail(path, name + " has zfar <= znear");
        } else {
            const auto& p = c.perspective;
            scene.camera.yfov = static_cast<float>(p.yfov);
            scene.camera.znear = static_cast<float>(p.znear);
            scene.camera.zfar = static_cast<float>(p.zfar);
            if (!(scene.camera.yfov > 0 && scene.camera.yfov < glm::pi<float>()))
                fail(path, "camera " + std::to_string(cam->index) + " has yfov " +
                               std::to_string(p.yfov) + "; it must be between 0 and pi");
            if (!(scene.camera.znear > 0))
                fail(path, "camera " + std::to_string(cam->index) + " has znear <= 0");
            if (scene.camera.zfar != 0 && !(scene.camera.zfar > scene.camera.znear))
                fail(path, "camera " + std::to_string(cam->index) + " has zfar <= znear");
        }
        const auto& node = model.nodes[cam->node];
        scene.camera.rule =
            name + " on node " + std::to_string(cam->node) +
            (node.name.empty() ? "" : " '" + node.name + "'") +
            (scene.camera.orthographic
                 ? " (orthographic, ymag " + std::to_string(scene.camera.ymag) + ")"
                 : " (perspective, yfov " + std::to_string(scene.camera.yfov) + ")") +
            (options.camera.empty() ? ", the lowest-index camera a node uses"
                                    : ", chosen by --camera");
    } else {
        scene.camera.rule =
            "no camera in the scene: the default view of the scene bounds (from +x, +y, +z, 40 "
            "degree field of view)";
    }

    const Loader::Placed* lightAt = nullptr;
    for (const auto& l : loader.lights_)
        if (model.lights[l.index].type == "directional" && (!lightAt || l.index < lightAt->index))
            lightAt = &l;
    {
        std::string unused;
        for (const auto& l : loader.lights_)
            if (&l != lightAt &&
                !(lightAt && l.index == lightAt->index && l.node == lightAt->node)) {
                const auto& ml = model.lights[l.index];
                unused += std::string(unused.empty() ? "" : ", ") + "light " +
                          std::to_string(l.index) + (ml.name.empty() ? "" : " '" + ml.name + "'") +
                          " (" + ml.type + ")";
            }
        if (!unused.empty())
            diag.warn(
                path +
                ": lights not used (toonkit uses one directional light, the lowest-index one): " +
                unused);
    }
    if (lightAt) {
        const int li = lightAt->index;
        const auto& l = model.lights[li];
        DirectionalLight& light = scene.light;
        glm::vec3 z = glm::vec3(glm::dvec3(lightAt->world[2]));
        if (!(glm::length(z) > 0))
            fail(path, "light " + std::to_string(li) + " has a degenerate transform");
        light.towardsLight = glm::normalize(z);
        light.color =
            l.color.size() == 3 ? glm::vec3(l.color[0], l.color[1], l.color[2]) : glm::vec3(1);
        if (!std::isfinite(l.intensity) || l.intensity < 0)
            fail(path, "light " + std::to_string(li) + " has an invalid intensity");
        std::string name =
            "light " + std::to_string(li) + (l.name.empty() ? "" : " '" + l.name + "'");
        if (scene.generator.find("Khronos glTF Blender I/O") != std::string::npos) {
            light.intensity = static_cast<float>(l.intensity / 683.0);
            light.rule = name + ": written by Blender's glTF exporter, so intensity " +
                         std::to_string(l.intensity) +
                         " lux / 683 = " + std::to_string(light.intensity);
        } else {
            light.intensity = static_cast<float>(l.intensity);
            light.rule = name + ": intensity " + std::to_string(light.intensity) +
                         " read as Unity's unitless intensity";
        }
    } else {
        scene.light = unityDefaultLight();
    }
    if (options.lightIntensity) {
        scene.light.intensity = *options.lightIntensity;
        scene.light.rule +=
            "; overridden by --light-intensity " + std::to_string(*options.lightIntensity);
    }
    return scene;
}

}  // namespace

Scene loadGltfScene(const std::string& path, const SceneLoadOptions& options, Diagnostics& diag) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
    if (std::filesystem::is_directory(path, ec)) fail(path, "is a folder, not a glTF file");
    std::string ext = fileExtensionLower(path);
    if (ext != ".gltf" && ext != ".glb") fail(path, "not a glTF file (expected .gltf or .glb)");
    std::string bytes = readTextFile(path);
    std::string baseDir = std::filesystem::path(path).parent_path().string();
    return loadGltfBytes(bytes, &bytes, path, baseDir, ext == ".glb", options, diag);
}

Scene loadGltfSceneFromMemory(const std::string& bytes, const std::string& path,
                              const std::string& baseDir, bool binary,
                              const SceneLoadOptions& options, Diagnostics& diag) {
    return loadGltfBytes(bytes, nullptr, path, baseDir, binary, options, diag);
}

}  // namespace toonkit
