#include "toonkit/image/png_io.h"

#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "toonkit/util/error.h"
#include "toonkit/util/threadpool.h"

namespace toonkit {

namespace {

// libpng reports errors by longjmp; each libpng call sequence runs in a function whose frame
// holds nothing with a destructor (state lives in these structs), and the message is kept.
struct PngErrorText {
    char text[256] = "";
};

void onPngError(png_structp png, png_const_charp message) {
    auto* error = static_cast<PngErrorText*>(png_get_error_ptr(png));
    std::snprintf(error->text, sizeof error->text, "%s", message);
    png_longjmp(png, 1);
}

void onPngWarning(png_structp, png_const_charp) {}

struct MemorySource {
    const unsigned char* data;
    size_t size, offset;
};

void readFromMemory(png_structp png, png_bytep out, png_size_t count) {
    auto* source = static_cast<MemorySource*>(png_get_io_ptr(png));
    if (count > source->size - source->offset) png_error(png, "file is truncated");
    std::memcpy(out, source->data + source->offset, count);
    source->offset += count;
}

struct Decoded {
    png_uint_32 width = 0, height = 0;
    int channels = 0, bitDepth = 0;
    NoInitVector<unsigned char> bytes;  // rows top to bottom, 16-bit samples big-endian
    std::vector<png_bytep> rows;
};

constexpr int64_t kMaxPixels = int64_t(1) << 28;

// Phase 1: the header, the transforms to 8- or 16-bit samples of 1-4 channels, the rows.
bool decode(png_structp png, png_infop info, Decoded& out) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_read_info(png, info);
    const int colorType = png_get_color_type(png, info);
    if (colorType == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (colorType == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8)
        png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    out.width = png_get_image_width(png, info);
    out.height = png_get_image_height(png, info);
    out.channels = png_get_channels(png, info);
    out.bitDepth = png_get_bit_depth(png, info);
    if (int64_t(out.width) * out.height > kMaxPixels) png_error(png, "image is too large");
    const size_t rowBytes = png_get_rowbytes(png, info);
    out.bytes.resize(rowBytes * out.height);
    out.rows.resize(out.height);
    for (png_uint_32 y = 0; y < out.height; ++y) out.rows[y] = &out.bytes[y * rowBytes];
    png_read_image(png, out.rows.data());
    png_read_end(png, nullptr);
    return true;
}

// Phase 2: samples to toonkit's float RGBA.
Image toImage(const Decoded& d) {
    const int nc = d.channels;
    const bool wide = d.bitDepth == 16;
    const float scale = wide ? 1.0f / 65535.0f : 1.0f / 255.0f;
    auto sample = [&](size_t index) {
        return wide ? float((d.bytes[index * 2] << 8) | d.bytes[index * 2 + 1]) * scale
                    : float(d.bytes[index]) * scale;
    };
    Image img(int(d.width), int(d.height));
    for (size_t i = 0, n = size_t(d.width) * d.height; i < n; ++i) {
        float* out = &img.rgba[i * 4];
        const size_t s = i * nc;
        if (nc >= 3) {
            out[0] = sample(s);
            out[1] = sample(s + 1);
            out[2] = sample(s + 2);
            out[3] = nc == 4 ? sample(s + 3) : 1.0f;
        } else {
            out[0] = out[1] = out[2] = sample(s);
            out[3] = nc == 2 ? sample(s + 1) : 1.0f;
        }
    }
    return img;
}

// Phase 2 for 8-bit samples kept as bytes: RGBA, grey replicated and alpha 255 where the file
// has none (toImage()'s values are these × 1/255).
Image8 toImage8(const Decoded& d) {
    const int nc = d.channels;
    const size_t n = size_t(d.width) * d.height;
    Image8 img(int(d.width), int(d.height));
    uint8_t* __restrict out = img.rgba.data();
    const unsigned char* __restrict in = d.bytes.data();
    if (nc == 4) {  // the rows are the pixels, without padding
        std::memcpy(out, in, n * 4);
        return img;
    }
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 4; ++c) {
            // The sample each channel takes: grey's for r, g and b; alpha after the colours.
            const int at = nc >= 3 ? c : (c < 3 ? 0 : 1);
            const bool has = c < 3 || nc == 2 || nc == 4;
            out[i * 4 + c] = has ? in[i * nc + at] : 255;
        }
    return img;
}

struct ReadStructs {
    png_structp png = nullptr;
    png_infop info = nullptr;
    PngErrorText error;
    ReadStructs() {
        png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
        if (png) info = png_create_info_struct(png);
    }
    ~ReadStructs() { png_destroy_read_struct(&png, &info, nullptr); }
};

struct FileCloser {
    void operator()(FILE* f) const { std::fclose(f); }
};

}  // namespace

bool hasPngSignature(const unsigned char* bytes, size_t size) {
    return size >= 8 && png_sig_cmp(bytes, 0, 8) == 0;
}

namespace {

// The file's or the bytes' samples, decoded; errors name `path` (or `name`).
Decoded decodeFile(const std::string& path) {
    std::unique_ptr<FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) fail(path, std::string("cannot open: ") + std::strerror(errno));
    ReadStructs s;
    if (!s.info) fail(path, "cannot read PNG: out of memory");
    png_init_io(s.png, file.get());
    Decoded decoded;
    if (!decode(s.png, s.info, decoded))
        fail(path, std::string("cannot read PNG: ") + s.error.text);
    return decoded;
}

Decoded decodeMemory(const unsigned char* data, size_t size, const std::string& name) {
    ReadStructs s;
    if (!s.info) fail(name, "cannot read PNG: out of memory");
    MemorySource source{data, size, 0};
    png_set_read_fn(s.png, &source, readFromMemory);
    Decoded decoded;
    if (!decode(s.png, s.info, decoded))
        fail(name, std::string("cannot read PNG: ") + s.error.text);
    return decoded;
}

DecodedImage keeping8Bit(const Decoded& d) {
    DecodedImage out;
    if (d.bitDepth == 8)
        out.bytes = toImage8(d);
    else
        out.floats = toImage(d);
    return out;
}

}  // namespace

Image readPng(const std::string& path) { return toImage(decodeFile(path)); }

Image readPng(const unsigned char* data, size_t size, const std::string& name) {
    return toImage(decodeMemory(data, size, name));
}

DecodedImage readPngKeeping8Bit(const std::string& path) { return keeping8Bit(decodeFile(path)); }

DecodedImage readPngKeeping8Bit(const unsigned char* data, size_t size, const std::string& name) {
    return keeping8Bit(decodeMemory(data, size, name));
}

namespace {

constexpr int kDeflateLevel = 6;
constexpr size_t kWindow = 32768;  // deflate's, and the dictionary each strip starts from

// The rows of one strip of the IDAT stream, deflated: [firstRow, firstRow + rows), each as PNG
// stores it (filter byte 0, then the pixels).
struct Strip {
    int firstRow = 0, rows = 0;
    std::vector<unsigned char> deflated;
    uLong adler = 1, length = 0;  // Adler-32 and length of the strip's uncompressed bytes
    bool failed = false;
};

// Strip `s` as a raw deflate stream primed with the kWindow bytes of the stream before it, ended
// by a sync flush (byte-aligned, not final) or, for the last strip, by the final block: the
// strips' streams concatenate into one (as pigz compresses in parallel).
void deflateStrip(Strip& s, int width, const uint8_t* rgba, bool last) {
    const size_t pixelBytes = static_cast<size_t>(width) * 4, rowBytes = pixelBytes + 1;
    static const unsigned char kFilterNone = 0;
    z_stream z{};
    if (deflateInit2(&z, kDeflateLevel, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        s.failed = true;
        return;
    }
    if (s.firstRow > 0) {
        const int back =
            static_cast<int>(std::min<size_t>(s.firstRow, (kWindow + rowBytes - 1) / rowBytes));
        std::vector<unsigned char> before;
        before.reserve(back * rowBytes);
        for (int y = s.firstRow - back; y < s.firstRow; ++y) {
            const uint8_t* row = rgba + static_cast<size_t>(y) * pixelBytes;
            before.push_back(kFilterNone);
            before.insert(before.end(), row, row + pixelBytes);
        }
        const size_t keep = std::min(before.size(), kWindow);
        deflateSetDictionary(&z, before.data() + before.size() - keep, static_cast<uInt>(keep));
    }
    // Toon frames deflate to a few percent: start small (fresh pages cost), grow as needed.
    s.deflated.resize(std::max<size_t>(4096, rowBytes * s.rows / 16));
    size_t written = 0;
    // Deflates what z.next_in holds with `flush`, growing the output as it fills.
    auto pump = [&](int flush) {
        for (;;) {
            z.next_out = s.deflated.data() + written;
            z.avail_out = static_cast<uInt>(s.deflated.size() - written);
            const int result = deflate(&z, flush);
            written = s.deflated.size() - z.avail_out;
            if (result == Z_STREAM_ERROR) return false;
            if (z.avail_out != 0 && z.avail_in == 0)
                return flush != Z_FINISH || result == Z_STREAM_END;
            s.deflated.resize(s.deflated.size() * 2);
        }
    };
    for (int r = 0; r < s.rows && !s.failed; ++r) {
        const uint8_t* row = rgba + static_cast<size_t>(s.firstRow + r) * pixelBytes;
        s.adler = adler32(s.adler, &kFilterNone, 1);
        s.adler = adler32(s.adler, row, static_cast<uInt>(pixelBytes));
        z.next_in = const_cast<Bytef*>(&kFilterNone);
        z.avail_in = 1;
        s.failed = !pump(Z_NO_FLUSH);
        z.next_in = const_cast<Bytef*>(row);
        z.avail_in = static_cast<uInt>(pixelBytes);
        const int flush = r + 1 < s.rows ? Z_NO_FLUSH : last ? Z_FINISH : Z_SYNC_FLUSH;
        s.failed = s.failed || !pump(flush);
    }
    s.length = static_cast<uLong>(rowBytes * s.rows);
    s.deflated.resize(written);
    deflateEnd(&z);
}

// The strips of a large image, each at least ~1 MB of rows, so the bytes written depend on
// the image only, whatever the threads; empty when one deflate stream is as fast (small images).
std::vector<Strip> stripsOf(int width, int height) {
    const size_t rowBytes = static_cast<size_t>(width) * 4 + 1;
    const int rowsPerStrip = static_cast<int>(std::max<size_t>(16, (size_t(1) << 20) / rowBytes));
    if (height < 2 * rowsPerStrip) return {};
    std::vector<Strip> strips;
    for (int y = 0; y < height; y += rowsPerStrip)
        strips.push_back({y, std::min(rowsPerStrip, height - y), {}});
    return strips;
}

void setHeader(png_structp png, png_infop info, FILE* file, int width, int height) {
    png_init_io(png, file);
    png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGBA,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_oFFs(png, info, 0, 0, PNG_OFFSET_PIXEL);  // as OpenImageIO wrote toonkit's PNGs
}

bool encode(png_structp png, png_infop info, FILE* file, int width, int height, png_bytep* rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    setHeader(png, info, file, width, height);
    png_set_compression_level(png, kDeflateLevel);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, info);
    return true;
}

// The strips' streams made one zlib stream: its header before the first, the Adler-32 of the
// whole after the last.
void joinStrips(std::vector<Strip>& strips) {
    uLong adler = 1;
    for (const Strip& s : strips) adler = adler32_combine(adler, s.adler, s.length);
    const unsigned char zlibHeader[2] = {0x78, 0x9c};  // deflate, 32 KB window, default level
    strips.front().deflated.insert(strips.front().deflated.begin(), zlibHeader, zlibHeader + 2);
    for (int shift = 24; shift >= 0; shift -= 8)
        strips.back().deflated.push_back(static_cast<unsigned char>(adler >> shift));
}

// The same file layout with the IDAT stream of joinStrips(), one IDAT chunk a strip.
bool encodeStrips(png_structp png, png_infop info, FILE* file, int width, int height,
                  const std::vector<Strip>& strips) {
    if (setjmp(png_jmpbuf(png))) return false;
    setHeader(png, info, file, width, height);
    png_write_info(png, info);
    for (const Strip& s : strips)
        png_write_chunk(png, reinterpret_cast<png_const_bytep>("IDAT"), s.deflated.data(),
                        s.deflated.size());
    png_write_chunk(png, reinterpret_cast<png_const_bytep>("IEND"), nullptr, 0);
    return true;
}

struct WriteStructs {
    png_structp png = nullptr;
    png_infop info = nullptr;
    PngErrorText error;
    WriteStructs() {
        png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
        if (png) info = png_create_info_struct(png);
    }
    ~WriteStructs() { png_destroy_write_struct(&png, &info); }
};

}  // namespace

void writePng(const std::string& path, const std::string& tmp, int width, int height,
              const uint8_t* rgba, ThreadPool* pool) {
    std::unique_ptr<FILE, FileCloser> file(std::fopen(tmp.c_str(), "wb"));
    if (!file) fail(path, std::string("cannot write image: ") + std::strerror(errno));
    WriteStructs s;
    if (!s.info) fail(path, "cannot write image: out of memory");
    std::vector<Strip> strips = stripsOf(width, height);
    if (!strips.empty()) {
        std::optional<ThreadPool> ownPool;
        if (!pool)
            pool = &ownPool.emplace(static_cast<unsigned>(std::min<size_t>(
                strips.size(), std::max(1u, std::thread::hardware_concurrency()))));
        pool->parallelFor(strips.size(), [&](size_t i, unsigned) {
            deflateStrip(strips[i], width, rgba, i + 1 == strips.size());
        });
        for (const Strip& strip : strips)
            if (strip.failed) fail(path, "cannot write image: zlib failed (out of memory?)");
        joinStrips(strips);
        if (!encodeStrips(s.png, s.info, file.get(), width, height, strips))
            fail(path, std::string("cannot write image: ") + s.error.text);
    } else {
        std::vector<png_bytep> rows(static_cast<size_t>(height));
        for (int y = 0; y < height; ++y)
            rows[y] = const_cast<png_bytep>(rgba + static_cast<size_t>(y) * width * 4);
        if (!encode(s.png, s.info, file.get(), width, height, rows.data()))
            fail(path, std::string("cannot write image: ") + s.error.text);
    }
    if (std::fflush(file.get()) != 0 || std::ferror(file.get()))
        fail(path, std::string("cannot write image: ") + std::strerror(errno));
    if (std::fclose(file.release()) != 0)
        fail(path, std::string("cannot write image: ") + std::strerror(errno));
}

}  // namespace toonkit
