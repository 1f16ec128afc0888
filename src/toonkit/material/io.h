#pragma once
// Reading and writing HBToon materials: Unity .mat (YAML) and toonkit JSON
// (schemas/material.schema.json). Loaders throw toonkit::Error naming the file on input they
// cannot use, and put warnings (clamped values) and notes (stale Unity properties) in `diag`.

#include <iosfwd>
#include <string>
#include <vector>

#include "toonkit/material/material.h"

namespace toonkit {

// A Unity material serialised as YAML. `path` is used in messages only.
Material parseUnityMat(const std::string& text, const std::string& path, Diagnostics& diag);

// toonkit JSON: one material, nested ({"properties": {...}}) or flat (Unity names as keys),
// or a library {"materials": [ ... ]}.
std::vector<Material> parseJsonMaterials(const std::string& text, const std::string& path,
                                         Diagnostics& diag);

enum class JsonLayout { Nested, Flat };
void writeJsonMaterial(std::ostream& out, const Material& m,
                       JsonLayout layout = JsonLayout::Nested);

// By extension: .mat → Unity, .json → toonkit JSON. Anything else is refused.
std::vector<Material> loadMaterialFile(const std::string& path, Diagnostics& diag);

}  // namespace toonkit
