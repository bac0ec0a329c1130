// SPDX-License-Identifier: MIT
// Writes the generated part of the seed corpus: small files made by gmf's own writers (all PLY
// formats and property sets, PCD ascii/binary, KITTI scans, PNG depth/colour) plus PNG and JPEG
// variants that gmf cannot write (palette, tRNS, grey, 16-bit, interlaced, progressive), made with
// libpng/libjpeg directly. Deterministic, so a rerun rewrites identical files.
//   fuzz_make_seeds OUTDIR   ->  OUTDIR/<target>/<seed>
// The hand-written text seeds live in fuzz/corpus/<target>/.
#include <png.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "gmf/io/image.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"
#include "io/jpeg_test_util.hpp"

namespace {

namespace fs = std::filesystem;

void put(const fs::path& dir, const std::string& name, const std::string& bytes) {
    fs::create_directories(dir);
    std::ofstream(dir / name, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

gmf::PointCloud small_cloud(bool colors, bool normals) {
    gmf::PointCloud c;
    const double xyz[3][3] = {{0.5, -1.25, 2.0}, {1e-3, 0.0, 3.5}, {-2.0, 4.0, 0.75}};
    for (int i = 0; i < 3; ++i) {
        c.points.emplace_back(xyz[i][0], xyz[i][1], xyz[i][2]);
        if (colors) c.colors.emplace_back(i / 2.0, 1.0, 51.0 / 255.0);
        if (normals) c.normals.emplace_back(0.0, i == 1 ? 1.0 : 0.0, i == 1 ? 0.0 : 1.0);
    }
    return c;
}

// A PNG with libpng's full freedom of colour type, bit depth and interlacing. `rows` holds
// height packed rows of ceil(width * channels * depth / 8) bytes each.
std::string png_bytes(int w, int h, int depth, int type, bool interlace,
                      const std::vector<unsigned char>& rows, int palette = 0, int trns = 0) {
    std::string out;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return {};
    }
    png_set_write_fn(
        png, &out,
        [](png_structp p, png_bytep d, png_size_t n) {
            static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<char*>(d), n);
        },
        nullptr);
    png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), depth, type,
                 interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    std::vector<png_color> pal(std::size_t(palette > 0 ? palette : 1));
    std::vector<png_byte> alpha(std::size_t(trns > 0 ? trns : 1));
    for (int i = 0; i < palette; ++i) {
        pal[i] = {png_byte(40 * i), png_byte(255 - 40 * i), png_byte(7 * i)};
    }
    for (int i = 0; i < trns; ++i) alpha[i] = png_byte(60 * i);
    if (palette > 0) png_set_PLTE(png, info, pal.data(), palette);
    if (trns > 0) png_set_tRNS(png, info, alpha.data(), trns, nullptr);
    png_write_info(png, info);
    const std::size_t stride = rows.size() / std::size_t(h);
    std::vector<png_bytep> ptrs(static_cast<std::size_t>(h));
    for (int y = 0; y < h; ++y) ptrs[y] = const_cast<png_bytep>(rows.data() + y * stride);
    png_write_image(png, ptrs.data());
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return out;
}

// A smooth ramp, quality 80.
std::string jpeg_bytes(int w, int h, int components, bool progressive) {
    std::vector<std::uint8_t> pixels(std::size_t(w) * h * components);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w * components; ++x) {
            pixels[std::size_t(y) * w * components + x] = static_cast<std::uint8_t>(x * 16 + y * 8);
        }
    }
    return gmf::test::encode_jpeg(pixels, w, h, components, 80, progressive);
}

std::vector<unsigned char> ramp(std::size_t n) {
    std::vector<unsigned char> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<unsigned char>(i * 37 + 11);
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: fuzz_make_seeds OUTDIR\n";
        return 2;
    }
    const fs::path out = argv[1];
    using gmf::io::PlyFormat;

    const char* const kPlyFormats[] = {"ascii", "le", "be"};
    for (int f = 0; f < 3; ++f) {
        for (int attrs = 0; attrs < 3; ++attrs) {
            const gmf::PointCloud c = small_cloud(attrs >= 1, attrs >= 2);
            for (const bool dbl : {false, true}) {
                put(out / "ply",
                    std::string("gen_") + kPlyFormats[f] + (dbl ? "_double" : "_float") + "_" +
                        std::to_string(attrs) + ".ply",
                    gmf::io::format_ply(c, static_cast<PlyFormat>(f), dbl));
            }
        }
    }
    for (const bool binary : {false, true}) {
        for (int attrs = 0; attrs < 3; ++attrs) {
            put(out / "pcd",
                std::string("gen_") + (binary ? "binary" : "ascii") + "_" + std::to_string(attrs) +
                    ".pcd",
                gmf::io::format_pcd(small_cloud(attrs >= 1, attrs >= 2), binary));
        }
    }

    // KITTI: 3 points of x y z reflectance, and one with a zero point.
    std::string kitti;
    for (float v :
         {12.5f, -3.0f, 1.75f, 0.25f, 40.0f, 2.0f, -1.5f, 0.0f, 0.0f, 0.0f, 0.0f, 0.99f}) {
        kitti.append(reinterpret_cast<const char*>(&v), 4);
    }
    put(out / "kitti_bin", "gen_3_points.bin", kitti);
    put(out / "kitti_bin", "gen_1_point.bin", kitti.substr(0, 16));

    // Images: gmf's own PNGs, then what other writers produce.
    gmf::ColorImage rgb;
    rgb.width = 5;
    rgb.height = 3;
    rgb.data = ramp(5 * 3 * 3);
    put(out / "image", "gen_rgb8.png", gmf::io::encode_png(rgb));
    gmf::DepthImage depth;
    depth.width = 4;
    depth.height = 3;
    for (int i = 0; i < 12; ++i) depth.data.push_back(i == 5 ? 0.0f : 0.25f * float(i));
    put(out / "image", "gen_depth16.png", gmf::io::encode_depth_png(depth));
    put(out / "image", "gen_grey8.png", png_bytes(6, 4, 8, PNG_COLOR_TYPE_GRAY, false, ramp(24)));
    put(out / "image", "gen_grey1.png", png_bytes(9, 2, 1, PNG_COLOR_TYPE_GRAY, false, ramp(4)));
    put(out / "image", "gen_grey_alpha8.png",
        png_bytes(3, 3, 8, PNG_COLOR_TYPE_GRAY_ALPHA, false, ramp(18)));
    put(out / "image", "gen_rgba8.png", png_bytes(3, 2, 8, PNG_COLOR_TYPE_RGBA, false, ramp(24)));
    put(out / "image", "gen_rgb16.png", png_bytes(2, 2, 16, PNG_COLOR_TYPE_RGB, false, ramp(24)));
    put(out / "image", "gen_palette4_trns.png",
        png_bytes(7, 3, 4, PNG_COLOR_TYPE_PALETTE, false, std::vector<unsigned char>(12, 0x21), 4,
                  3));
    put(out / "image", "gen_rgb8_interlaced.png",
        png_bytes(9, 9, 8, PNG_COLOR_TYPE_RGB, true, ramp(9 * 9 * 3)));
    put(out / "image", "gen_depth16_interlaced.png",
        png_bytes(9, 5, 16, PNG_COLOR_TYPE_GRAY, true, ramp(9 * 5 * 2)));
    put(out / "image", "gen_baseline_rgb.jpg", jpeg_bytes(16, 8, 3, false));
    put(out / "image", "gen_progressive_rgb.jpg", jpeg_bytes(8, 16, 3, true));
    put(out / "image", "gen_grey.jpg", jpeg_bytes(8, 8, 1, false));
    return 0;
}
