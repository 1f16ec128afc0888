#pragma once
// POV-Ray 3.7 export: a scene whose camera, light and meshes are toonkit's, textured with
// pov_templates/hbtoon.inc's HBToon_Texture and outlined with hulls toonkit builds.

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct PovExportOptions {
    int width = 640, height = 480;
    std::optional<glm::vec3> background;
    std::string macrosInclude = "hbtoon.inc";
    // When set, the meshes are declared in this include (written to `meshes`) and the
    // scene includes it; otherwise they are written into the scene.
    std::string meshInclude;
    // The albedo textures are written beside the scene as <stem>_tex<k>.<ext>.
    std::string textureStem = "scene";
};

// Meshes of more vertices than this go into an include file beside the scene.
constexpr size_t kPovInlineVertexLimit = 20000;
// Hard-edged meshes with at most this many distinct face normals get exact highlights.
constexpr size_t kPovMaxFlatParts = 48;
// Above this largest 1 - n_a.n_b of a triangle's vertex normals (|N| of HBToon's interpolated
// normal down to about 1 - 3e-5 at a centroid), a smooth mesh carries uv coordinates for |N|
// (hbtoon.inc's HBToon__NormalLength): about 100 bytes of scene per triangle.
constexpr float kPovNormalSpreadForUV = 1e-4f;

void writePovScene(std::ostream& scene, std::ostream* meshes, const Scene& s,
                   const std::vector<Material>& materials, const PovExportOptions& options);

// Writes SCENE.pov, hbtoon.inc beside it and, for large meshes, SCENE_meshes.inc, each
// atomically. Returns the paths written, the scene first.
std::vector<std::string> writePovFiles(const std::string& scenePath, const Scene& s,
                                       const std::vector<Material>& materials,
                                       PovExportOptions options);

// HBToon_Texture's material arguments (colour … _EnableCastShadows) for one material, and a
// colour as POV-Ray's <r, g, b>: shared by the scene and the material library.
std::string povMaterialArguments(const Material& m);
std::string povColor(const glm::vec4& c);

// One material of a POV-Ray material library: HBToon_Mat_<id> (and HBToon_Outline_<id>),
// with the name of the file it came from for a comment.
struct PovLibraryEntry {
    Material material;
    std::string id;  // a plain identifier
    std::string source;
};
// hbtoon_materials.inc, which includes hbtoon.inc: every entry as a texture. A textured one
// reads textures/<its file name> (where convert copies them) through HBToon_SetAlbedo.
void writePovLibrary(std::ostream& out, const std::vector<PovLibraryEntry>& entries);

// The half vector used for an object's N.H: H at the visible vertex where N.H is largest.
glm::vec3 povHighlightHalfVector(const MeshInstance& mesh, const glm::vec3& cameraPosition,
                                 const glm::vec3& towardsLight);

}  // namespace toonkit
