// libFuzzer target: the diff's image reading (libpng, or OpenImageIO through its module) and the
// compare on what it reads. Inputs go through a per-process temporary file, as diff reads files.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "toonkit/image/compare.h"
#include "toonkit/image/image.h"
#include "toonkit/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::string path = "/tmp/toonkit-fuzz-image-" + std::to_string(getpid()) + ".png";
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    try {
        toonkit::Image img = toonkit::readImage(path);
        if (img.width * static_cast<int64_t>(img.height) <= 256 * 256)
            toonkit::compareImages(img, img, {});
    } catch (const toonkit::Error&) {
    }
    return 0;
}
