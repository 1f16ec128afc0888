#include "toonkit/scene/draco.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "toonkit/scene/accessor.h"
#include "toonkit/util/error.h"

#if defined(TOONKIT_HAVE_DRACO)
#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>
#endif

namespace toonkit {

namespace {

uint32_t readU32(const std::string& b, size_t at) {
    uint32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
}

void appendU32(std::string& b, uint32_t v) {
    char c[4];
    std::memcpy(c, &v, 4);
    b.append(c, 4);
}

#if defined(TOONKIT_HAVE_DRACO)
template <class T>
void convertAll(const draco::PointAttribute& att, size_t points, int components,
                std::vector<unsigned char>& out, const std::string& path, const std::string& what) {
    out.resize(points * components * sizeof(T));
    std::vector<T> value(components);
    for (size_t p = 0; p < points; ++p) {
        if (!att.ConvertValue<T>(att.mapped_index(draco::PointIndex(static_cast<uint32_t>(p))),
                                 static_cast<int8_t>(components), value.data()))
            fail(path,
                 what +
                     ": the Draco attribute cannot be converted to the accessor's component type");
        std::memcpy(out.data() + p * components * sizeof(T), value.data(), components * sizeof(T));
    }
}
#endif

}  // namespace

GltfPrepass prepareGltf(const std::string& bytes, bool binary, const std::string& path) {
    GltfPrepass out;
    std::string text;
    size_t jsonStart = 0, jsonLength = 0;
    if (binary) {
        if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) return out;
        jsonLength = readU32(bytes, 12);
        if (readU32(bytes, 4) != 2)
            fail(path, "a GLB container of version " + std::to_string(readU32(bytes, 4)) +
                           " (glTF 1.0's binary format); toonkit reads glTF 2.0 (convert the file "
                           "to 2.0 first)");
        if (readU32(bytes, 16) != 0x4E4F534A || jsonLength > bytes.size() - 20) return out;
        jsonStart = 20;
    } else {
        jsonLength = bytes.size();
    }
    nlohmann::json j = nlohmann::json::parse(
        bytes.begin() + jsonStart, bytes.begin() + jsonStart + jsonLength, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return out;
    // glTF 1.0 (asset.version "1.0", or the number 1) loads in tinygltf as an empty scene.
    if (j.contains("asset") && j["asset"].is_object() && j["asset"].contains("version")) {
        const auto& v = j["asset"]["version"];
        const std::string version = v.is_string() ? v.get<std::string>() : v.dump();
        if (version.substr(0, version.find('.')) != "2")
            fail(path, "asset.version is " + v.dump().substr(0, 24) +
                           ": toonkit reads glTF 2.0 (convert the file to 2.0 first)");
    }
    std::vector<std::string> required;
    if (j.contains("extensionsRequired") && j["extensionsRequired"].is_array())
        for (const auto& e : j["extensionsRequired"])
            if (e.is_string()) required.push_back(e.get<std::string>());
    checkRequiredExtensions(required, path);
    // Before the check below: a meshopt fallback buffer has no uri and needs none.
    bool changed = prepareMeshopt(j, out, path);
    // tinygltf refuses these too, but as "'uri' is missing …;File not found :", naming no
    // buffer; a skin without joints it refuses with no message at all.
    if (!binary && j.contains("buffers") && j["buffers"].is_array())
        for (size_t b = 0; b < j["buffers"].size(); ++b)
            if (j["buffers"][b].is_object() && !j["buffers"][b].contains("uri"))
                fail(path, "buffer " + std::to_string(b) +
                               " has no uri, and a .gltf file has no BIN chunk to hold its data");
    if (j.contains("skins") && j["skins"].is_array())
        for (size_t s = 0; s < j["skins"].size(); ++s)
            if (j["skins"][s].is_object() && !j["skins"][s].contains("joints"))
                fail(path, "skin " + std::to_string(s) + " has no joints (a required property)");

    const size_t meshes = j.contains("meshes") && j["meshes"].is_array() ? j["meshes"].size() : 0;
    for (size_t m = 0; m < meshes; ++m) {
        auto& mesh = j["meshes"][m];
        if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array())
            continue;
        for (size_t p = 0; p < mesh["primitives"].size(); ++p) {
            auto& prim = mesh["primitives"][p];
            if (!prim.is_object()) continue;
            // Indices in an accessor without a bufferView (zeros, or sparse values), which
            // the spec allows and tinygltf refuses ("accessor[N] invalid bufferView").
            if (prim.contains("indices") && prim["indices"].is_number_integer() &&
                (!prim.contains("extensions") || !prim["extensions"].is_object() ||
                 !prim["extensions"].contains("KHR_draco_mesh_compression"))) {
                const auto index = prim["indices"].get<int64_t>();
                if (j.contains("accessors") && j["accessors"].is_array() && index >= 0 &&
                    index < static_cast<int64_t>(j["accessors"].size()) &&
                    j["accessors"][index].is_object() &&
                    !j["accessors"][index].contains("bufferView")) {
                    out.bufferlessIndices.push_back(
                        {static_cast<int>(m), static_cast<int>(p), static_cast<int>(index)});
                    prim.erase("indices");
                    changed = true;
                }
            }
            if (!prim.contains("extensions") || !prim["extensions"].is_object() ||
                !prim["extensions"].contains("KHR_draco_mesh_compression"))
                continue;
            const std::string label =
                "mesh " + std::to_string(m) + " primitive " + std::to_string(p);
#if !defined(TOONKIT_HAVE_DRACO)
            // With fallback data (the extension not required) the plain accessors are read.
            if (std::find(required.begin(), required.end(), "KHR_draco_mesh_compression") !=
                required.end())
                fail(path, label +
                               " is compressed with KHR_draco_mesh_compression, which this build "
                               "of toonkit "
                               "does not decode (built without libdraco)");
            continue;
#else
            int indices = -1;
            if (prim.contains("indices") && prim["indices"].is_number_integer()) {
                indices = prim["indices"].get<int>();
                prim.erase("indices");
                changed = true;
            }
            out.draco.push_back({static_cast<int>(m), static_cast<int>(p), indices});
#endif
        }
    }
    if (!changed) return out;
    std::string json = j.dump();
    if (!binary) {
        out.rewritten = json;
        return out;
    }
    while (json.size() % 4) json += ' ';
    const std::string rest = bytes.substr(
        jsonStart + ((jsonLength + 3) / 4 * 4 <= bytes.size() - jsonStart ? (jsonLength + 3) / 4 * 4
                                                                          : jsonLength));
    std::string glb = "glTF";
    appendU32(glb, 2);
    appendU32(glb, static_cast<uint32_t>(12 + 8 + json.size() + rest.size()));
    appendU32(glb, static_cast<uint32_t>(json.size()));
    appendU32(glb, 0x4E4F534A);
    glb += json;
    glb += rest;
    out.rewritten = std::move(glb);
    return out;
}

void restoreBufferlessIndices(tinygltf::Model& model, const GltfPrepass& prepass) {
    for (const auto& b : prepass.bufferlessIndices)
        if (b.mesh < static_cast<int>(model.meshes.size()) &&
            b.primitive < static_cast<int>(model.meshes[b.mesh].primitives.size()))
            model.meshes[b.mesh].primitives[b.primitive].indices = b.indices;
}

void decodeDracoPrimitives(tinygltf::Model& model, const GltfPrepass& prepass,
                           const std::string& path) {
#if !defined(TOONKIT_HAVE_DRACO)
    (void)model;
    (void)prepass;
    (void)path;
#else
    for (const auto& dp : prepass.draco) {
        if (dp.mesh >= static_cast<int>(model.meshes.size()) ||
            dp.primitive >= static_cast<int>(model.meshes[dp.mesh].primitives.size()))
            continue;
        auto& prim = model.meshes[dp.mesh].primitives[dp.primitive];
        const std::string label = "mesh " + std::to_string(dp.mesh) + " primitive " +
                                  std::to_string(dp.primitive) + " (KHR_draco_mesh_compression)";
        const auto& ext = prim.extensions.at("KHR_draco_mesh_compression");
        if (!ext.Has("bufferView") || !ext.Get("bufferView").IsInt() || !ext.Has("attributes") ||
            !ext.Get("attributes").IsObject())
            fail(path, label + " has no bufferView or attributes");
        const int viewIndex = ext.Get("bufferView").GetNumberAsInt();
        if (viewIndex < 0 || viewIndex >= static_cast<int>(model.bufferViews.size()))
            fail(path, label + " refers to bufferView " + std::to_string(viewIndex) +
                           ", which does not exist");
        const auto& view = model.bufferViews[viewIndex];
        if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()) ||
            view.byteOffset > model.buffers[view.buffer].data.size() ||
            view.byteLength > model.buffers[view.buffer].data.size() - view.byteOffset)
            fail(path, label + ": bufferView " + std::to_string(viewIndex) +
                           " reaches past the end of its buffer");
        draco::DecoderBuffer in;
        in.Init(
            reinterpret_cast<const char*>(model.buffers[view.buffer].data.data() + view.byteOffset),
            view.byteLength);
        draco::Decoder decoder;
        auto decoded = decoder.DecodeMeshFromBuffer(&in);
        if (!decoded.ok())
            fail(path, label + ": Draco cannot decode it: " + decoded.status().error_msg_string());
        std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
        const size_t points = mesh->num_points();

        auto addBuffer = [&](std::vector<unsigned char>&& data) {
            tinygltf::Buffer b;
            b.data = std::move(data);
            model.buffers.push_back(std::move(b));
            tinygltf::BufferView v;
            v.buffer = static_cast<int>(model.buffers.size() - 1);
            v.byteOffset = 0;
            v.byteLength = model.buffers.back().data.size();
            v.byteStride = 0;
            model.bufferViews.push_back(v);
            return static_cast<int>(model.bufferViews.size() - 1);
        };
        if (dp.indices >= 0) {
            if (dp.indices >= static_cast<int>(model.accessors.size()))
                fail(path, label + " refers to accessor " + std::to_string(dp.indices) +
                               ", which does not exist");
            std::vector<unsigned char> data(mesh->num_faces() * 3 * 4);
            for (uint32_t f = 0; f < mesh->num_faces(); ++f)
                for (int k = 0; k < 3; ++k) {
                    const uint32_t v = mesh->face(draco::FaceIndex(f))[k].value();
                    std::memcpy(data.data() + (f * 3 + k) * 4, &v, 4);
                }
            auto& acc = model.accessors[dp.indices];
            acc.bufferView = addBuffer(std::move(data));
            acc.byteOffset = 0;
            acc.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
            acc.count = mesh->num_faces() * 3;
            acc.sparse.isSparse = false;
            prim.indices = dp.indices;
        }
        for (const auto& [name, id] : ext.Get("attributes").Get<tinygltf::Value::Object>()) {
            auto it = prim.attributes.find(name);
            if (it == prim.attributes.end() || !id.IsInt()) continue;
            const std::string what = label + " " + name;
            if (it->second < 0 || it->second >= static_cast<int>(model.accessors.size()))
                fail(path, what + " refers to accessor " + std::to_string(it->second) +
                               ", which does not exist");
            const draco::PointAttribute* att =
                mesh->GetAttributeByUniqueId(static_cast<uint32_t>(id.GetNumberAsInt()));
            if (!att)
                fail(path, what + ": the Draco data has no attribute " +
                               std::to_string(id.GetNumberAsInt()));
            auto& acc = model.accessors[it->second];
            const int components = tinygltf::GetNumComponentsInType(acc.type);
            if (components <= 0 || components > 16) fail(path, what + " has an invalid type");
            std::vector<unsigned char> data;
            switch (acc.componentType) {
                case TINYGLTF_COMPONENT_TYPE_BYTE:
                    convertAll<int8_t>(*att, points, components, data, path, what);
                    break;
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
                    convertAll<uint8_t>(*att, points, components, data, path, what);
                    break;
                case TINYGLTF_COMPONENT_TYPE_SHORT:
                    convertAll<int16_t>(*att, points, components, data, path, what);
                    break;
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
                    convertAll<uint16_t>(*att, points, components, data, path, what);
                    break;
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
                    convertAll<uint32_t>(*att, points, components, data, path, what);
                    break;
                case TINYGLTF_COMPONENT_TYPE_FLOAT:
                    convertAll<float>(*att, points, components, data, path, what);
                    break;
                default:
                    fail(path, what + " has an invalid component type " +
                                   std::to_string(acc.componentType));
            }
            acc.bufferView = addBuffer(std::move(data));
            acc.byteOffset = 0;
            acc.count = points;
            acc.sparse.isSparse = false;
        }
    }
#endif
}

}  // namespace toonkit
