// SPDX-License-Identifier: MIT
// Hand-made PNG files for the image tests: the colour types and bit depths that gmf's writer never
// produces (palette, tRNS, grey, 16-bit RGB), and broken files (bad CRC, lying IHDR). Pixel data
// goes into stored (uncompressed) deflate blocks, so no zlib is needed and the bytes are exactly
// what the test asks for.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace gmf::test {

inline std::uint32_t png_crc32(const std::string& bytes) {
    std::uint32_t c = 0xffffffffu;
    for (const char ch : bytes) {
        c ^= static_cast<unsigned char>(ch);
        for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xffffffffu;
}

inline void png_put_u32(std::string* s, std::uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8)
        s->push_back(static_cast<char>((v >> shift) & 0xff));
}

// length, type, data, CRC over type + data.
inline std::string png_chunk(const std::string& type, const std::string& data) {
    std::string out;
    png_put_u32(&out, static_cast<std::uint32_t>(data.size()));
    out += type + data;
    png_put_u32(&out, png_crc32(type + data));
    return out;
}

// A zlib stream of stored blocks holding `raw` (RFC 1950/1951).
inline std::string zlib_stored(const std::string& raw) {
    std::string out = "\x78\x01";
    std::size_t pos = 0;
    do {
        const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
        const bool last = pos + n == raw.size();
        out.push_back(last ? 1 : 0);
        out.push_back(static_cast<char>(n & 0xff));
        out.push_back(static_cast<char>(n >> 8));
        out.push_back(static_cast<char>(~n & 0xff));
        out.push_back(static_cast<char>((~n >> 8) & 0xff));
        out += raw.substr(pos, n);
        pos += n;
    } while (pos < raw.size());
    std::uint32_t a = 1, b = 0;
    for (const char ch : raw) {
        a = (a + static_cast<unsigned char>(ch)) % 65521;
        b = (b + a) % 65521;
    }
    png_put_u32(&out, (b << 16) | a);
    return out;
}

struct PngSpec {
    std::uint32_t width = 1;
    std::uint32_t height = 1;
    int bit_depth = 8;
    int color_type = 2;             // 0 grey, 2 RGB, 3 palette, 4 grey+alpha, 6 RGBA
    std::vector<std::string> rows;  // packed scanlines without the filter byte
    std::string plte;               // PLTE payload (3 bytes per entry), if any
    std::string trns;               // tRNS payload, if any
    // Chunks written right after IHDR as they are (type, payload): ancillary ones gmf skips.
    std::vector<std::pair<std::string, std::string>> after_ihdr;
};

inline std::string png_ihdr(std::uint32_t w, std::uint32_t h, int depth, int type) {
    std::string ihdr;
    png_put_u32(&ihdr, w);
    png_put_u32(&ihdr, h);
    ihdr.push_back(static_cast<char>(depth));
    ihdr.push_back(static_cast<char>(type));
    ihdr += std::string(3, '\0');  // deflate, adaptive filtering, not interlaced
    return png_chunk("IHDR", ihdr);
}

inline const std::string& png_signature() {
    static const std::string sig("\x89PNG\r\n\x1a\n", 8);
    return sig;
}

inline std::string make_png(const PngSpec& s) {
    std::string raw;
    for (const std::string& row : s.rows) raw += '\0' + row;  // filter type 0 (none)
    std::string out = png_signature() + png_ihdr(s.width, s.height, s.bit_depth, s.color_type);
    for (const auto& [type, data] : s.after_ihdr) out += png_chunk(type, data);
    if (!s.plte.empty()) out += png_chunk("PLTE", s.plte);
    if (!s.trns.empty()) out += png_chunk("tRNS", s.trns);
    out += png_chunk("IDAT", zlib_stored(raw));
    out += png_chunk("IEND", "");
    return out;
}

}  // namespace gmf::test
