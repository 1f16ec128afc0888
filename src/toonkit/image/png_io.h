#pragma once
// PNG files through libpng, the reference PNG library: toonkit's own frames and most of what it
// reads (Blender's and POV-Ray's renders, textures) without loading OpenImageIO.

#include <cstddef>
#include <cstdint>
#include <string>

#include "toonkit/image/image.h"

namespace toonkit {

class ThreadPool;

bool hasPngSignature(const unsigned char* bytes, size_t size);

// The stored values scaled to 0..1 (8-bit v → v · (1/255), 16-bit v → v · (1/65535)), as
// OpenImageIO reads them: palettes expanded, tRNS as alpha, no gamma applied, grey and RGB
// gain alpha 1. Throws Error naming `path` (or `name`).
Image readPng(const std::string& path);
Image readPng(const unsigned char* data, size_t size, const std::string& name);

// The same image with its 8-bit samples kept as bytes (DecodedImage), or for a 16-bit file
// as readPng() gives it.
DecodedImage readPngKeeping8Bit(const std::string& path);
DecodedImage readPngKeeping8Bit(const unsigned char* data, size_t size, const std::string& name);

// 8-bit RGBA to `tmp`; errors name `path`. Deflate level 6 and no row filter: flat toon colours
// deflate well unfiltered, at half the size of level 3 with libpng's adaptive filters and in a
// third of its time. An image of 2 MB or more is deflated in strips of ~1 MB of rows across
// the cores, as pigz does (each strip primed with the 32 KB before it, so the file is as small):
// a 1080p frame in ~13 ms on the README's 2-core machine instead of ~23 ms. Smaller images go
// through libpng's own writer.
// The strips go to `pool`'s threads (without one, to a pool of every core).
void writePng(const std::string& path, const std::string& tmp, int width, int height,
              const uint8_t* rgba, ThreadPool* pool = nullptr);

}  // namespace toonkit
