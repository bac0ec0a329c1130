// SPDX-License-Identifier: MIT
#include "gmf/io/image.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/io/atomic_file.hpp"
#include "io/io_test_util.hpp"
#include "io/jpeg_test_util.hpp"
#include "io/png_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::make_png;
using gmf::test::PngSpec;
using gmf::test::throws_with;

ColorImage noise_image(int w, int h, std::uint64_t seed) {
    Rng rng(seed);
    ColorImage img;
    img.width = w;
    img.height = h;
    img.data.resize(std::size_t(w) * h * 3);
    for (auto& b : img.data) b = static_cast<std::uint8_t>(rng.index(256));
    return img;
}

// A smooth RGB test pattern (JPEG is lossy; smooth content keeps its error small).
std::vector<std::uint8_t> smooth_rgb(int w, int h) {
    std::vector<std::uint8_t> px(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = &px[(std::size_t(y) * w + x) * 3];
            p[0] = static_cast<std::uint8_t>(40 + 3 * x);
            p[1] = static_cast<std::uint8_t>(200 - 4 * y);
            p[2] = static_cast<std::uint8_t>(100 + 50 * std::sin(0.1 * (x + y)));
        }
    }
    return px;
}

TEST(ColorPng, WriteReadRoundTripIsExact) {
    const ColorImage img = noise_image(37, 23, 11);
    const auto path = gmf::test::scratch_dir() / "noise.png";
    write_png(path, img);
    const ColorImage back = read_color_image(path);
    EXPECT_EQ(back.width, 37);
    EXPECT_EQ(back.height, 23);
    EXPECT_EQ(back.data, img.data);
    // 1x1 works too, and the in-memory pair agrees with the file pair.
    const ColorImage one = noise_image(1, 1, 3);
    EXPECT_EQ(decode_color_image(encode_png(one), "one.png").data, one.data);
}

TEST(ColorPng, RealToolboxFrameMatchesIndependentDecode) {
    const auto path = gmf::test::real_data(
        "3dmatch_rgbd_7scenes_redkitchen/rgbd-frames-png-3dmatch-toolbox/frame-000008.color.png");
    GMF_REQUIRE_DATA(path);
    const ColorImage img = read_color_image(path);
    ASSERT_EQ(img.width, 640);
    ASSERT_EQ(img.height, 480);
    // Reference values from a separate inflate + unfilter decoder written for this check.
    std::uint64_t sum[3] = {0, 0, 0};
    for (std::size_t i = 0; i < img.data.size(); ++i) sum[i % 3] += img.data[i];
    EXPECT_EQ(sum[0], 38938062u);
    EXPECT_EQ(sum[1], 32905356u);
    EXPECT_EQ(sum[2], 32133199u);
    EXPECT_EQ(std::vector<int>(img.at(0, 0), img.at(0, 0) + 3), (std::vector<int>{89, 84, 88}));
    EXPECT_EQ(std::vector<int>(img.at(320, 240), img.at(320, 240) + 3),
              (std::vector<int>{238, 215, 174}));
    EXPECT_EQ(std::vector<int>(img.at(639, 479), img.at(639, 479) + 3),
              (std::vector<int>{38, 33, 35}));
}

TEST(ColorPng, OtherColourTypesBecomeRgb8) {
    const auto rgb_of = [](const std::string& png) {
        const ColorImage img = decode_color_image(png, "t.png");
        return std::vector<int>(img.data.begin(), img.data.end());
    };
    PngSpec grey;
    grey.width = 3;
    grey.color_type = 0;
    grey.rows = {std::string("\x00\x7f\xff", 3)};
    EXPECT_EQ(rgb_of(make_png(grey)), (std::vector<int>{0, 0, 0, 127, 127, 127, 255, 255, 255}));

    PngSpec grey1 = grey;  // 1 bit per pixel: 0 -> 0, 1 -> 255
    grey1.bit_depth = 1;
    grey1.rows = {std::string(1, '\xa0')};  // 1 0 1
    EXPECT_EQ(rgb_of(make_png(grey1)), (std::vector<int>{255, 255, 255, 0, 0, 0, 255, 255, 255}));

    PngSpec grey16 = grey;  // 16-bit channels keep the high byte
    grey16.width = 2;
    grey16.bit_depth = 16;
    grey16.rows = {std::string("\x12\x34\xab\xcd", 4)};
    EXPECT_EQ(rgb_of(make_png(grey16)), (std::vector<int>{0x12, 0x12, 0x12, 0xab, 0xab, 0xab}));

    PngSpec ga;  // grey + alpha: alpha dropped
    ga.width = 2;
    ga.color_type = 4;
    ga.rows = {std::string("\x10\x00\x20\xff", 4)};
    EXPECT_EQ(rgb_of(make_png(ga)), (std::vector<int>{16, 16, 16, 32, 32, 32}));

    PngSpec rgba;
    rgba.width = 2;
    rgba.color_type = 6;
    rgba.rows = {std::string("\x01\x02\x03\x00\x04\x05\x06\x80", 8)};
    EXPECT_EQ(rgb_of(make_png(rgba)), (std::vector<int>{1, 2, 3, 4, 5, 6}));

    PngSpec rgb16;
    rgb16.color_type = 2;
    rgb16.bit_depth = 16;
    rgb16.rows = {std::string("\xfe\x01\x80\xff\x00\x10", 6)};
    EXPECT_EQ(rgb_of(make_png(rgb16)), (std::vector<int>{0xfe, 0x80, 0x00}));

    PngSpec pal;
    pal.width = 3;
    pal.color_type = 3;
    pal.plte = std::string("\x0a\x0b\x0c\x14\x15\x16", 6);
    pal.rows = {std::string("\x01\x00\x01", 3)};
    EXPECT_EQ(rgb_of(make_png(pal)), (std::vector<int>{20, 21, 22, 10, 11, 12, 20, 21, 22}));
    // A transparent palette entry (tRNS) expands to RGBA inside libpng; the result must still be
    // RGB, not a "row layout" error.
    pal.trns = std::string("\x00\x80", 2);
    EXPECT_EQ(rgb_of(make_png(pal)), (std::vector<int>{20, 21, 22, 10, 11, 12, 20, 21, 22}));
}

// Ancillary chunks that do not shape the pixels are skipped unread, whatever they hold: a
// 6 MB text chunk, a corrupt ICC profile, a suggested palette with a broken entry size.
TEST(ColorPng, AncillaryChunksAreSkippedUnread) {
    PngSpec s;
    s.width = 2;
    s.rows = {std::string("\x01\x02\x03\x04\x05\x06", 6)};
    s.after_ihdr = {{"tEXt", "Comment" + std::string(1, '\0') + std::string(6u << 20, 'x')},
                    {"iCCP", std::string("p\0\0garbage-not-zlib", 20)},
                    {"sPLT", std::string("s\0\x10\x01\x02", 5)},
                    {"zTXt", std::string("k\0\0\xff\xff", 5)}};
    const ColorImage img = decode_color_image(make_png(s), "anc.png");
    EXPECT_EQ(std::vector<int>(img.data.begin(), img.data.end()),
              (std::vector<int>{1, 2, 3, 4, 5, 6}));
}

TEST(ColorJpeg, SyntheticRgbAndGreyWithinJpegError) {
    const int w = 48, h = 32;
    const std::vector<std::uint8_t> px = smooth_rgb(w, h);
    for (const bool progressive : {false, true}) {
        const ColorImage img =
            decode_color_image(test::encode_jpeg(px, w, h, 3, 95, progressive), "s.jpg");
        ASSERT_EQ(img.width, w);
        ASSERT_EQ(img.height, h);
        ASSERT_EQ(img.data.size(), px.size());
        double max_err = 0, sum_err = 0;
        for (std::size_t i = 0; i < px.size(); ++i) {
            const double e = std::abs(double(img.data[i]) - double(px[i]));
            max_err = std::max(max_err, e);
            sum_err += e;
        }
        EXPECT_LE(max_err, 12.0) << "progressive " << progressive;
        EXPECT_LE(sum_err / double(px.size()), 2.0) << "progressive " << progressive;
    }
    // Grey JPEG: R = G = B = the grey value.
    std::vector<std::uint8_t> grey(std::size_t(w) * h);
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>(60 + i % 48);
    const ColorImage g = decode_color_image(test::encode_jpeg(grey, w, h, 1, 95, false), "g.jpg");
    ASSERT_EQ(g.data.size(), grey.size() * 3);
    double max_err = 0;
    for (std::size_t i = 0; i < grey.size(); ++i) {
        ASSERT_EQ(g.data[3 * i], g.data[3 * i + 1]);
        ASSERT_EQ(g.data[3 * i], g.data[3 * i + 2]);
        max_err = std::max(max_err, std::abs(double(g.data[3 * i]) - grey[i]));
    }
    EXPECT_LE(max_err, 12.0);
}

TEST(ColorJpeg, RealRedkitchenFramesDecode) {
    const auto dir = gmf::test::real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames");
    GMF_REQUIRE_DATA(dir);
    for (const char* f : {"frame-000000.color.jpg", "frame-000300.color.jpg"}) {
        const ColorImage img = read_color_image(dir / f);
        ASSERT_EQ(img.width, 640) << f;
        ASSERT_EQ(img.height, 480) << f;
        // A real indoor image: neither blank nor saturated, all three channels used.
        double mean[3] = {0, 0, 0};
        for (std::size_t i = 0; i < img.data.size(); ++i) mean[i % 3] += img.data[i];
        for (double& m : mean) {
            m /= 640.0 * 480.0;
            EXPECT_GT(m, 30.0) << f;
            EXPECT_LT(m, 220.0) << f;
        }
    }
    // The same bytes cut short: libjpeg would go on with grey blocks; gmf refuses.
    const std::string bytes = read_file(dir / "frame-000000.color.jpg");
    const auto cut = gmf::test::scratch_dir() / "cut.color.jpg";
    write_file_atomic(cut, bytes.substr(0, bytes.size() / 2));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_color_image(cut); },
                                          {"cut.color.jpg", "cannot decode image"})));
}

// The input fuzz_image found (fuzz/corpus/image/sixteen-bit-grey-huge-splt.png, its CRCs
// recomputed as the fuzzer does): 9 x 5 16-bit grey, interlaced, then an sPLT chunk declaring
// 0x714b6809 bytes of which the file holds 59.
std::string sixteen_bit_grey_with_huge_splt() {
    const char* hex =
        "89504e470d0a1a0a0000000d494844520000000900000005100000000195af7562714b680973504c5445"
        "68d5ff8b9cb32f3f653281fd1338714b68097368d5ff8b9cb32f3f65325b7de1ab145c0e0100bca12197"
        "cfbbc7b30000000049454e44ae426082";
    std::string bytes;
    for (const char* p = hex; p[0] && p[1]; p += 2)
        bytes.push_back(static_cast<char>(std::stoi(std::string(p, 2), nullptr, 16)));
    return bytes;
}

// A colour view reads as read_color_image does; a depth PNG given as one is refused.
TEST(ColorView, ReadsColourAndRefusesADepthMap) {
    const auto dir = gmf::test::scratch_dir();
    const ColorImage rgb = noise_image(8, 6, 3);
    write_png(dir / "c.png", rgb);
    EXPECT_EQ(read_color_view(dir / "c.png").data, read_color_image(dir / "c.png").data);
    DepthImage depth;
    depth.width = 4;
    depth.height = 3;
    depth.data.assign(12, 1.5f);
    write_depth_png(dir / "d.png", depth);
    EXPECT_TRUE(throws_with<InvalidArgument>([&] { read_color_view(dir / "d.png"); },
                                             {"d.png", "16-bit single-channel PNG",
                                              "depth image"}));
}

TEST(ColorImageErrors, CorruptTruncatedAndHostileFilesNameTheFile) {
    const auto dir = gmf::test::scratch_dir();
    const std::string png = encode_png(noise_image(64, 64, 5));
    struct Case {
        std::string file;
        std::string bytes;
        std::vector<std::string> parts;
    };
    std::string bad_crc = png;
    bad_crc[png.size() / 2] = static_cast<char>(bad_crc[png.size() / 2] ^ 0x55);  // inside IDAT
    const std::string jpeg = test::encode_jpeg(smooth_rgb(32, 32), 32, 32, 3, 90, false);
    std::string huge = gmf::test::png_signature() + gmf::test::png_ihdr(60000, 60000, 8, 2);
    huge += gmf::test::png_chunk("IDAT", gmf::test::zlib_stored(std::string(100, '\0')));
    const std::vector<Case> cases = {
        {"truncated.png", png.substr(0, png.size() / 2), {"truncated.png", "truncated"}},
        {"crc.png", bad_crc, {"crc.png", "cannot decode image"}},
        {"magic_only.png", png.substr(0, 8), {"magic_only.png", "cannot decode image"}},
        {"cut.jpg", jpeg.substr(0, jpeg.size() - 40), {"cut.jpg", "cannot decode image"}},
        {"header_only.jpg", jpeg.substr(0, 3), {"header_only.jpg", "cannot decode image"}},
        {"text.png", "P6\n2 2\n255\n", {"text.png", "not a PNG or JPEG"}},
        {"empty.png", "", {"empty.png", "not a PNG or JPEG"}},
        // 3.6e9 pixels announced by a 100-byte file: refused before allocating.
        {"huge.png", huge, {"huge.png", "60000x60000", "more than the file can hold"}},
        // fuzz_image's find: a 100-byte file whose sPLT chunk declares 1.9 GB. libpng
        // allocated the declared length (2 GB of RSS) before finding the file too short.
        {"splt.png", sixteen_bit_grey_with_huge_splt(),
         {"splt.png",
          "truncated: chunk 'sPLT' declares 1900767241 bytes, the file holds 59 after its header"}},
        // Beyond libpng's user limit of 2^20 per side.
        {"wide.png",
         gmf::test::png_signature() + gmf::test::png_ihdr(2000000, 1, 8, 2),
         {"wide.png", "cannot decode image"}},
    };
    for (const Case& c : cases) {
        write_file_atomic(dir / c.file, c.bytes);
        EXPECT_TRUE(throws_with<FormatError>([&] { read_color_image(dir / c.file); }, c.parts))
            << c.file;
    }
    EXPECT_TRUE((throws_with<IoError>([&] { read_color_image(dir / "none.png"); },
                                      {"none.png", "cannot open"})));
    ColorImage wrong = noise_image(4, 4, 1);
    wrong.data.pop_back();
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_png(dir / "w.png", wrong); },
                                              {"w.png", "4x4 with 47 bytes"})));
    EXPECT_FALSE(std::filesystem::exists(dir / "w.png"));
}

TEST(DepthPng, RoundTripWithConfigurableScaleAndZeroInvalid) {
    DepthImage d;
    d.width = 4;
    d.height = 3;
    d.data = {0.0f, 0.001f, 0.5f, 1.234f, 2.0f, 0.0f, 3.3f, 10.0f, 65.535f, 0.25f, 0.75f, 4.096f};
    const auto dir = gmf::test::scratch_dir();
    write_depth_png(dir / "d.png", d);  // millimetres
    const DepthImage back = read_depth_png(dir / "d.png");
    ASSERT_EQ(back.width, 4);
    ASSERT_EQ(back.height, 3);
    for (std::size_t i = 0; i < d.data.size(); ++i) {
        const double mm = std::round(double(d.data[i]) * 1000.0);
        EXPECT_FLOAT_EQ(back.data[i], static_cast<float>(mm / 1000.0)) << i;
    }
    EXPECT_EQ(back.data[0], 0.0f);
    // The same file read at another scale: stored value / scale.
    const DepthImage tum = read_depth_png(dir / "d.png", 5000.0);
    EXPECT_EQ(tum.data[0], 0.0f);  // 0 stays invalid at any scale
    EXPECT_EQ(tum.data[5], 0.0f);
    EXPECT_FLOAT_EQ(tum.data[3], 1234.0f / 5000.0f);
    EXPECT_FLOAT_EQ(tum.data[8], 65535.0f / 5000.0f);

    // Written at scale 5000 (TUM): 0.5 m is stored as 2500 and reads back as 0.5 at 5000, as 2.5
    // at 1000.
    d.data[8] = 13.1f;  // 65500 at scale 5000
    write_depth_png(dir / "tum.png", d, 5000.0);
    EXPECT_EQ(read_depth_png(dir / "tum.png", 5000.0).data[2], 0.5f);
    EXPECT_EQ(read_depth_png(dir / "tum.png", 1000.0).data[2], 2.5f);
    EXPECT_FLOAT_EQ(read_depth_png(dir / "tum.png", 5000.0).data[8], 13.1f);
    d.data[8] = 13.2f;  // 66000: does not fit 16 bits
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_depth_png(dir / "big.png", d, 5000.0); },
                                              {"big.png", "pixel (0, 2)", "above 65535"})));
}

TEST(DepthPng, RealFrameZeroMatchesIndependentDecode) {
    const auto path =
        gmf::test::real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames/frame-000000.depth.png");
    GMF_REQUIRE_DATA(path);
    const DepthImage d = read_depth_png(path);  // millimetres (SOURCES.md)
    ASSERT_EQ(d.width, 640);
    ASSERT_EQ(d.height, 480);
    // Reference values from a separate inflate + unfilter decoder of the same file.
    std::size_t zeros = 0;
    double sum = 0, lo = 1e9, hi = 0;
    for (const float v : d.data) {
        if (v == 0.0f) {
            ++zeros;
            continue;
        }
        sum += v;
        lo = std::min(lo, double(v));
        hi = std::max(hi, double(v));
    }
    EXPECT_EQ(zeros, 33257u);
    EXPECT_FLOAT_EQ(float(lo), 0.801f);
    EXPECT_FLOAT_EQ(float(hi), 3.493f);
    EXPECT_NEAR(sum, 526822.367, 0.1);
    EXPECT_FLOAT_EQ(d.at(320, 240), 1.382f);
    EXPECT_FLOAT_EQ(d.at(200, 100), 2.905f);
    EXPECT_EQ(d.at(0, 0), 0.0f);
    EXPECT_FLOAT_EQ(read_depth_png(path, 5000.0).at(320, 240), 1382.0f / 5000.0f);
}

TEST(DepthPng, WrongKindsOfFilesAndScales) {
    const auto dir = gmf::test::scratch_dir();
    PngSpec grey8;
    grey8.width = 2;
    grey8.color_type = 0;
    grey8.rows = {std::string("\x01\x02", 2)};
    write_file_atomic(dir / "eight_bit.png", make_png(grey8));
    // An 8-bit depth map has lost its range: a FormatError, not a crash inside libpng.
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { read_depth_png(dir / "eight_bit.png"); },
        {"eight_bit.png", "expected a 16-bit greyscale depth PNG, got 8-bit grey"})));
    PngSpec rgb16;
    rgb16.bit_depth = 16;
    rgb16.rows = {std::string(6, '\x01')};
    EXPECT_TRUE((throws_with<FormatError>([&] { decode_depth_png(make_png(rgb16), "c.png"); },
                                          {"c.png", "got 16-bit RGB"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] {
            decode_depth_png(test::encode_jpeg(std::vector<std::uint8_t>(64, 9), 8, 8, 1, 90, false),
                             "d.jpg");
        },
        {"d.jpg", "not a PNG file"})));
    PngSpec depth;
    depth.width = 2;
    depth.height = 2;
    depth.bit_depth = 16;
    depth.color_type = 0;
    depth.rows = {std::string("\x03\xe8\x00\x00", 4), std::string("\xff\xff\x00\x01", 4)};
    const std::string good = make_png(depth);
    const DepthImage d = decode_depth_png(good, "ok.png");
    ASSERT_EQ(d.data.size(), 4u);
    EXPECT_FLOAT_EQ(d.data[0], 1.0f);
    EXPECT_EQ(d.data[1], 0.0f);
    EXPECT_FLOAT_EQ(d.data[2], 65.535f);
    EXPECT_FLOAT_EQ(d.data[3], 0.001f);
    write_file_atomic(dir / "cut.depth.png", good.substr(0, good.size() - 20));
    EXPECT_TRUE((throws_with<FormatError>([&] { read_depth_png(dir / "cut.depth.png"); },
                                          {"cut.depth.png", "cannot read depth PNG"})));
    for (const double bad : {0.0, -1000.0, std::nan("")}) {
        EXPECT_TRUE((throws_with<InvalidArgument>([&] { decode_depth_png(good, "s.png", bad); },
                                                  {"s.png", "depth_scale"})));
    }
    DepthImage neg = d;
    neg.data[1] = -0.5f;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_depth_png(dir / "neg.png", neg); },
                                              {"neg.png", "pixel (1, 0)", "negative"})));
    neg.data[1] = std::nanf("");
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_depth_png(dir / "nan.png", neg); },
                                              {"nan.png", "pixel (1, 0)"})));
    EXPECT_TRUE((
        throws_with<IoError>([&] { read_depth_png(dir / "none.depth.png"); }, {"none.depth.png"})));
}

}  // namespace
}  // namespace gmf::io
