# Generates a C++ source holding the exporters' templates (blender_scripts/, pov_templates/),
# so the toonkit binary is self-contained. Run at build time; inputs: OUT, FILES (;-list), ROOT.
set(body "// Generated from blender_scripts/ and pov_templates/ by cmake/embed_templates.cmake.\n#include \"toonkit/export/templates.h\"\n#include <map>\n#include <stdexcept>\nnamespace toonkit {\nconst std::string& exportTemplate(const std::string& name) {\n  static const std::map<std::string, std::string> kTemplates = {\n")
foreach(f ${FILES})
  file(READ "${ROOT}/${f}" content)
  string(FIND "${content}" ")TKTPL\"" bad)
  if(NOT bad EQUAL -1)
    message(FATAL_ERROR "${f} contains the raw-string delimiter")
  endif()
  string(APPEND body "    {\"${f}\", R\"TKTPL(${content})TKTPL\"},\n")
endforeach()
string(APPEND body "  };\n  auto it = kTemplates.find(name);\n  if (it == kTemplates.end()) throw std::logic_error(\"no embedded template \" + name);\n  return it->second;\n}\n}  // namespace toonkit\n")
file(WRITE "${OUT}.tmp" "${body}")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
