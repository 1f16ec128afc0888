#pragma once
// The C interface of libtoonkit_oiio.so, the one part of toonkit that links OpenImageIO
// (~260 shared libraries on Debian 12, ~0.4 s of start-up). toonkit dlopen()s it on the first
// image that is not a PNG (oiio_module.cpp loads it; PNGs go through libpng, png.cpp).
// Plain C types only, no exceptions across the boundary: errors come back as text.

#include <cstddef>

extern "C" {

enum { kToonkitOiioApiVersion = 1 };

enum ToonkitOiioType { kToonkitOiioUint8 = 0, kToonkitOiioUint16 = 1, kToonkitOiioFloat = 2 };

// Pixels as stored, `channels` floats per pixel (rows top to bottom), malloc()ed by the module;
// the caller releases them with free().
struct ToonkitOiioPixels {
    int width, height, channels;
    float* data;
};

struct ToonkitOiioApi {
    int version;  // kToonkitOiioApiVersion
    // Return 0 on success, otherwise non-zero with a NUL-terminated message in `error`.
    // `formatHint` is a file name whose extension names the format of in-memory bytes.
    int (*readFile)(const char* path, ToonkitOiioPixels* out, char* error, size_t errorSize);
    int (*readMemory)(const void* data, size_t size, const char* formatHint, ToonkitOiioPixels* out,
                      char* error, size_t errorSize);
    // Writes width × height RGBA pixels of `pixelType` to `path` (format by its extension),
    // stored as `fileType`, straight alpha, no transfer function.
    int (*write)(const char* path, int width, int height, int fileType, int pixelType,
                 const void* pixels, char* error, size_t errorSize);
};

// The module's one exported symbol.
const ToonkitOiioApi* toonkit_oiio_api(void);
typedef const ToonkitOiioApi* (*ToonkitOiioApiFunction)(void);
}
