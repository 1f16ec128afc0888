#pragma once
// PNG files through libpng, the reference PNG library: toonkit's own frames and most of what it
// reads (Blender's and POV-Ray's renders, textures) without loading OpenImageIO.

#include <cstddef>
#include <cstdint>
#include <string>

#include "toonkit/image/image.h"

namespace toonkit {

bool hasPngSignature(const unsigned char* bytes, size_t size);

// The stored values scaled to 0..1 (8-bit v → v · (1/255), 16-bit v → v · (1/65535)), as
// OpenImageIO reads them: palettes expanded, tRNS as alpha, no gamma applied, grey and RGB
// gain alpha 1. Throws Error naming `path` (or `name`).
Image readPng(const std::string& path);
Image readPng(const unsigned char* data, size_t size, const std::string& name);

// 8-bit RGBA to `tmp`; errors name `path`. Deflate level 6 and no row filter: flat toon colours
// deflate well unfiltered, so a 1080p frame is written in ~32 ms at half the size of level 3
// with libpng's adaptive filters (~60 ms), measured on the README's machine.
void writePng(const std::string& path, const std::string& tmp, int width, int height,
              const uint8_t* rgba);

}  // namespace toonkit
