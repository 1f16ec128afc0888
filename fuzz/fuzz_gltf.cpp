// libFuzzer target: toonkit's glTF loading (tinygltf and our checks on top). The first byte
// chooses .gltf (JSON) or .glb; external buffers are looked up in a folder that has none.
#include <cstdint>
#include <string>

#include "toonkit/scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 1) return 0;
    toonkit::Diagnostics diag;
    try {
        bool binary = data[0] & 1;
        toonkit::Scene s = toonkit::loadGltfSceneFromMemory(
            std::string(reinterpret_cast<const char*>(data + 1), size - 1),
            binary ? "fuzz.glb" : "fuzz.gltf", "/nonexistent", binary, {}, diag);
        auto mats = toonkit::bindMaterials(s, {}, diag);
        (void)mats;
    } catch (const toonkit::Error&) {
    }
    return 0;
}
