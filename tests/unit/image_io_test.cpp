// Issue 18: PNGs go through libpng and every other format through the dlopen()ed OpenImageIO
// module. The libpng path must give what OpenImageIO gave, bit for bit, both ways.

#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "test_paths.h"
#include "toonkit/image/image.h"
#include "toonkit/image/oiio_module.h"
#include "toonkit/model/texture.h"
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

// A PNG file's chunks in order: type and data.
std::vector<std::pair<std::string, std::vector<unsigned char>>> pngChunks(
    const std::vector<unsigned char>& file) {
    std::vector<std::pair<std::string, std::vector<unsigned char>>> chunks;
    for (size_t at = 8; at + 12 <= file.size();) {
        const size_t length = size_t(file[at]) << 24 | size_t(file[at + 1]) << 16 |
                              size_t(file[at + 2]) << 8 | file[at + 3];
        if (at + 12 + length > file.size()) break;
        chunks.push_back({std::string(file.begin() + at + 4, file.begin() + at + 8),
                          {file.begin() + at + 8, file.begin() + at + 8 + length}});
        at += 12 + length;
    }
    return chunks;
}

TEST(ImageIo, LargePngIsDeflatedInStripsAndReadsBackBitForBit) {
    // Several strips of ~1 MB of rows, deflated on their own threads: flat colour, gradients,
    // and a band of noise (the strips then differ in cost and in size).
    Image8 image(1500, 1100);
    uint32_t noise = 12345;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            uint8_t* p = image.at(x, y);
            noise = noise * 1664525u + 1013904223u;
            const bool noisy = y >= 400 && y < 520;
            p[0] = noisy ? uint8_t(noise >> 24) : uint8_t(x * 255 / image.width);
            p[1] = noisy ? uint8_t(noise >> 16) : uint8_t(y < 700 ? 190 : 40);
            p[2] = uint8_t((x / 64 + y / 64) % 2 ? 117 : 64);
            p[3] = uint8_t(y % 3 == 0 ? 255 : 128);
        }
    TempDir dir;
    writeImage(dir / "big.png", image);
    const std::vector<unsigned char> file = fileBytes(dir / "big.png");
    const auto chunks = pngChunks(file);
    ASSERT_GE(chunks.size(), 4u);
    EXPECT_EQ(chunks.front().first, "IHDR");
    EXPECT_EQ(chunks.back().first, "IEND");
    // The IDAT chunks hold one zlib stream (inflate checks its header and Adler-32): every row
    // as filter byte 0 and its pixels.
    std::vector<unsigned char> stream;
    size_t idats = 0;
    for (const auto& [type, data] : chunks)
        if (type == "IDAT") {
            stream.insert(stream.end(), data.begin(), data.end());
            ++idats;
        }
    EXPECT_GE(idats, 4u) << "one IDAT chunk per strip";
    const size_t rowBytes = size_t(image.width) * 4 + 1;
    std::vector<unsigned char> rows(rowBytes * image.height + 1);
    uLongf rowsLength = rows.size();
    ASSERT_EQ(uncompress(rows.data(), &rowsLength, stream.data(), stream.size()), Z_OK);
    ASSERT_EQ(rowsLength, rowBytes * image.height);
    size_t differ = 0;
    for (int y = 0; y < image.height; ++y) {
        differ += rows[y * rowBytes] != 0;
        differ += std::memcmp(&rows[y * rowBytes + 1], image.at(0, y), rowBytes - 1) != 0;
    }
    EXPECT_EQ(differ, 0u);
    // libpng and OpenImageIO read the pixels written.
    const Image viaLibpng = readImage(dir / "big.png");
    expectSameBits(viaLibpng, readImageWithOiio(dir / "big.png"), "big.png");
    EXPECT_EQ(viaLibpng.at(700, 450)[0], float(image.at(700, 450)[0]) * (1.0f / 255.0f));
    // The strips depend on the image only: the same file again.
    writeImage(dir / "again.png", image);
    EXPECT_EQ(fileBytes(dir / "again.png"), file);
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
        // Kept as bytes where the samples are 8-bit (palettes and 1-4 bit grey are expanded
        // to 8), as floats where they are 16: the same image either way, and so the same
        // texture as decoding the floats would give.
        for (const DecodedImage& d :
             {readImageKeeping8Bit(path),
              readImageFromMemoryKeeping8Bit(bytes.data(), bytes.size(), k.name)}) {
            ASSERT_EQ(d.bytes.width > 0, k.bitDepth != 16) << k.name;
            ASSERT_EQ(d.floats.width > 0, k.bitDepth == 16) << k.name;
            if (d.floats.width > 0) {
                expectSameBits(d.floats, viaLibpng, std::string(k.name) + " kept as floats");
                continue;
            }
            Image scaled(d.bytes.width, d.bytes.height);
            for (size_t i = 0; i < scaled.rgba.size(); ++i)
                scaled.rgba[i] = float(d.bytes.rgba[i]) * (1.0f / 255.0f);
            expectSameBits(scaled, viaLibpng, std::string(k.name) + " kept as bytes");
        }
        const Texture t = decodeTexture(path);
        ASSERT_EQ(t.rgb.size(), size_t(23 * 17 * 3)) << k.name;
        for (size_t i = 0; i < size_t(23 * 17); ++i)
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(std::memcmp(&t.rgb[i * 3 + c], &viaLibpng.rgba[i * 4 + c], 4), 0)
                    << k.name << " texel " << i;
        if (k.bitDepth != 16) {
            ASSERT_EQ(t.rgbx8.size(), size_t(23 * 17 * 4)) << k.name;
            for (size_t i = 0; i < size_t(23 * 17); ++i)
                for (int c = 0; c < 4; ++c)
                    ASSERT_EQ(t.rgbx8[i * 4 + c],
                              c < 3 ? uint8_t(std::lrint(viaLibpng.rgba[i * 4 + c] * 255)) : 0)
                        << k.name << " texel " << i;
        }
    }
}

// Every byte value through the texture's byte path: its float is the byte × 1/255, and that
// float's byte (the check the float path makes before keeping bytes) is the byte again.
TEST(ImageIo, EveryByteValueIsTheSameTexelThroughTheBytePath) {
    Image8 all(256, 1);
    for (int x = 0; x < 256; ++x)
        for (int c = 0; c < 4; ++c)
            all.at(x, 0)[c] = uint8_t(c == 3 ? 255 - x : (x + 85 * c) % 256);
    TempDir dir;
    writeImage(dir / "all.png", all);
    const Texture t = decodeTexture(dir / "all.png");
    ASSERT_EQ(t.rgbx8.size(), size_t(256 * 4));
    for (int x = 0; x < 256; ++x)
        for (int c = 0; c < 3; ++c) {
            const uint8_t b = all.at(x, 0)[c];
            const float f = t.rgb[size_t(x) * 3 + c];
            ASSERT_EQ(f, float(b) * (1.0f / 255.0f)) << x << " " << c;
            ASSERT_EQ(std::lrint(f * 255.0f), long(b)) << x << " " << c;
            ASSERT_EQ(float(std::lrint(f * 255.0f)) * (1.0f / 255.0f), f) << x << " " << c;
            ASSERT_EQ(t.rgbx8[size_t(x) * 4 + c], b) << x << " " << c;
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
