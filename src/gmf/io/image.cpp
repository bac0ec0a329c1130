// SPDX-License-Identifier: MIT
#include "gmf/io/image.hpp"

// clang-format off
#include <cstdio>   // jpeglib.h needs FILE and size_t declared first
#include <png.h>
#include <jpeglib.h>
// clang-format on

#include <algorithm>
#include <cmath>
#include <cctype>
#include <csetjmp>
#include <cstring>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

namespace {

// Above this a file is refused before allocating: 2^27 pixels (0.4 GB as RGB) is over 400 times a
// 640x480 frame; no sensor this project reads comes close.
constexpr std::uint64_t kMaxPixels = std::uint64_t(1) << 27;

// All state of one libpng/libjpeg call lives here, outside the frame that calls setjmp, so a
// longjmp out of the C library leaves nothing with a destructor half-done (and no local
// variable whose value after longjmp is indeterminate).
struct Codec {
    const unsigned char* in = nullptr;
    std::size_t in_size = 0;
    std::size_t in_pos = 0;
    std::string* out = nullptr;  // encoder output
    bool want_depth = false;     // decode a 16-bit grey PNG as raw values
    int width = 0;
    int height = 0;
    std::vector<unsigned char> pixels;  // RGB8, or big-endian 16-bit grey for depth
    std::vector<unsigned char*> rows;
    char error[256] = {};
    std::jmp_buf jmp;
};

void set_error(Codec* c, const char* msg) {
    if (c->error[0] == '\0') std::snprintf(c->error, sizeof c->error, "%s", msg);
}

// A size check against the compressed size: deflate expands at most ~1032:1, so a header that
// claims more pixels than that is corrupt or hostile.
bool plausible_png_size(const Codec* c, std::uint64_t w, std::uint64_t h, std::uint64_t bpp) {
    if (w == 0 || h == 0 || w * h > kMaxPixels) return false;
    return h * (w * bpp + 1) <= 1032 * std::uint64_t(c->in_size) + 4096;
}

void png_error_fn(png_structp png, png_const_charp msg) {
    auto* c = static_cast<Codec*>(png_get_error_ptr(png));
    set_error(c, msg);
    std::longjmp(c->jmp, 1);
}
void png_warning_fn(png_structp, png_const_charp) {}

void png_read_fn(png_structp png, png_bytep data, png_size_t len) {
    auto* c = static_cast<Codec*>(png_get_io_ptr(png));
    if (len > c->in_size - c->in_pos) png_error(png, "truncated (the file ends inside the image)");
    std::memcpy(data, c->in + c->in_pos, len);
    c->in_pos += len;
}

void png_write_fn(png_structp png, png_bytep data, png_size_t len) {
    static_cast<Codec*>(png_get_io_ptr(png))->out->append(reinterpret_cast<char*>(data), len);
}
void png_flush_fn(png_structp) {}

const char* png_color_name(int t) {
    switch (t) {
        case PNG_COLOR_TYPE_GRAY:
            return "grey";
        case PNG_COLOR_TYPE_GRAY_ALPHA:
            return "grey+alpha";
        case PNG_COLOR_TYPE_RGB:
            return "RGB";
        case PNG_COLOR_TYPE_RGB_ALPHA:
            return "RGBA";
        case PNG_COLOR_TYPE_PALETTE:
            return "palette";
        default:
            return "unknown";
    }
}

// Walks the chunk headers before libpng sees the file: a chunk that declares more bytes than the
// file holds is refused here, so no chunk's buffer is ever larger than the file (libpng
// allocates a chunk's declared length before reading it). Returns false with c->error set.
bool png_chunks_fit(Codec* c) {
    std::size_t pos = 8;  // after the signature
    while (c->in_size - pos >= 8) {
        const unsigned char* h = c->in + pos;
        const std::uint64_t len = (std::uint64_t(h[0]) << 24) | (h[1] << 16) | (h[2] << 8) | h[3];
        const std::size_t rest = c->in_size - pos - 8;
        if (len + 4 > rest) {  // the data and its CRC
            char type[5] = {};
            for (int k = 0; k < 4; ++k)
                type[k] = std::isalpha(h[4 + k]) ? char(h[4 + k]) : '?';
            std::snprintf(c->error, sizeof c->error,
                          "truncated: chunk '%s' declares %llu bytes, "
                          "the file holds %zu after its header",
                          type, static_cast<unsigned long long>(len), rest);
            return false;
        }
        if (std::memcmp(h + 4, "IEND", 4) == 0) break;
        pos += 12 + std::size_t(len);
    }
    return true;
}

// Returns false with c->error set.
bool png_decode(Codec* c) {
    if (!png_chunks_fit(c)) return false;
    png_structp png =
        png_create_read_struct(PNG_LIBPNG_VER_STRING, c, png_error_fn, png_warning_fn);
    if (!png) return set_error(c, "out of memory"), false;
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_read_struct(&png, nullptr, nullptr);
        return set_error(c, "out of memory"), false;
    }
    if (setjmp(c->jmp)) {
        png_destroy_read_struct(&png, &info, nullptr);
        return false;
    }
    png_set_user_limits(png, 1u << 20, 1u << 20);
    // libpng allocates an ancillary chunk's declared length before reading it, and Debian's
    // build sets no cap: a 100-byte file declaring a 1.9 GB sPLT took 2 GB of RSS (found by
    // fuzz_image; docs/fuzzing.md). Besides png_chunks_fit: gmf needs only the chunks that
    // shape the pixels, so the others are skipped as they stream past (no allocation), and
    // what is kept is capped.
    static constexpr png_byte kIgnored[] =
        "bKGD\0cHRM\0eXIf\0gAMA\0hIST\0iCCP\0iTXt\0oFFs\0pCAL\0pHYs\0sBIT\0sCAL\0"
        "sPLT\0sRGB\0tEXt\0tIME\0zTXt";
    png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, nullptr, 0);
    png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, kIgnored,
                                int(sizeof(kIgnored) / 5));
    png_set_chunk_cache_max(png, 64);
    png_set_chunk_malloc_max(png, 8u << 20);  // libpng's own default, unset by Debian
    png_set_read_fn(png, c, png_read_fn);
    png_read_info(png, info);
    const png_uint_32 w = png_get_image_width(png, info);
    const png_uint_32 h = png_get_image_height(png, info);
    const int depth = png_get_bit_depth(png, info);
    const int type = png_get_color_type(png, info);
    std::uint64_t bpp = 3;
    if (c->want_depth) {
        if (depth != 16 || type != PNG_COLOR_TYPE_GRAY) {
            std::snprintf(c->error, sizeof c->error,
                          "expected a 16-bit greyscale depth PNG, got %d-bit %s", depth,
                          png_color_name(type));
            // Not png_longjmp: libpng's own jmp_buf is never set here (errors go through
            // png_error_fn), and png_longjmp without one calls abort().
            std::longjmp(c->jmp, 1);
        }
        bpp = 2;
    } else {
        if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
        if (type == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
        if (depth == 16) png_set_strip_16(png);  // keeps the high byte: v >> 8
        // A palette with a tRNS chunk expands to RGBA, so transparency is stripped too.
        if ((type & PNG_COLOR_MASK_ALPHA) || png_get_valid(png, info, PNG_INFO_tRNS)) {
            png_set_strip_alpha(png);
        }
        if (type == PNG_COLOR_TYPE_GRAY || type == PNG_COLOR_TYPE_GRAY_ALPHA) {
            png_set_gray_to_rgb(png);
        }
    }
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    if (png_get_rowbytes(png, info) != w * bpp) png_error(png, "unexpected row layout");
    if (!plausible_png_size(c, w, h, bpp)) {
        std::snprintf(c->error, sizeof c->error,
                      "header claims %ux%u pixels, more than the file can hold", unsigned(w),
                      unsigned(h));
        std::longjmp(c->jmp, 1);
    }
    c->width = static_cast<int>(w);
    c->height = static_cast<int>(h);
    c->pixels.resize(std::size_t(w) * h * bpp);
    c->rows.resize(h);
    for (png_uint_32 y = 0; y < h; ++y) c->rows[y] = c->pixels.data() + std::size_t(y) * w * bpp;
    png_read_image(png, c->rows.data());
    png_read_end(png, nullptr);
    png_destroy_read_struct(&png, &info, nullptr);
    return true;
}

bool png_encode(Codec* c, bool depth16) {
    png_structp png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, c, png_error_fn, png_warning_fn);
    if (!png) return set_error(c, "out of memory"), false;
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        return set_error(c, "out of memory"), false;
    }
    if (setjmp(c->jmp)) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_set_write_fn(png, c, png_write_fn, png_flush_fn);
    png_set_IHDR(png, info, png_uint_32(c->width), png_uint_32(c->height), depth16 ? 16 : 8,
                 depth16 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_write_image(png, c->rows.data());
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

struct JpegError {
    jpeg_error_mgr mgr;
    Codec* codec;
};

void jpeg_error_exit(j_common_ptr cinfo) {
    auto* err = reinterpret_cast<JpegError*>(cinfo->err);
    char msg[JMSG_LENGTH_MAX];
    (*cinfo->err->format_message)(cinfo, msg);
    set_error(err->codec, msg);
    std::longjmp(err->codec->jmp, 1);
}

// libjpeg reports truncated or corrupt data as warnings and goes on with grey blocks; that would
// be a silently wrong image, so warnings are errors here. Trace messages (level > 0) are ignored.
void jpeg_emit_message(j_common_ptr cinfo, int level) {
    if (level < 0) jpeg_error_exit(cinfo);
}

bool jpeg_decode(Codec* c) {
    jpeg_decompress_struct cinfo;
    JpegError err;
    cinfo.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = jpeg_error_exit;
    err.mgr.emit_message = jpeg_emit_message;
    err.codec = c;
    if (setjmp(c->jmp)) {
        jpeg_destroy_decompress(&cinfo);
        return false;
    }
    jpeg_create_decompress(&cinfo);
    jpeg_mem_src(&cinfo, c->in, static_cast<unsigned long>(c->in_size));
    jpeg_read_header(&cinfo, TRUE);
    if (cinfo.jpeg_color_space != JCS_GRAYSCALE && cinfo.jpeg_color_space != JCS_YCbCr &&
        cinfo.jpeg_color_space != JCS_RGB) {
        set_error(c, "unsupported JPEG colour space (CMYK/YCCK)");
        jpeg_destroy_decompress(&cinfo);
        return false;
    }
    cinfo.out_color_space = JCS_RGB;
    if (std::uint64_t(cinfo.image_width) * cinfo.image_height > kMaxPixels) {
        set_error(c, "image too large");
        jpeg_destroy_decompress(&cinfo);
        return false;
    }
    jpeg_start_decompress(&cinfo);
    c->width = static_cast<int>(cinfo.output_width);
    c->height = static_cast<int>(cinfo.output_height);
    const std::size_t stride = std::size_t(cinfo.output_width) * 3;
    // Rows are added as they decode: a few bytes of header can claim kMaxPixels, and libjpeg
    // notices the missing data only at the first row. Reserving what the input plausibly holds
    // keeps an ordinary image to one allocation.
    c->pixels.reserve(std::min<std::size_t>(stride * cinfo.output_height, 64 * c->in_size));
    while (cinfo.output_scanline < cinfo.output_height) {
        c->pixels.resize(stride * (std::size_t(cinfo.output_scanline) + 1));
        JSAMPROW row = c->pixels.data() + stride * cinfo.output_scanline;
        if (jpeg_read_scanlines(&cinfo, &row, 1) != 1) {
            set_error(c, "decoder made no progress");
            jpeg_destroy_decompress(&cinfo);
            return false;
        }
    }
    jpeg_finish_decompress(&cinfo);
    jpeg_destroy_decompress(&cinfo);
    return true;
}

void check_scale(double depth_scale, const std::string& name) {
    if (!(depth_scale > 0.0 && std::isfinite(depth_scale))) {
        throw InvalidArgument(name + ": depth_scale " + detail::format_double(depth_scale) +
                              " must be finite and > 0");
    }
}

}  // namespace

ColorImage decode_color_image(std::string_view bytes, const std::string& name) {
    static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    Codec c;
    c.in = reinterpret_cast<const unsigned char*>(bytes.data());
    c.in_size = bytes.size();
    bool ok = false;
    if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPng, 8) == 0) {
        ok = png_decode(&c);
    } else if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xff &&
               static_cast<unsigned char>(bytes[1]) == 0xd8 &&
               static_cast<unsigned char>(bytes[2]) == 0xff) {
        ok = jpeg_decode(&c);
    } else {
        throw FormatError(name + ": not a PNG or JPEG image (unknown magic bytes)");
    }
    if (!ok) throw FormatError(name + ": cannot decode image: " + c.error);
    ColorImage img;
    img.width = c.width;
    img.height = c.height;
    img.data = std::move(c.pixels);
    return img;
}

ColorImage read_color_image(const std::filesystem::path& path) {
    return decode_color_image(MappedFile(path).bytes(), path.string());
}

ColorImage read_color_view(const std::filesystem::path& path) {
    const MappedFile file(path);
    const std::string_view b = file.bytes();
    // Signature (8), IHDR length and type (8), width and height (8), bit depth, colour type.
    if (b.size() >= 26 && b.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8) &&
        b.substr(12, 4) == "IHDR" && static_cast<unsigned char>(b[24]) == 16 && b[25] == 0) {
        throw InvalidArgument(path.string() +
                              ": a 16-bit single-channel PNG, i.e. a depth image; give the "
                              "camera's colour view (e.g. cloud_bin_0.color.png)");
    }
    return decode_color_image(b, path.string());
}

namespace {

// RGB8 rows (`depth` false) or big-endian 16-bit grey rows (`depth` true), packed, to PNG bytes.
std::string encode_png_rows(const unsigned char* pixels, int width, int height, bool depth,
                            const std::string& name) {
    const std::size_t row_bytes = std::size_t(width) * (depth ? 2 : 3);
    std::string out;
    Codec c;
    c.out = &out;
    c.width = width;
    c.height = height;
    c.rows.resize(height);
    for (int y = 0; y < height; ++y) {
        // libpng's write API takes non-const rows but does not modify them.
        c.rows[y] = const_cast<unsigned char*>(pixels + std::size_t(y) * row_bytes);
    }
    if (!png_encode(&c, depth)) throw IoError(name + ": cannot encode PNG: " + c.error);
    return out;
}

}  // namespace

std::string encode_png(const ColorImage& image, const std::string& name) {
    if (image.width <= 0 || image.height <= 0 ||
        image.data.size() != std::size_t(image.width) * image.height * 3) {
        throw InvalidArgument(name + ": cannot write: colour image " + std::to_string(image.width) +
                              "x" + std::to_string(image.height) + " with " +
                              std::to_string(image.data.size()) + " bytes");
    }
    return encode_png_rows(image.data.data(), image.width, image.height, false, name);
}

void write_png(const std::filesystem::path& path, const ColorImage& image) {
    write_file_atomic(path, encode_png(image, path.string()));
}

DepthImage decode_depth_png(std::string_view bytes, const std::string& name, double depth_scale) {
    check_scale(depth_scale, name);
    static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (bytes.size() < 8 || std::memcmp(bytes.data(), kPng, 8) != 0) {
        throw FormatError(name + ": not a PNG file (depth images must be 16-bit PNG)");
    }
    Codec c;
    c.in = reinterpret_cast<const unsigned char*>(bytes.data());
    c.in_size = bytes.size();
    c.want_depth = true;
    if (!png_decode(&c)) throw FormatError(name + ": cannot read depth PNG: " + c.error);
    DepthImage d;
    d.width = c.width;
    d.height = c.height;
    d.data.resize(std::size_t(c.width) * c.height);
    const double inv = 1.0 / depth_scale;
    for (std::size_t i = 0; i < d.data.size(); ++i) {
        const unsigned v = (unsigned(c.pixels[2 * i]) << 8) | c.pixels[2 * i + 1];
        d.data[i] = static_cast<float>(v * inv);
    }
    return d;
}

DepthImage read_depth_png(const std::filesystem::path& path, double depth_scale) {
    return decode_depth_png(MappedFile(path).bytes(), path.string(), depth_scale);
}

std::string encode_depth_png(const DepthImage& depth, double depth_scale, const std::string& name) {
    check_scale(depth_scale, name);
    if (depth.width <= 0 || depth.height <= 0 ||
        depth.data.size() != std::size_t(depth.width) * depth.height) {
        throw InvalidArgument(name + ": cannot write: depth image " + std::to_string(depth.width) +
                              "x" + std::to_string(depth.height) + " with " +
                              std::to_string(depth.data.size()) + " values");
    }
    std::vector<unsigned char> raw(depth.data.size() * 2);
    for (std::size_t i = 0; i < depth.data.size(); ++i) {
        const double v = std::round(double(depth.data[i]) * depth_scale);
        if (!(v >= 0.0 && v <= 65535.0)) {
            throw InvalidArgument(name + ": cannot write: depth " +
                                  detail::format_float(depth.data[i]) + " m at pixel (" +
                                  std::to_string(i % depth.width) + ", " +
                                  std::to_string(i / depth.width) +
                                  ") is negative, not finite or above 65535 / depth_scale");
        }
        const auto u = static_cast<unsigned>(v);
        raw[2 * i] = static_cast<unsigned char>(u >> 8);  // PNG stores 16-bit samples big-endian
        raw[2 * i + 1] = static_cast<unsigned char>(u & 0xff);
    }
    return encode_png_rows(raw.data(), depth.width, depth.height, true, name);
}

void write_depth_png(const std::filesystem::path& path, const DepthImage& depth,
                     double depth_scale) {
    write_file_atomic(path, encode_depth_png(depth, depth_scale, path.string()));
}

}  // namespace gmf::io
