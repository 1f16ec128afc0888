#include "toonkit/image/image.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>

#include "toonkit/util/error.h"
#include "toonkit/util/fileutil.h"

namespace toonkit {

namespace {
std::string oneLine(std::string s) {
    for (auto& c : s)
        if (c == '\n') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}
}  // namespace

Image readImage(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
    if (std::filesystem::is_directory(path, ec)) fail(path, "is a folder, not an image");
    // Raw stored values: no premultiplication of PNG's straight alpha on the way in.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) fail(path, "cannot read image: " + oneLine(OIIO::geterror()));
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
        fail(path, "image has no pixels");
    if (int64_t(spec.width) * spec.height > (int64_t(1) << 28))
        fail(path, "image is too large to compare");
    const int nc = spec.nchannels;
    std::vector<float> raw(static_cast<size_t>(spec.width) * spec.height * nc);
    if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, raw.data()))
        fail(path, "cannot read image: " + oneLine(in->geterror()));
    in->close();
    Image img(spec.width, spec.height);
    for (size_t i = 0, n = static_cast<size_t>(spec.width) * spec.height; i < n; ++i) {
        const float* s = &raw[i * nc];
        float* d = &img.rgba[i * 4];
        if (nc >= 3) {
            d[0] = s[0];
            d[1] = s[1];
            d[2] = s[2];
            d[3] = nc >= 4 ? s[3] : 1.0f;
        } else {
            d[0] = d[1] = d[2] = s[0];
            d[3] = nc == 2 ? s[1] : 1.0f;
        }
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(d[c])) d[c] = 0;
    }
    return img;
}

bool isSupportedOutputImage(const std::string& path) {
    std::string ext = fileExtensionLower(path);
    return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".exr";
}

namespace {

// Opens `tmp` for `path`'s format, writes `pixels` of `type` and closes it.
void writeWithOiio(const std::string& path, const std::string& tmp, int width, int height,
                   OIIO::TypeDesc fileType, OIIO::TypeDesc pixelType, const void* pixels) {
    auto out = OIIO::ImageOutput::create(tmp);
    if (!out) fail(path, "cannot write image: " + oneLine(OIIO::geterror()));
    OIIO::ImageSpec spec(width, height, 4, fileType);
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // straight alpha: RGB stored as computed
    // The numbers are the model's own (Unity's Gamma colour space): no transfer function.
    if (fileType == OIIO::TypeDesc::UINT8) {
        // Flat toon colours deflate well unfiltered: level 6 without libpng's adaptive row
        // filters writes a 1080p frame in ~32 ms at half the size of level 3 with them
        // (~60 ms), measured on the README's machine.
        spec.attribute("png:compressionLevel", 6);
        spec.attribute("png:filter", 8);  // PNG_FILTER_NONE
    }
    if (!out->open(tmp, spec)) fail(path, "cannot write image: " + oneLine(out->geterror()));
    if (!out->write_image(pixelType, pixels) || !out->close())
        fail(path, "cannot write image: " + oneLine(out->geterror()));
}

}  // namespace

void writeImage(const std::string& path, const Image& image) {
    std::string ext = fileExtensionLower(path);
    if (!isSupportedOutputImage(path))
        fail(path, "unsupported output format '" + ext + "' (use .png, .exr or .tif)");
    writeFileAtomically(path, [&](const std::string& tmp) {
        if (ext == ".png") {
            std::vector<unsigned char> bytes(image.rgba.size());
            for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = quantize8(image.rgba[i]);
            writeWithOiio(path, tmp, image.width, image.height, OIIO::TypeDesc::UINT8,
                          OIIO::TypeDesc::UINT8, bytes.data());
        } else {
            writeWithOiio(path, tmp, image.width, image.height,
                          ext == ".exr" ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT16,
                          OIIO::TypeDesc::FLOAT, image.rgba.data());
        }
    });
}

void writeImage(const std::string& path, const Image8& image) {
    const std::string ext = fileExtensionLower(path);
    if (ext != ".png") fail(path, "8-bit images are written as .png only, not '" + ext + "'");
    writeFileAtomically(path, [&](const std::string& tmp) {
        writeWithOiio(path, tmp, image.width, image.height, OIIO::TypeDesc::UINT8,
                      OIIO::TypeDesc::UINT8, image.rgba.data());
    });
}

}  // namespace toonkit
