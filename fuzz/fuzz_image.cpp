// SPDX-License-Identifier: MIT
// decode_color_image (PNG or JPEG) and decode_depth_png on arbitrary bytes: FormatError, or an
// image whose buffer matches its size and which gmf's PNG encoder round-trips exactly. Before
// decoding, the CRCs of a PNG's chunks are recomputed: otherwise nearly every mutation dies at
// libpng's CRC check and the code behind it is never reached.
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"

namespace {

std::uint32_t crc32(const unsigned char* p, std::size_t n) {
    static const std::array<std::uint32_t, 256> table = [] {
        std::array<std::uint32_t, 256> t{};
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
        return t;
    }();
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
    return c ^ 0xffffffffu;
}

// Rewrites the CRC of every complete chunk after the 8-byte signature.
void fix_png_crcs(std::string* png) {
    if (png->size() < 8 || png->compare(1, 3, "PNG") != 0) return;
    auto* b = reinterpret_cast<unsigned char*>(png->data());
    std::size_t pos = 8;
    while (pos + 12 <= png->size()) {
        const std::uint64_t len =
            (std::uint64_t(b[pos]) << 24) | (b[pos + 1] << 16) | (b[pos + 2] << 8) | b[pos + 3];
        if (len > png->size() - pos - 12) return;
        const std::uint32_t c = crc32(b + pos + 4, 4 + len);
        unsigned char* out = b + pos + 8 + len;
        out[0] = static_cast<unsigned char>(c >> 24);
        out[1] = static_cast<unsigned char>(c >> 16);
        out[2] = static_cast<unsigned char>(c >> 8);
        out[3] = static_cast<unsigned char>(c);
        pos += 12 + len;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace gmf::io;
    std::string bytes(gmf::fuzz::as_bytes(data, size));
    fix_png_crcs(&bytes);
    try {
        const gmf::ColorImage img = decode_color_image(bytes, "fuzz.png");
        GMF_FUZZ_CHECK(img.width > 0 && img.height > 0);
        GMF_FUZZ_CHECK(img.data.size() == std::size_t(img.width) * img.height * 3);
        const gmf::ColorImage back = decode_color_image(encode_png(img), "again.png");
        GMF_FUZZ_CHECK(back.width == img.width && back.height == img.height);
        GMF_FUZZ_CHECK(back.data == img.data);
    } catch (const gmf::FormatError&) {
    }
    try {
        const gmf::DepthImage d = decode_depth_png(bytes, "fuzz.depth.png", 1000.0);
        GMF_FUZZ_CHECK(d.width > 0 && d.height > 0);
        GMF_FUZZ_CHECK(d.data.size() == std::size_t(d.width) * d.height);
        for (const float v : d.data) GMF_FUZZ_CHECK(v >= 0.0f && v <= 65.535f);
        const gmf::DepthImage back = decode_depth_png(encode_depth_png(d, 1000.0), "again.png");
        GMF_FUZZ_CHECK(back.width == d.width && back.height == d.height);
        GMF_FUZZ_CHECK(back.data == d.data);
    } catch (const gmf::FormatError&) {
    }
    return 0;
}
