#pragma once
// The albedo textures (_MainTex) an export uses, as files beside it: each distinct image once,
// under a plain name toonkit chose ("<stem>_tex<k>.<ext>", ASCII letters, digits, '_' and one
// '.'), so no input path ever reaches a POV-Ray string or a Blender script as text it wrote.

#include <string>
#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct ExportedTexture {
    std::string file;        // the plain name beside the export
    std::string sourcePath;  // an image file to copy, or "" for an embedded glTF image
    int sceneImage = -1;     // Scene::images index of embedded bytes
    bool convert = false;    // a format the renderers may not read: written as 8-bit PNG
    std::string povType;     // POV-Ray's image_map keyword for `file` ("png", "jpeg", ...)
    std::string referencedBy;
};

struct TexturePlan {
    std::vector<ExportedTexture> files;
    std::vector<int> byMaterial;  // index into files for each material's mainTex, -1 if none
    const ExportedTexture* forMaterial(size_t slot) const {
        return slot < byMaterial.size() && byMaterial[slot] >= 0 ? &files[byMaterial[slot]]
                                                                 : nullptr;
    }
};

// Names only, no file is touched: the same plan for a stream and for the files written.
TexturePlan planTextures(const Scene& s, const std::vector<Material>& materials,
                         const std::string& stem);

// Copies (or writes, or converts) every planned file into `dir`, each atomically. A missing
// or unreadable source is an Error naming the file and who referenced it.
void writeTextureFiles(const TexturePlan& plan, const Scene& s, const std::string& dir);

// POV-Ray 3.7's image_map keyword for a file, by its extension ("png", "jpeg", …), or "" for
// a format it does not read.
std::string povImageType(const std::string& path);

}  // namespace toonkit
