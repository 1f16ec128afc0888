#pragma once
// The HBToon parameter table (material/material.h, hbtoonParams()) as the exporters'
// templates need it, generated at export time so that nothing is kept in step by hand:
// POV-Ray's named parameters, defaults, clamps and HBToon() macro, written into
// pov_templates/hbtoon.inc between its "toonkit parameter table" markers, and the Blender
// group's inputs, written ahead of blender_scripts/hbtoon_blender.py.

#include <string>

namespace toonkit {

// The lines POV-Ray's hbtoon.inc holds between kPovParamsBegin and kPovParamsEnd.
std::string povParameterMacros();
extern const char* const kPovParamsBegin;
extern const char* const kPovParamsEnd;

// pov_templates/hbtoon.inc with its parameter block generated afresh: what every export
// writes as hbtoon.inc.
std::string povMacrosInclude();

// TOONKIT_PARAMS for the Blender script: the surface parameters as JSON rows
// [Unity name, kind, default, min, max, description], in the shader's order.
std::string blenderParameterRows();

}  // namespace toonkit
