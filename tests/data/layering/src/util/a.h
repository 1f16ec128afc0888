#pragma once
// A util header that reaches up into scene/: layering.py must refuse it.
#include "toonkit/util/b.h"
#include "toonkit/scene/scene.h"
