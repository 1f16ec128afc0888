#include "toonkit/scene/meshopt.h"

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>

#include "toonkit/scene/draco.h"
#include "toonkit/util/error.h"

#if defined(TOONKIT_HAVE_MESHOPT)
#include <meshoptimizer.h>
#endif

namespace toonkit {

namespace {

constexpr const char* kExt = "EXT_meshopt_compression";

const nlohmann::json* extensionOf(const nlohmann::json& object) {
    if (!object.is_object() || !object.contains("extensions") ||
        !object["extensions"].is_object() || !object["extensions"].contains(kExt))
        return nullptr;
    return &object["extensions"][kExt];
}

bool isFallback(const nlohmann::json& buffer) {
    const nlohmann::json* e = extensionOf(buffer);
    return e && e->is_object() && e->contains("fallback") && (*e)["fallback"].is_boolean() &&
           (*e)["fallback"].get<bool>();
}

#if defined(TOONKIT_HAVE_MESHOPT)
// A non-negative integer property of the extension; `fallback` when absent, else an error.
size_t unsignedProperty(const nlohmann::json& e, const char* name, const std::string& label,
                        const std::string& path, const size_t* fallback = nullptr) {
    if (!e.contains(name)) {
        if (fallback) return *fallback;
        fail(path, label + " has no " + name + " (a required property)");
    }
    const auto& v = e[name];
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<int64_t>() >= 0))
        fail(path, label + ": " + name + " is " + v.dump().substr(0, 24) +
                       ", not a non-negative integer");
    return v.get<size_t>();
}

MeshoptView readView(const nlohmann::json& e, int view, const std::string& path) {
    const std::string label = "bufferView " + std::to_string(view) + " (" + kExt + ")";
    if (!e.is_object()) fail(path, label + ": the extension is not an object");
    MeshoptView mv;
    mv.view = view;
    const size_t buffer = unsignedProperty(e, "buffer", label, path);
    if (buffer > static_cast<size_t>(std::numeric_limits<int>::max()))
        fail(path, label + ": buffer " + std::to_string(buffer) + " does not exist");
    mv.buffer = static_cast<int>(buffer);
    const size_t zero = 0;
    mv.byteOffset = unsignedProperty(e, "byteOffset", label, path, &zero);
    mv.byteLength = unsignedProperty(e, "byteLength", label, path);
    mv.byteStride = unsignedProperty(e, "byteStride", label, path);
    mv.count = unsignedProperty(e, "count", label, path);
    if (!e.contains("mode") || !e["mode"].is_string())
        fail(path, label + " has no mode (ATTRIBUTES, TRIANGLES or INDICES)");
    mv.mode = e["mode"].get<std::string>();
    mv.filter = "NONE";
    if (e.contains("filter")) {
        if (!e["filter"].is_string())
            fail(path,
                 label + ": filter is " + e["filter"].dump().substr(0, 24) + ", not a string");
        mv.filter = e["filter"].get<std::string>();
    }
    // meshoptimizer asserts on these rather than failing, so they are checked here.
    const std::string stride = std::to_string(mv.byteStride);
    if (mv.mode == "ATTRIBUTES") {
        if (mv.byteStride == 0 || mv.byteStride > 256 || mv.byteStride % 4)
            fail(path, label + ": byteStride " + stride +
                           " for ATTRIBUTES (it must be a multiple of 4 from 4 to 256)");
    } else if (mv.mode == "TRIANGLES" || mv.mode == "INDICES") {
        if (mv.byteStride != 2 && mv.byteStride != 4)
            fail(path,
                 label + ": byteStride " + stride + " for " + mv.mode + " (it must be 2 or 4)");
        if (mv.mode == "TRIANGLES" && mv.count % 3)
            fail(path, label + ": count " + std::to_string(mv.count) +
                           " for TRIANGLES is not a multiple of 3");
    } else {
        fail(path, label + ": mode \"" + mv.mode.substr(0, 24) +
                       "\" is not ATTRIBUTES, TRIANGLES or INDICES");
    }
    if (mv.filter != "NONE") {
        if (mv.mode != "ATTRIBUTES")
            fail(path, label + ": filter " + mv.filter.substr(0, 24) + " on " + mv.mode +
                           " data (filters apply to ATTRIBUTES only)");
        if (mv.filter == "OCTAHEDRAL") {
            if (mv.byteStride != 4 && mv.byteStride != 8)
                fail(path,
                     label + ": byteStride " + stride + " for OCTAHEDRAL (it must be 4 or 8)");
        } else if (mv.filter == "QUATERNION") {
            if (mv.byteStride != 8)
                fail(path, label + ": byteStride " + stride + " for QUATERNION (it must be 8)");
        } else if (mv.filter != "EXPONENTIAL") {
            fail(path, label + ": filter \"" + mv.filter.substr(0, 24) +
                           "\" is not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL");
        }
    }
    if (mv.count > std::numeric_limits<size_t>::max() / mv.byteStride)
        fail(path, label + ": count " + std::to_string(mv.count) + " is too large");
    // meshoptimizer's codecs spend at least 2 bits per 16 bytes of vertex data (all zeros) and
    // more on indices, so a count that decodes to 256 times the compressed bytes is corrupt:
    // refuse it before allocating the output.
    if (mv.count * mv.byteStride > 256 * static_cast<size_t>(mv.byteLength) + 65536)
        fail(path, label + ": count " + std::to_string(mv.count) + " × byteStride " + stride +
                       " is more than its " + std::to_string(mv.byteLength) +
                       " compressed bytes can hold");
    return mv;
}
#endif

}  // namespace

bool prepareMeshopt(nlohmann::json& j, GltfPrepass& out, const std::string& path) {
    bool changed = false;
    if (!j.contains("buffers") || !j["buffers"].is_array()) return false;
    auto& buffers = j["buffers"];
#if !defined(TOONKIT_HAVE_MESHOPT)
    (void)out;
    // When the extension is required, checkRequiredExtensions has refused the file already.
    for (size_t b = 0; b < buffers.size(); ++b)
        if (isFallback(buffers[b]) && !buffers[b].contains("uri"))
            fail(path, "buffer " + std::to_string(b) +
                           " is an EXT_meshopt_compression fallback with no data, and this "
                           "build of toonkit does not decode EXT_meshopt_compression (built "
                           "without libmeshoptimizer)");
#else
    if (j.contains("bufferViews") && j["bufferViews"].is_array())
        for (size_t v = 0; v < j["bufferViews"].size(); ++v)
            if (const nlohmann::json* e = extensionOf(j["bufferViews"][v]))
                out.meshopt.push_back(readView(*e, static_cast<int>(v), path));
    // Only compressed views refer to a fallback buffer, and each is decoded into a buffer of
    // its own: what the fallback holds, if anything, is never read.
    for (auto& buffer : buffers)
        if (isFallback(buffer)) {
            buffer["uri"] = "data:application/octet-stream;base64,AA==";
            buffer["byteLength"] = 1;
            changed = true;
        }
#endif
    return changed;
}

void decodeMeshoptBufferViews(tinygltf::Model& model, const GltfPrepass& prepass,
                              const std::string& path) {
#if !defined(TOONKIT_HAVE_MESHOPT)
    (void)model;
    (void)prepass;
    (void)path;
#else
    for (const auto& mv : prepass.meshopt) {
        if (mv.view < 0 || mv.view >= static_cast<int>(model.bufferViews.size())) continue;
        const std::string label = "bufferView " + std::to_string(mv.view) + " (" + kExt + ")";
        if (mv.buffer >= static_cast<int>(model.buffers.size()))
            fail(path, label + " refers to buffer " + std::to_string(mv.buffer) +
                           ", which does not exist");
        const auto& source = model.buffers[mv.buffer].data;
        if (mv.byteOffset > source.size() || mv.byteLength > source.size() - mv.byteOffset)
            fail(path, label + ": its compressed bytes " + std::to_string(mv.byteOffset) + "-" +
                           std::to_string(mv.byteOffset + mv.byteLength) +
                           " reach past the end of buffer " + std::to_string(mv.buffer) + " (" +
                           std::to_string(source.size()) + " bytes)");
        const unsigned char* in = source.data() + mv.byteOffset;
        std::vector<unsigned char> data(mv.count * mv.byteStride);
        int rc;
        if (mv.mode == "ATTRIBUTES")
            rc =
                meshopt_decodeVertexBuffer(data.data(), mv.count, mv.byteStride, in, mv.byteLength);
        else if (mv.mode == "TRIANGLES")
            rc = meshopt_decodeIndexBuffer(data.data(), mv.count, mv.byteStride, in, mv.byteLength);
        else
            rc = meshopt_decodeIndexSequence(data.data(), mv.count, mv.byteStride, in,
                                             mv.byteLength);
        if (rc != 0)
            fail(path, label + ": meshoptimizer cannot decode its " + mv.mode + " data (" +
                           std::to_string(mv.byteLength) + " bytes for " +
                           std::to_string(mv.count) + " elements of " +
                           std::to_string(mv.byteStride) + " bytes; error " + std::to_string(rc) +
                           ": truncated, corrupt or of an unknown codec version)");
        if (mv.filter == "OCTAHEDRAL")
            meshopt_decodeFilterOct(data.data(), mv.count, mv.byteStride);
        else if (mv.filter == "QUATERNION")
            meshopt_decodeFilterQuat(data.data(), mv.count, mv.byteStride);
        else if (mv.filter == "EXPONENTIAL")
            meshopt_decodeFilterExp(data.data(), mv.count, mv.byteStride);
        tinygltf::Buffer b;
        b.data = std::move(data);
        model.buffers.push_back(std::move(b));
        auto& view = model.bufferViews[mv.view];
        view.buffer = static_cast<int>(model.buffers.size() - 1);
        view.byteOffset = 0;
        view.byteLength = model.buffers.back().data.size();
        view.byteStride = mv.mode == "ATTRIBUTES" ? mv.byteStride : 0;
    }
#endif
}

}  // namespace toonkit
