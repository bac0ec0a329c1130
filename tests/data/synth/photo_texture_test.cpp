// SPDX-License-Identifier: MIT
// Photographs as surface textures: the library (decoding, downscaling, errors), the mapping of a
// photo onto a plane in metres, and scenes and datasets that wear the Debian photographs
// scripts/install-deps installs (mate-backgrounds).
#include <gtest/gtest.h>

#include "file_bytes.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/data/synth/photo_library.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/texture.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace fs = std::filesystem;
namespace synth = gmf::data::synth;

using gmf::test::slurp;

namespace {

gmf::ColorImage test_image(int w, int h) {
    gmf::ColorImage im;
    im.width = w;
    im.height = h;
    im.data.resize(std::size_t(w) * h * 3);
    for (std::size_t i = 0; i < im.data.size(); ++i)
        im.data[i] = std::uint8_t((i * 37 + (i / 3) * 11) % 251);
    return im;
}

// The photographs every machine gets from scripts/install-deps; a clear failure, not a skip,
// where they are missing (CI runs install-deps through scripts/build).
fs::path debian_photos() {
    const fs::path dir = synth::kDebianPhotoDir;
    EXPECT_TRUE(fs::is_directory(dir))
        << dir << " is missing: run scripts/install-deps (it installs mate-backgrounds)";
    return dir;
}

gmf::data::SynthOptions tiny() {
    return gmf::test::small_synth(3, 3, 1, 128, 96, 5, 2);
}

}  // namespace

TEST(PhotoLibrary, DownscaleBoxAveragesByTheSmallestIntegerFactor) {
    const gmf::ColorImage im = test_image(10, 7);
    EXPECT_EQ(synth::downscale_to_fit(im, 10).data, im.data);      // fits: unchanged
    const gmf::ColorImage small = synth::downscale_to_fit(im, 4);  // factor ceil(10 / 4) = 3
    ASSERT_EQ(small.width, 3);
    ASSERT_EQ(small.height, 2);
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 3; ++x) {
            for (int c = 0; c < 3; ++c) {
                int sum = 0;
                for (int dy = 0; dy < 3; ++dy)
                    for (int dx = 0; dx < 3; ++dx) sum += im.at(3 * x + dx, 3 * y + dy)[c];
                EXPECT_EQ(small.at(x, y)[c], (sum + 4) / 9) << x << "," << y << "," << c;
            }
        }
    }
}

TEST(PhotoLibrary, LoadsTheDebianPhotographsOnceDownscaled) {
    const auto lib = synth::PhotoLibrary::load({debian_photos()});
    ASSERT_EQ(lib->size(), 12u);  // mate-backgrounds 1.26: nature/*.jpg
    for (std::size_t i = 0; i < lib->size(); ++i) {
        const synth::Photo& p = *(*lib)[i];
        EXPECT_GE(std::max(p.source_width, p.source_height), 1280) << p.source;
        // The smallest integer factor: the longest side lands in (max_side / 2, max_side].
        const int longest = std::max(p.image.width, p.image.height);
        EXPECT_LE(longest, 320) << p.source;
        EXPECT_GT(longest, 160) << p.source;
        // A photograph, not a flat colour: its luminance spreads (the flattest, a blurred
        // close-up, has a standard deviation of 0.045; a flat paint has ~0).
        double s = 0, s2 = 0;
        const std::size_t n = std::size_t(p.image.width) * p.image.height;
        for (std::size_t k = 0; k < n; ++k) {
            const std::uint8_t* q = &p.image.data[3 * k];
            const double l = (0.2126 * q[0] + 0.7152 * q[1] + 0.0722 * q[2]) / 255.0;
            s += l;
            s2 += l * l;
        }
        EXPECT_GT(std::sqrt(s2 / n - (s / n) * (s / n)), 0.03) << p.source;
    }
    // Sorted by name whatever the directory order: the first is Aqua.jpg.
    EXPECT_EQ(fs::path((*lib)[0]->source).filename(), "Aqua.jpg");
}

TEST(PhotoLibrary, LoadCachedDecodesOncePerPathsAndSize) {
    const auto a = synth::PhotoLibrary::load_cached({debian_photos()});
    const auto b = synth::PhotoLibrary::load_cached({debian_photos()});
    EXPECT_EQ(a.get(), b.get());  // the same library, not decoded again
    synth::PhotoLibraryOptions small;
    small.max_side = 64;
    const auto c = synth::PhotoLibrary::load_cached({debian_photos()}, small);
    EXPECT_NE(c.get(), a.get());
    ASSERT_EQ(c->size(), 12u);
    EXPECT_LE(std::max((*c)[0]->image.width, (*c)[0]->image.height), 64);
}

TEST(PhotoLibrary, BadPathsAndFilesNameTheFile) {
    const fs::path dir = gmf::test::scratch_dir();
    try {
        synth::PhotoLibrary::load({dir / "nowhere"});
        ADD_FAILURE() << "no error";
    } catch (const gmf::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("nowhere"), std::string::npos) << e.what();
    }
    fs::create_directories(dir / "empty");
    std::ofstream(dir / "empty" / "notes.txt") << "no image here";
    EXPECT_THROW(synth::PhotoLibrary::load({dir / "empty"}), gmf::InvalidArgument);
    std::ofstream(dir / "broken.jpg") << "not a jpeg";
    try {
        synth::PhotoLibrary::load({dir / "broken.jpg"});
        ADD_FAILURE() << "no error";
    } catch (const gmf::FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("broken.jpg"), std::string::npos) << e.what();
    }
    synth::PhotoLibraryOptions o;
    o.max_side = 2;
    EXPECT_THROW(o.validate(), gmf::InvalidArgument);
}

TEST(PhotoTexture, AlbedoIsThePhotoUnderItsScaleOffsetAndRotation) {
    auto photo = std::make_shared<synth::Photo>();
    photo->image = test_image(16, 10);
    synth::Material m;
    m.pattern = synth::Pattern::kPhoto;
    m.photo = photo;
    m.photo_width = 0.8;  // 20 px a metre
    m.offset_u = 0.13;
    m.offset_v = -0.4;
    m.angle = 0.7;
    m.variation = 0.0f;
    m.a = Eigen::Vector3f::Ones();
    const double px_per_m = 16 / 0.8, ca = std::cos(m.angle), sa = std::sin(m.angle);
    double worst = 0;
    for (int repeat = 0; repeat < 2; ++repeat) {  // the photo, then its mirror image beside it
        for (int j = 0; j < 10; ++j) {
            for (int i = 0; i < 16; ++i) {
                // Texel centre (i + 0.5, j + 0.5) in the rotated frame, back to (u, v).
                const double s = m.offset_u + (i + 0.5 + 16 * repeat) / px_per_m;
                const double t = m.offset_v - (j + 0.5) / px_per_m;
                const double u = ca * s - sa * t, v = sa * s + ca * t;
                const Eigen::Vector3f got = synth::albedo(m, u, v);
                const int src_i = repeat ? 15 - i : i;
                for (int c = 0; c < 3; ++c)
                    worst = std::max(
                        worst, std::abs(double(got[c]) - photo->image.at(src_i, j)[c] / 255.0));
            }
        }
    }
    EXPECT_LT(worst, 1e-4);
    // Half-way between two texels: their mean (bilinear).
    const double s = m.offset_u + 1.0 / px_per_m, t = m.offset_v - 0.5 / px_per_m;
    const Eigen::Vector3f mid = synth::albedo(m, ca * s - sa * t, sa * s + ca * t);
    EXPECT_NEAR(mid[0], (photo->image.at(0, 0)[0] + photo->image.at(1, 0)[0]) / 510.0, 1e-4);
}

TEST(PhotoTexture, ScenesWearPhotosOnTheirRolesAndKeepTheirGeometry) {
    const auto lib = synth::PhotoLibrary::load({debian_photos()});
    int photo = 0, total = 0;
    std::map<const synth::Photo*, int> used;
    for (int k = 0; k < 10; ++k) {
        gmf::Rng a = gmf::Rng(11).fork(k), b = a;
        const synth::Scene plain = synth::generate_scene({}, a);
        const synth::Scene with = synth::generate_scene({}, b, lib.get());
        // Photos draw from their own stream: identical geometry and material count.
        ASSERT_EQ(plain.mesh.vertices, with.mesh.vertices);
        ASSERT_EQ(plain.materials.size(), with.materials.size());
        for (std::size_t i = 0; i < with.materials.size(); ++i) {
            const synth::Material& m = with.materials[i];
            ++total;
            if (m.pattern != synth::Pattern::kPhoto) {
                EXPECT_EQ(m.a, plain.materials[i].a);  // everything else keeps its paint
                continue;
            }
            ++photo;
            used[m.photo.get()] += 1;
            EXPECT_GE(m.photo_width, 0.3);
            EXPECT_LE(m.photo_width, 4.0);
        }
    }
    // Per scene ~1/4 of the materials are posters/contents (75% photo) and ~half furniture
    // (30%): about a third of all materials.
    const double share = double(photo) / total;
    EXPECT_GT(share, 0.2) << photo << "/" << total;
    EXPECT_LT(share, 0.5) << photo << "/" << total;
    EXPECT_GE(used.size(), 10u);  // of 12 photos
}

TEST(PhotoTexture, DatasetWithPhotosChangesColoursNotPointsAndRecordsThePhotos) {
    const fs::path base = gmf::test::scratch_dir();
    gmf::data::generate_synthetic_dataset(base / "plain", tiny(), false);
    gmf::data::SynthOptions o = tiny();
    o.photo_textures = {debian_photos()};
    gmf::data::generate_synthetic_dataset(base / "photo", o, false);
    o.threads = 1;
    gmf::data::generate_synthetic_dataset(base / "photo1", o, false);

    const nlohmann::json j = nlohmann::json::parse(slurp(base / "photo" / "dataset.json"));
    ASSERT_EQ(j["options"]["photo_textures"]["files"].size(), 12u);
    EXPECT_EQ(j["options"]["photo_textures"]["max_side"], 320);
    const nlohmann::json plain_j = nlohmann::json::parse(slurp(base / "plain" / "dataset.json"));
    EXPECT_FALSE(plain_j["options"].contains("photo_textures"));
    int photo_materials = 0, changed_colours = 0, points = 0;
    for (const auto& s : j["scenes"]) {
        const std::string scene = s["name"], split = s["split"];
        photo_materials += int(s["photo_materials"]);
        const fs::path rel = fs::path(split) / "fragments" / scene;
        const nlohmann::json rec =
            nlohmann::json::parse(slurp(base / "photo" / rel / "synth_scene.json"));
        EXPECT_EQ(rec["photo_materials"], s["photo_materials"]);
        EXPECT_FALSE(fs::exists(base / "plain" / rel / "synth_scene.json"));
        for (int f = 0; f < 3; ++f) {
            const std::string stem = "cloud_bin_" + std::to_string(f);
            const gmf::PointCloud a =
                gmf::io::read_point_cloud(base / "plain" / rel / (stem + ".ply"));
            const gmf::PointCloud b =
                gmf::io::read_point_cloud(base / "photo" / rel / (stem + ".ply"));
            ASSERT_EQ(a.points, b.points) << rel / stem;  // the same depth, hence the same cloud
            for (std::size_t i = 0; i < a.size(); ++i)
                changed_colours += (a.colors[i] - b.colors[i]).norm() > 0.02;
            points += int(a.size());
            // Whatever the thread count, the same bytes.
            EXPECT_EQ(slurp(base / "photo" / rel / (stem + ".color.png")),
                      slurp(base / "photo1" / rel / (stem + ".color.png")));
        }
    }
    EXPECT_GE(photo_materials, 30);  // ~100 materials a scene, a third of them photos
    // Photos sit on posters, furniture and some walls and floors: a real share of what a
    // fragment sees changes colour, and most of it does not.
    EXPECT_GT(double(changed_colours) / points, 0.05) << changed_colours << "/" << points;
    EXPECT_LT(double(changed_colours) / points, 0.9) << changed_colours << "/" << points;
}
