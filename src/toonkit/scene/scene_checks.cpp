#include "toonkit/scene/scene_checks.h"

#include <cstdio>

namespace toonkit {

void warnOversizedObjectOutlines(const Scene& scene, const std::vector<Material>& materials,
                                 Diagnostics& diag) {
    constexpr float kRatio = 0.1f;
    for (size_t s = 0; s < materials.size() && s < scene.materialSlots.size(); ++s) {
        const Material& m = materials[s];
        if (!m.enableOutline || m.outlineSpace != OutlineSpace::Object || !(m.outlineSize > 0))
            continue;
        std::string objects;
        float smallest = 0;
        size_t count = 0;
        for (const auto& mesh : scene.meshes) {
            if (mesh.materialSlot != static_cast<int>(s)) continue;
            Bounds b;
            for (const auto& p : mesh.objectPositions) b.extend(p);
            const float radius = b.empty() ? 0 : b.radius();
            if (m.outlineSize > kRatio * radius) {
                if (count < 8) objects += (objects.empty() ? "'" : ", '") + mesh.name + "'";
                if (!count || radius < smallest) smallest = radius;
                ++count;
            }
        }
        if (!count) continue;
        if (count > 8) objects += " and " + std::to_string(count - 8) + " more";
        char buf[160];
        std::snprintf(
            buf, sizeof buf,
            "_OutlineSize %g in object space is more than %g%% of the bounding radius (%g) of ",
            m.outlineSize, kRatio * 100, smallest);
        const std::string slot =
            scene.materialSlots[s].name.empty() ? m.name : scene.materialSlots[s].name;
        diag.warn(scene.path + ": material '" + slot + "': " + buf + objects +
                  "; it was probably made for a model of another scale: consider _OutlineSpace "
                  "world or screen");
    }
}

}  // namespace toonkit
