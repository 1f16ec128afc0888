// Issue 18: PNGs go through libpng and every other format through the dlopen()ed OpenImageIO
// module. The libpng path must give what OpenImageIO gave, bit for bit, both ways.

#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include "test_paths.h"
#include "toonkit/image/image.h"
#include "toonkit/image/oiio_module.h"
#include "toonkit/util/error.h"

using namespace toonkit;

namespace {

std::vector<unsigned char> fileBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expectSameBits(const Image& a, const Image& b, const std::string& what) {
    ASSERT_EQ(a.width, b.width) << what;
    ASSERT_EQ(a.height, b.height) << what;
    size_t differ = 0, first = 0;
    for (size_t i = 0; i < a.rgba.size(); ++i)
        if (std::memcmp(&a.rgba[i], &b.rgba[i], sizeof(float)) != 0 && differ++ == 0) first = i;
    EXPECT_EQ(differ, 0u) << what << ": first at float " << first << ": " << a.rgba[first] << " vs "
                          << b.rgba[first];
}

// A frame with flat areas, gradients and partial alpha, like a toon render.
Image testFrame(int w, int h) {
    Image img(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float* p = img.at(x, y);
            const bool inBall = (x - w / 2) * (x - w / 2) + (y - h / 2) * (y - h / 2) < h * h / 9;
            p[0] = inBall ? 1.0f : float(x) / w;
            p[1] = inBall ? 0.74f : float(y) / h;
            p[2] = inBall ? 0.46f : 0.25f;
            p[3] = inBall ? 1.0f : float((x + y) % 7) / 6;
        }
    return img;
}

// One PNG of the given kind, written with libpng directly, samples from a fixed pattern.
struct PngKind {
    const char* name;
    int colorType, bitDepth;
    bool transparency = false, interlaced = false, gamma = false;
};

void writeKind(const std::string& path, const PngKind& k, int w, int h) {
    FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_TRUE(f);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, k.bitDepth, k.colorType,
                 k.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (k.colorType == PNG_COLOR_TYPE_PALETTE) {
        png_color palette[256];
        const int entries = 1 << k.bitDepth;
        for (int i = 0; i < entries; ++i)
            palette[i] = {png_byte(i * 17), png_byte(255 - i * 13), png_byte((i * 71) % 256)};
        png_set_PLTE(png, info, palette, entries);
        if (k.transparency) {
            png_byte alpha[5] = {0, 64, 128, 200, 255};
            png_set_tRNS(png, info, alpha, 5, nullptr);
        }
    } else if (k.transparency) {
        png_color_16 key{};
        key.gray = key.red = 3;
        key.green = 5;
        key.blue = 7;
        png_set_tRNS(png, info, nullptr, 0, &key);
    }
    if (k.gamma) png_set_gAMA(png, info, 1.0 / 2.2);
    png_write_info(png, info);
    if (k.bitDepth == 16) png_set_swap(png);  // samples below are host-order uint16
    const int channels = png_get_channels(png, info);
    const size_t rowBytes = png_get_rowbytes(png, info);
    std::vector<png_byte> bytes(rowBytes * h, 0);
    const int maxValue = (1 << k.bitDepth) - 1;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c) {
                const int v = (x * 37 + y * 11 + c * 101 + (x * y) % 13) % (maxValue + 1);
                const size_t sample = size_t(x) * channels + c;
                png_byte* row = &bytes[y * rowBytes];
                if (k.bitDepth == 16) {
                    const uint16_t wide = uint16_t(v * 257 + x);
                    std::memcpy(row + sample * 2, &wide, 2);
                } else if (k.bitDepth == 8) {
                    row[sample] = png_byte(v);
                } else {  // packed 1/2/4-bit grey or palette indices, first pixel high bits
                    const int perByte = 8 / k.bitDepth;
                    const int shift = 8 - k.bitDepth * (1 + int(sample % perByte));
                    row[sample / perByte] |= png_byte((v & maxValue) << shift);
                }
            }
    std::vector<png_bytep> rows(h);
    for (int y = 0; y < h; ++y) rows[y] = &bytes[y * rowBytes];
    png_write_image(png, rows.data());
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
}

}  // namespace

TEST(ImageIo, PngFromLibpngIsTheFileOpenImageIoWrote) {
    TempDir dir;
    const Image frame = testFrame(97, 61);
    writeImage(dir / "libpng.png", frame);
    NoInitVector<uint8_t> bytes(frame.rgba.size());
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = quantize8(frame.rgba[i]);
    writeImageWithOiio(dir / "oiio.png", dir / "oiio.png", frame.width, frame.height,
                       kToonkitOiioUint8, kToonkitOiioUint8, bytes.data());
    // Same deflate level, no row filter, same chunks: the same bytes, so the same pixels.
    EXPECT_EQ(fileBytes(dir / "libpng.png"), fileBytes(dir / "oiio.png"));
    expectSameBits(readImage(dir / "libpng.png"), readImageWithOiio(dir / "oiio.png"), "frame");
    Image back = readImage(dir / "libpng.png");
    EXPECT_EQ(back.at(48, 30)[1], float(quantize8(0.74f)) * (1.0f / 255.0f));
}

TEST(ImageIo, Image8PngIsTheSameFileAsTheFloatImages) {
    TempDir dir;
    const Image frame = testFrame(40, 30);
    Image8 eight(frame.width, frame.height);
    for (size_t i = 0; i < frame.rgba.size(); ++i) eight.rgba[i] = quantize8(frame.rgba[i]);
    writeImage(dir / "float.png", frame);
    writeImage(dir / "eight.png", eight);
    EXPECT_EQ(fileBytes(dir / "float.png"), fileBytes(dir / "eight.png"));
}

TEST(ImageIo, EveryKindOfPngReadsAsOpenImageIoReadsIt) {
    const PngKind kinds[] = {
        {"grey1", PNG_COLOR_TYPE_GRAY, 1},
        {"grey2", PNG_COLOR_TYPE_GRAY, 2},
        {"grey4", PNG_COLOR_TYPE_GRAY, 4},
        {"grey8", PNG_COLOR_TYPE_GRAY, 8},
        {"grey16", PNG_COLOR_TYPE_GRAY, 16},
        {"grey8_trns", PNG_COLOR_TYPE_GRAY, 8, true},
        {"grey_alpha8", PNG_COLOR_TYPE_GRAY_ALPHA, 8},
        {"grey_alpha16", PNG_COLOR_TYPE_GRAY_ALPHA, 16},
        {"palette4", PNG_COLOR_TYPE_PALETTE, 4},
        {"palette8", PNG_COLOR_TYPE_PALETTE, 8},
        {"palette8_trns", PNG_COLOR_TYPE_PALETTE, 8, true},
        {"rgb8", PNG_COLOR_TYPE_RGB, 8},
        {"rgb16", PNG_COLOR_TYPE_RGB, 16},
        {"rgb8_trns", PNG_COLOR_TYPE_RGB, 8, true},
        {"rgba8", PNG_COLOR_TYPE_RGBA, 8},
        {"rgba16", PNG_COLOR_TYPE_RGBA, 16},
        {"rgba8_interlaced", PNG_COLOR_TYPE_RGBA, 8, false, true},
        {"rgb8_gamma", PNG_COLOR_TYPE_RGB, 8, false, false, true},
    };
    TempDir dir;
    for (const PngKind& k : kinds) {
        const std::string path = dir / (std::string(k.name) + ".png");
        writeKind(path, k, 23, 17);
        const Image viaLibpng = readImage(path), viaOiio = readImageWithOiio(path);
        expectSameBits(viaLibpng, viaOiio, k.name);
        const std::vector<unsigned char> bytes = fileBytes(path);
        expectSameBits(readImageFromMemory(bytes.data(), bytes.size(), k.name), viaLibpng,
                       std::string(k.name) + " from memory");
    }
}

TEST(ImageIo, OtherFormatsGoThroughTheModuleFromFilesAndMemory) {
    TempDir dir;
    const Image frame = testFrame(33, 21);
    for (const char* name : {"f.exr", "f.tif"}) {
        writeImage(dir / name, frame);
        const Image fromFile = readImage(dir / name);
        const std::vector<unsigned char> bytes = fileBytes(dir / name);
        expectSameBits(readImageFromMemory(bytes.data(), bytes.size(), name), fromFile, name);
        EXPECT_NEAR(fromFile.at(16, 10)[1], 0.74f, 1e-4f) << name;
    }
    expectSameBits(readImage(dir / "f.exr"), frame, "exr is float");
}

TEST(ImageIo, UnreadablePngNamesTheFile) {
    TempDir dir;
    const Image frame = testFrame(20, 20);
    writeImage(dir / "whole.png", frame);
    std::vector<unsigned char> bytes = fileBytes(dir / "whole.png");
    bytes.resize(bytes.size() / 2);
    {
        std::ofstream out(dir / "cut.png", std::ios::binary);
        out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    }
    try {
        readImage(dir / "cut.png");
        FAIL() << "a truncated PNG was read";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("cut.png: cannot read PNG"), std::string::npos)
            << e.what();
    }
    EXPECT_THROW(readImageFromMemory(bytes.data(), bytes.size(), "embedded.png"), Error);
}
