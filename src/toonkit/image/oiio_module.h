#pragma once
// Finds and dlopen()s libtoonkit_oiio.so (oiio_module_api.h) on first use.

#include <string>

#include "toonkit/image/oiio_module_api.h"

namespace toonkit {

// The module, loaded once per process. Where it is looked for, in order: $TOONKIT_OIIO_MODULE
// (that file only, when set), beside the executable (/proc/self/exe), in ../lib/toonkit/ from
// it, and where the build put it. Throws Error naming `file` and `format` ("EXR", …) when no
// module loads.
const ToonkitOiioApi& oiioModule(const std::string& file, const std::string& format);

// Decoded through the module: for the formats other than PNG, and for the tests that hold
// the libpng path against OpenImageIO's.
struct Image;
Image readImageWithOiio(const std::string& path);
Image readImageWithOiio(const unsigned char* data, size_t size, const std::string& name);
// Writes RGBA pixels of `pixelType` as `fileType` to `tmp` (format by its extension); errors
// name `path`.
void writeImageWithOiio(const std::string& path, const std::string& tmp, int width, int height,
                        ToonkitOiioType fileType, ToonkitOiioType pixelType, const void* pixels);

}  // namespace toonkit
