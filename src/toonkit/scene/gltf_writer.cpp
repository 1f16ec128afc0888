#include "toonkit/scene/gltf_writer.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

using nlohmann::json;

namespace {

std::string base64(const std::vector<unsigned char>& data) {
    static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((data.size() + 2) / 3 * 4);
    for (size_t i = 0; i < data.size(); i += 3) {
        uint32_t n = uint32_t(data[i]) << 16;
        if (i + 1 < data.size()) n |= uint32_t(data[i + 1]) << 8;
        if (i + 2 < data.size()) n |= data[i + 2];
        out += tbl[(n >> 18) & 63];
        out += tbl[(n >> 12) & 63];
        out += i + 1 < data.size() ? tbl[(n >> 6) & 63] : '=';
        out += i + 2 < data.size() ? tbl[n & 63] : '=';
    }
    return out;
}

int gltfWrap(TextureWrap w) {
    switch (w) {
        case TextureWrap::ClampToEdge:
            return 33071;
        case TextureWrap::MirroredRepeat:
            return 33648;
        case TextureWrap::Repeat:
            break;
    }
    return 10497;
}

void pad4(std::vector<unsigned char>& b) {
    while (b.size() % 4) b.push_back(0);
}

glm::quat lookRotation(glm::vec3 forward, glm::vec3 up) {
    // A rotation whose -Z is `forward` (glTF cameras look along -Z).
    glm::mat4 view = glm::lookAt(glm::vec3(0), forward, up);
    return glm::quat_cast(glm::inverse(glm::mat3(view)));
}

}  // namespace

void writeGltf(const std::string& path, const GltfDoc& doc, GltfContainer container) {
    json j;
    j["asset"] = {{"version", "2.0"}, {"generator", doc.generator}};
    std::vector<unsigned char> bin;
    json accessors = json::array(), views = json::array(), meshes = json::array(),
         materials = json::array();
    auto addView = [&](const void* data, size_t bytes, int target) {
        pad4(bin);
        size_t offset = bin.size();
        bin.resize(offset + bytes);
        std::memcpy(bin.data() + offset, data, bytes);
        views.push_back(
            {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}, {"target", target}});
        return static_cast<int>(views.size() - 1);
    };
    auto addVec3 = [&](const std::vector<glm::vec3>& v, bool withBounds) {
        int view = addView(v.data(), v.size() * sizeof(glm::vec3), 34962);
        json a = {
            {"bufferView", view}, {"componentType", 5126}, {"count", v.size()}, {"type", "VEC3"}};
        if (withBounds) {
            glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
            for (const auto& p : v) {
                lo = glm::min(lo, p);
                hi = glm::max(hi, p);
            }
            a["min"] = {lo.x, lo.y, lo.z};
            a["max"] = {hi.x, hi.y, hi.z};
        }
        accessors.push_back(a);
        return static_cast<int>(accessors.size() - 1);
    };

    auto addVec2 = [&](const std::vector<glm::vec2>& v) {
        int view = addView(v.data(), v.size() * sizeof(glm::vec2), 34962);
        accessors.push_back(
            {{"bufferView", view}, {"componentType", 5126}, {"count", v.size()}, {"type", "VEC2"}});
        return static_cast<int>(accessors.size() - 1);
    };

    json images = json::array(), textures = json::array(), samplers = json::array();
    json extensionsUsed = json::array();
    auto useExtension = [&](const std::string& e) {
        if (std::find(extensionsUsed.begin(), extensionsUsed.end(), e) == extensionsUsed.end())
            extensionsUsed.push_back(e);
    };
    auto addTexture = [&](const GltfTexture& t) {
        json image;
        if (t.storage == GltfTexture::Storage::External) {
            image["uri"] = t.uri;
        } else if (t.storage == GltfTexture::Storage::DataUri) {
            image["uri"] = "data:" + t.mimeType + ";base64," +
                           base64(std::vector<unsigned char>(t.bytes.begin(), t.bytes.end()));
        } else {
            int view = addView(t.bytes.data(), t.bytes.size(), 0);
            views[view].erase("target");
            image = {{"bufferView", view}, {"mimeType", t.mimeType}};
        }
        images.push_back(image);
        json texture = {{"source", images.size() - 1}};
        if (t.withSampler) {
            samplers.push_back({{"wrapS", gltfWrap(t.wrapS)},
                                {"wrapT", gltfWrap(t.wrapT)},
                                {"magFilter", 9729},
                                {"minFilter", 9729}});
            texture["sampler"] = samplers.size() - 1;
        }
        textures.push_back(texture);
        json info = {{"index", textures.size() - 1}};
        if (t.texCoord != 0) info["texCoord"] = t.texCoord;
        if (t.transform) {
            const auto& x = *t.transform;
            json k = {{"offset", {x.offset.x, x.offset.y}},
                      {"rotation", x.rotation},
                      {"scale", {x.scale.x, x.scale.y}}};
            if (x.texCoord) k["texCoord"] = *x.texCoord;
            info["extensions"] = {{"KHR_texture_transform", k}};
            useExtension("KHR_texture_transform");
        }
        return info;
    };

    std::vector<std::string> materialNames;
    auto materialIndex = [&](const GltfNode& n) {
        for (size_t i = 0; i < materialNames.size(); ++i)
            if (materialNames[i] == n.material) return static_cast<int>(i);
        materialNames.push_back(n.material);
        materials.push_back(
            {{"name", n.material},
             {"pbrMetallicRoughness",
              {{"baseColorFactor", {n.baseColor.r, n.baseColor.g, n.baseColor.b, n.baseColor.a}},
               {"metallicFactor", 0.0},
               {"roughnessFactor", 1.0}}}});
        if (n.baseColorTexture)
            materials.back()["pbrMetallicRoughness"]["baseColorTexture"] =
                addTexture(*n.baseColorTexture);
        if (!n.alphaMode.empty()) materials.back()["alphaMode"] = n.alphaMode;
        return static_cast<int>(materialNames.size() - 1);
    };

    // One glTF mesh per (mesh, material) pair used by a node.
    json nodes = json::array(), sceneNodes = json::array();
    std::vector<std::pair<int, int>> meshKeys;
    std::vector<int> posAcc(doc.meshes.size(), -1), nrmAcc(doc.meshes.size(), -1),
        idxAcc(doc.meshes.size(), -1);
    std::vector<std::vector<int>> uvAcc(doc.meshes.size());
    for (const auto& n : doc.nodes) {
        if (n.mesh < 0 || n.mesh >= static_cast<int>(doc.meshes.size()))
            throw Error("gltf_writer: bad mesh index");
        int mat = materialIndex(n);
        if (posAcc[n.mesh] < 0) {
            const MeshData& md = doc.meshes[n.mesh];
            if (doc.indexed) {
                posAcc[n.mesh] = addVec3(md.positions, true);
                if (doc.withNormals) nrmAcc[n.mesh] = addVec3(md.normals, false);
                for (const auto& set : md.texcoords) uvAcc[n.mesh].push_back(addVec2(set));
                int view = addView(md.indices.data(), md.indices.size() * 4, 34963);
                accessors.push_back({{"bufferView", view},
                                     {"componentType", 5125},
                                     {"count", md.indices.size()},
                                     {"type", "SCALAR"}});
                idxAcc[n.mesh] = static_cast<int>(accessors.size() - 1);
            } else {
                MeshData flat;
                flat.texcoords.resize(md.texcoords.size());
                for (uint32_t i : md.indices) {
                    flat.positions.push_back(md.positions[i]);
                    flat.normals.push_back(md.normals[i]);
                    for (size_t t = 0; t < md.texcoords.size(); ++t)
                        flat.texcoords[t].push_back(md.texcoords[t][i]);
                }
                posAcc[n.mesh] = addVec3(flat.positions, true);
                if (doc.withNormals) nrmAcc[n.mesh] = addVec3(flat.normals, false);
                for (const auto& set : flat.texcoords) uvAcc[n.mesh].push_back(addVec2(set));
            }
        }
        int meshIndex = -1;
        for (size_t k = 0; k < meshKeys.size(); ++k)
            if (meshKeys[k] == std::make_pair(n.mesh, mat)) meshIndex = static_cast<int>(k);
        if (meshIndex < 0) {
            json attrs = {{"POSITION", posAcc[n.mesh]}};
            if (doc.withNormals) attrs["NORMAL"] = nrmAcc[n.mesh];
            for (size_t t = 0; t < uvAcc[n.mesh].size(); ++t)
                attrs["TEXCOORD_" + std::to_string(t)] = uvAcc[n.mesh][t];
            json prim = {{"attributes", attrs}, {"material", mat}, {"mode", 4}};
            if (doc.indexed) prim["indices"] = idxAcc[n.mesh];
            meshes.push_back({{"name", n.name}, {"primitives", json::array({prim})}});
            meshKeys.push_back({n.mesh, mat});
            meshIndex = static_cast<int>(meshKeys.size() - 1);
        }
        json node = {{"name", n.name}, {"mesh", meshIndex}};
        if (n.translation != glm::vec3(0))
            node["translation"] = {n.translation.x, n.translation.y, n.translation.z};
        if (n.rotation != glm::quat(1, 0, 0, 0))
            node["rotation"] = {n.rotation.x, n.rotation.y, n.rotation.z, n.rotation.w};
        if (n.scale != glm::vec3(1)) node["scale"] = {n.scale.x, n.scale.y, n.scale.z};
        nodes.push_back(node);
        sceneNodes.push_back(nodes.size() - 1);
    }
    if (doc.camera) {
        const auto& c = *doc.camera;
        json persp = {{"yfov", c.yfov}, {"znear", c.znear}};
        if (c.zfar) persp["zfar"] = *c.zfar;
        j["cameras"] = json::array({{{"type", "perspective"}, {"perspective", persp}}});
        glm::quat q = lookRotation(glm::normalize(c.target - c.position), glm::vec3(0, 1, 0));
        nodes.push_back({{"name", "Camera"},
                         {"camera", 0},
                         {"translation", {c.position.x, c.position.y, c.position.z}},
                         {"rotation", {q.x, q.y, q.z, q.w}}});
        sceneNodes.push_back(nodes.size() - 1);
    }
    if (doc.light) {
        const auto& l = *doc.light;
        useExtension("KHR_lights_punctual");
        j["extensions"] = {{"KHR_lights_punctual",
                            {{"lights", json::array({{{"name", "Sun"},
                                                      {"type", "directional"},
                                                      {"color", {l.color.r, l.color.g, l.color.b}},
                                                      {"intensity", l.intensity}}})}}}};
        // The light shines along -Z, so +Z is the direction towards it.
        glm::quat q = lookRotation(
            -glm::normalize(l.towardsLight),
            std::abs(l.towardsLight.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0));
        nodes.push_back({{"name", "Sun"},
                         {"rotation", {q.x, q.y, q.z, q.w}},
                         {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
        sceneNodes.push_back(nodes.size() - 1);
    }
    pad4(bin);
    if (!extensionsUsed.empty()) j["extensionsUsed"] = extensionsUsed;
    if (!images.empty()) {
        j["images"] = images;
        j["textures"] = textures;
        if (!samplers.empty()) j["samplers"] = samplers;
    }
    j["accessors"] = accessors;
    j["bufferViews"] = views;
    j["meshes"] = meshes;
    j["materials"] = materials;
    j["nodes"] = nodes;
    j["scenes"] = json::array({{{"nodes", sceneNodes}}});
    j["scene"] = 0;

    namespace fs = std::filesystem;
    if (container == GltfContainer::Embedded) {
        j["buffers"] =
            json::array({{{"byteLength", bin.size()},
                          {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
        writeTextFileAtomically(path, j.dump(1) + "\n");
    } else if (container == GltfContainer::ExternalBin) {
        std::string binName = fs::path(path).stem().string() + ".bin";
        j["buffers"] = json::array({{{"byteLength", bin.size()}, {"uri", binName}}});
        writeTextFileAtomically((fs::path(path).parent_path() / binName).string(),
                                std::string(bin.begin(), bin.end()));
        writeTextFileAtomically(path, j.dump(1) + "\n");
    } else {
        j["buffers"] = json::array({{{"byteLength", bin.size()}}});
        writeTextFileAtomically(path, glbBytes(j.dump(), bin));
    }
}

std::string glbBytes(std::string jsonText, std::vector<unsigned char> bin) {
    while (jsonText.size() % 4) jsonText += ' ';
    pad4(bin);
    std::string out;
    auto u32 = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    u32(0x46546C67);  // "glTF"
    u32(2);
    u32(static_cast<uint32_t>(12 + 8 + jsonText.size() + 8 + bin.size()));
    u32(static_cast<uint32_t>(jsonText.size()));
    u32(0x4E4F534A);  // "JSON"
    out += jsonText;
    u32(static_cast<uint32_t>(bin.size()));
    u32(0x004E4942);  // "BIN"
    out.append(bin.begin(), bin.end());
    return out;
}

}  // namespace toonkit
