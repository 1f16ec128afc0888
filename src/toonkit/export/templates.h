#pragma once
#include <string>

namespace toonkit {
// The text of a template kept in the repository, by its path there
// ("pov_templates/hbtoon.inc", "blender_scripts/hbtoon_scene.py", ...), embedded at build time.
const std::string& exportTemplate(const std::string& name);
}  // namespace toonkit
