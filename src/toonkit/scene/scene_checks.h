#pragma once
// Checks of a loaded scene together with its bound materials, reported as warnings.

#include <vector>

#include "toonkit/material/material.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/error.h"

namespace toonkit {

// An object-space outline (_OutlineSpace object) whose _OutlineSize is over 10% of the
// bounding radius of an object it is drawn on was made for a model of another scale: one
// warning per material, naming the objects and suggesting world or screen space.
void warnOversizedObjectOutlines(const Scene& scene, const std::vector<Material>& materials,
                                 Diagnostics& diag);

}  // namespace toonkit
