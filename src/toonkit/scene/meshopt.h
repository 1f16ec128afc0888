#pragma once
// EXT_meshopt_compression, through Debian's libmeshoptimizer. A compressed bufferView keeps
// its data in the extension's buffer; its own buffer is usually a "fallback" buffer with no
// data (no uri), which tinygltf cannot load. So, as for Draco, the file's JSON is read first
// (prepareMeshopt, called by prepareGltf): each compressed bufferView is recorded and each
// fallback buffer replaced by a one-byte stand-in; once tinygltf has loaded the buffers,
// decodeMeshoptBufferViews decodes every recorded view into a new buffer and points the view
// at it. Without libmeshoptimizer the extension is refused by name when it is required, and
// a fallback buffer with no data is refused naming it.

#ifndef TINY_GLTF_H_
#include <tiny_gltf.h>
#endif

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace toonkit {

struct GltfPrepass;

struct MeshoptView {
    int view;    // the bufferView decoded
    int buffer;  // the extension's buffer, holding the compressed bytes
    size_t byteOffset, byteLength, byteStride, count;
    std::string mode, filter;
};

// Records the compressed bufferViews of the glTF JSON `j` in `out.meshopt` and gives every
// fallback buffer a one-byte data URI; true when `j` was changed.
bool prepareMeshopt(nlohmann::json& j, GltfPrepass& out, const std::string& path);

// Decodes every bufferView in `prepass.meshopt` into a new buffer that the view then points at.
void decodeMeshoptBufferViews(tinygltf::Model& model, const GltfPrepass& prepass,
                              const std::string& path);

}  // namespace toonkit
