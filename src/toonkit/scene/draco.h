#pragma once
// KHR_draco_mesh_compression, through Debian's libdraco. tinygltf refuses a Draco primitive
// before toonkit sees it (its indices accessor has no bufferView), so the file's JSON is read
// first: unknown required extensions are refused there, and each Draco primitive's
// "indices" is set aside, to be filled from the decoded mesh once tinygltf has loaded the
// buffers. Without libdraco, a Draco primitive is refused naming the extension.

#ifndef TINY_GLTF_H_
#include <tiny_gltf.h>
#endif

#include <string>
#include <vector>

#include "toonkit/scene/meshopt.h"

namespace toonkit {

struct GltfPrepass {
    // What tinygltf is to load when it is not the input itself: the input with the Draco
    // indices set aside, or the meshopt fallback buffers replaced. Empty otherwise (a
    // 1M-triangle .glb is not copied for nothing).
    std::string rewritten;
    const std::string& bytes(const std::string& input) const {
        return rewritten.empty() ? input : rewritten;
    }
    // A primitive whose indices accessor the prepass set aside (tinygltf would refuse it).
    struct SetAsidePrimitive {
        int mesh, primitive, indices;  // indices: the accessor set aside, -1 for none
    };
    std::vector<SetAsidePrimitive> draco;
    // Primitives whose indices accessor has no bufferView, set aside the same way and put
    // back by restoreBufferlessIndices() (the accessor reader reads zeros and sparse values).
    std::vector<SetAsidePrimitive> bufferlessIndices;
    // EXT_meshopt_compression bufferViews, decoded by decodeMeshoptBufferViews().
    std::vector<MeshoptView> meshopt;
};

// Reads the JSON of a .gltf or .glb; refuses an `extensionsRequired` entry toonkit does not
// implement. Unparseable input is passed on unchanged, for tinygltf's own message.
GltfPrepass prepareGltf(const std::string& bytes, bool binary, const std::string& path);

// Gives the primitives in `prepass.bufferlessIndices` their indices accessor back.
void restoreBufferlessIndices(tinygltf::Model& model, const GltfPrepass& prepass);

// Decodes every Draco primitive into new buffers that its accessors then point at.
void decodeDracoPrimitives(tinygltf::Model& model, const GltfPrepass& prepass,
                           const std::string& path);

}  // namespace toonkit
