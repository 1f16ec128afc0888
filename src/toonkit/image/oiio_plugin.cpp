// libtoonkit_oiio.so: every OpenImageIO call of toonkit (oiio_module_api.h), for the formats
// other than PNG (EXR, TIFF, JPEG, TGA, …).

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "toonkit/image/oiio_module_api.h"

namespace {

void setError(char* error, size_t size, std::string message) {
    for (auto& c : message)
        if (c == '\n') c = ' ';
    while (!message.empty() && message.back() == ' ') message.pop_back();
    if (size == 0) return;
    std::strncpy(error, message.c_str(), size - 1);
    error[size - 1] = '\0';
}

OIIO::TypeDesc oiioType(int type) {
    return type == kToonkitOiioUint8    ? OIIO::TypeDesc::UINT8
           : type == kToonkitOiioUint16 ? OIIO::TypeDesc::UINT16
                                        : OIIO::TypeDesc::FLOAT;
}

// Raw stored values: no premultiplication of straight alpha on the way in.
int readOpened(std::unique_ptr<OIIO::ImageInput> in, ToonkitOiioPixels* out, char* error,
               size_t errorSize) {
    if (!in) {
        setError(error, errorSize, "cannot read image: " + OIIO::geterror());
        return 1;
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
        setError(error, errorSize, "image has no pixels");
        return 1;
    }
    if (int64_t(spec.width) * spec.height > (int64_t(1) << 28)) {
        setError(error, errorSize, "image is too large");
        return 1;
    }
    const size_t count = size_t(spec.width) * spec.height * spec.nchannels;
    auto* data = static_cast<float*>(std::malloc(count * sizeof(float)));
    if (!data) {
        setError(error, errorSize, "out of memory");
        return 1;
    }
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data)) {
        setError(error, errorSize, "cannot read image: " + in->geterror());
        std::free(data);
        return 1;
    }
    *out = {spec.width, spec.height, spec.nchannels, data};
    return 0;
}

OIIO::ImageSpec readConfig() {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    return config;
}

int readFile(const char* path, ToonkitOiioPixels* out, char* error, size_t errorSize) try {
    OIIO::ImageSpec config = readConfig();
    return readOpened(OIIO::ImageInput::open(path, &config), out, error, errorSize);
} catch (const std::exception& e) {
    setError(error, errorSize, e.what());
    return 1;
}

int readMemory(const void* data, size_t size, const char* formatHint, ToonkitOiioPixels* out,
               char* error, size_t errorSize) try {
    OIIO::ImageSpec config = readConfig();
    OIIO::Filesystem::IOMemReader reader(const_cast<void*>(data), size);
    // OpenImageIO 2.4's readers take the proxy from the configuration ("oiio:ioproxy").
    OIIO::Filesystem::IOProxy* proxy = &reader;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    return readOpened(OIIO::ImageInput::open(formatHint, &config, &reader), out, error, errorSize);
} catch (const std::exception& e) {
    setError(error, errorSize, e.what());
    return 1;
}

int write(const char* path, int width, int height, int fileType, int pixelType, const void* pixels,
          char* error, size_t errorSize) try {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) {
        setError(error, errorSize, "cannot write image: " + OIIO::geterror());
        return 1;
    }
    OIIO::ImageSpec spec(width, height, 4, oiioType(fileType));
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // straight alpha: RGB stored as computed
    if (fileType == kToonkitOiioUint8) {          // toonkit's PNG settings (png.cpp), for the tests
        spec.attribute("png:compressionLevel", 6);
        spec.attribute("png:filter", 8);  // PNG_FILTER_NONE
    }
    if (!out->open(path, spec) || !out->write_image(oiioType(pixelType), pixels) || !out->close()) {
        setError(error, errorSize, "cannot write image: " + out->geterror());
        return 1;
    }
    return 0;
} catch (const std::exception& e) {
    setError(error, errorSize, e.what());
    return 1;
}

constexpr ToonkitOiioApi kApi{kToonkitOiioApiVersion, readFile, readMemory, write};

}  // namespace

extern "C" __attribute__((visibility("default"))) const ToonkitOiioApi* toonkit_oiio_api(void) {
    return &kApi;
}
