#include "toonkit/scene/deform.h"

namespace toonkit {

size_t applyMorphTargets(const AccessorReader& reader, const tinygltf::Primitive& prim,
                         const std::vector<double>& weights, const std::string& label,
                         std::vector<glm::dvec3>& positions, std::vector<glm::dvec3>* normals) {
    using namespace gltf_ct;
    size_t used = 0;
    for (size_t t = 0; t < prim.targets.size(); ++t) {
        const double w = t < weights.size() ? weights[t] : 0.0;
        if (w == 0) continue;
        ++used;
        const std::string tl = label + " morph target " + std::to_string(t);
        auto add = [&](const char* attr, std::vector<glm::dvec3>& into) {
            auto it = prim.targets[t].find(attr);
            if (it == prim.targets[t].end()) return;
            std::vector<float> d = reader.readFloats(it->second, TINYGLTF_TYPE_VEC3,
                                                     {kFloat, kByte, kShort}, tl + " " + attr);
            if (d.size() != into.size() * 3)
                fail(reader.path(), tl + " " + attr + " has " + std::to_string(d.size() / 3) +
                                        " elements, POSITION " + std::to_string(into.size()));
            for (size_t v = 0; v < into.size(); ++v)
                into[v] += w * glm::dvec3(d[v * 3], d[v * 3 + 1], d[v * 3 + 2]);
        };
        add("POSITION", positions);
        if (normals) add("NORMAL", *normals);
    }
    return used;
}

}  // namespace toonkit
