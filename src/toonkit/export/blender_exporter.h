#pragma once
// Blender 3.4 export: one self-contained Python script, TOONKIT_DATA (JSON) followed by
// blender_scripts/hbtoon_blender.py, that builds the scene or a material library with every
// HBToon material as a node tree on the shared "HBToon" node group, and renders with EEVEE.

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct BlenderExportOptions {
    int width = 640, height = 480;
    std::optional<glm::vec3> background;
    // The albedo textures are written beside the script as <stem>_tex<k>.<ext>.
    std::string textureStem = "scene";
};

void writeBlenderScene(std::ostream& out, const Scene& s, const std::vector<Material>& materials,
                       const BlenderExportOptions& options);

// Writes the scene script to `path` atomically, and its textures beside it.
void writeBlenderSceneFile(const std::string& path, const Scene& s,
                           const std::vector<Material>& materials,
                           const BlenderExportOptions& options);

// A library script: adds every material (with fake users, for appending from the .blend).
// A material whose _MainTex is a file gets its Image Texture nodes, the image named relative
// to `textureBase` (the script's folder: the script loads it from beside itself), on the
// active UV map for TEXCOORD_0 (the object's own, as a library material is applied to
// meshes it never saw), TEXCOORD_n otherwise.
void writeBlenderLibrary(std::ostream& out, const std::vector<Material>& materials,
                         const std::string& textureBase = "");

}  // namespace toonkit
