#pragma once
#include "toonkit/util/a.h"
