// SPDX-License-Identifier: MIT
// Lighting that changes between the fragments of a scene: the colour-temperature tint, the spread
// of the per-fragment draws, and fragments and datasets rendered under it (same geometry, other
// colours).
#include "gmf/data/synth/lighting.hpp"

#include <gtest/gtest.h>

#include "file_bytes.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/data/synth/trajectory.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace fs = std::filesystem;
namespace synth = gmf::data::synth;

using gmf::test::slurp;

namespace {

double luminance(const Eigen::Vector3f& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

Eigen::Vector3d mean_rgb(const gmf::ColorImage& im) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < im.data.size(); i += 3)
        s += Eigen::Vector3d(im.data[i], im.data[i + 1], im.data[i + 2]);
    return s / double(im.data.size() / 3);
}

double sd(const std::vector<double>& v) {
    double m = 0, m2 = 0;
    for (double x : v) m += x;
    m /= v.size();
    for (double x : v) m2 += (x - m) * (x - m);
    return std::sqrt(m2 / (v.size() - 1));
}

}  // namespace

TEST(Lighting, BlackbodyTintIsNeutralAtDaylightWarmUnderTungstenAndKeepsLuminance) {
    const Eigen::Vector3f day = synth::blackbody_tint(6500);
    EXPECT_NEAR(day[0], 1.0, 1e-6);
    EXPECT_NEAR(day[1], 1.0, 1e-6);
    EXPECT_NEAR(day[2], 1.0, 1e-6);
    const Eigen::Vector3f warm = synth::blackbody_tint(2700), cold = synth::blackbody_tint(10000);
    EXPECT_NEAR(luminance(warm), 1.0, 1e-5);
    EXPECT_NEAR(luminance(cold), 1.0, 1e-5);
    // Tungsten through a half-corrected white balance: clearly orange, not a pure red.
    EXPECT_GT(warm[0] / warm[2], 1.8);
    EXPECT_LT(warm[0] / warm[2], 3.5);
    EXPECT_GT(warm[0], warm[1]);
    EXPECT_GT(warm[1], warm[2]);
    EXPECT_GT(cold[2], cold[0]);  // above daylight: bluish
}

TEST(Lighting, PerFragmentDrawsSpreadAsConfigured) {
    synth::LightingChangeOptions o;
    synth::Lighting base;
    base.position = {2.0, 3.0, 2.6};
    std::vector<double> kelvin, log_intensity, dx, dz, log_exposure;
    for (int k = 0; k < 3000; ++k) {
        gmf::Rng rng = gmf::Rng(7).fork(k);
        const synth::Lighting l = synth::vary_lighting(base, o, rng);
        kelvin.push_back(l.kelvin);
        log_intensity.push_back(std::log(l.intensity));
        dx.push_back(l.position.x() - base.position.x());
        dz.push_back(l.position.z() - base.position.z());
        log_exposure.push_back(std::log(l.exposure));
        EXPECT_NEAR(luminance(l.colour), 1.0, 1e-5);
    }
    EXPECT_GE(*std::min_element(kelvin.begin(), kelvin.end()), o.kelvin_min);
    EXPECT_LE(*std::max_element(kelvin.begin(), kelvin.end()), o.kelvin_max);
    EXPECT_NEAR(sd(kelvin), (o.kelvin_max - o.kelvin_min) / std::sqrt(12.0), 50.0);  // uniform
    EXPECT_NEAR(sd(log_intensity), o.intensity_sigma, 0.02);
    EXPECT_NEAR(sd(dx), o.shift_m, 0.03);
    EXPECT_EQ(sd(dz), 0.0);  // the light keeps its height under the ceiling
    EXPECT_NEAR(sd(log_exposure), o.exposure_sigma, 0.01);

    o.kelvin_max = 2000;  // below kelvin_min
    EXPECT_THROW(o.validate(), gmf::InvalidArgument);
}

TEST(Lighting, AFragmentUnderAnotherLightHasTheSameCloudAndTintedColours) {
    gmf::Rng scene_rng = gmf::Rng(21).fork(0), path_rng = gmf::Rng(21).fork(1);
    const synth::Scene scene = synth::generate_scene({}, scene_rng);
    const synth::CameraPath path(scene, path_rng);
    synth::FragmentOptions fo;
    fo.frames = 2;
    fo.intrinsics = synth::scaled_kinect_intrinsics(160, 120);
    gmf::Rng r0(5), r1(5), r2(5);
    const synth::Fragment plain = synth::make_fragment(scene, path, 0.3, fo, r0);
    // Both darker than usual, so that no channel clips and the ratios are the tint's.
    synth::Lighting dim = synth::scene_lighting(scene, fo.sensor.ambient);
    dim.exposure = 0.5;
    fo.lighting = dim;
    const synth::Fragment dark = synth::make_fragment(scene, path, 0.3, fo, r1);
    synth::Lighting warm = dim;
    warm.kelvin = 3000;
    warm.colour = synth::blackbody_tint(3000);
    fo.lighting = warm;
    const synth::Fragment lit = synth::make_fragment(scene, path, 0.3, fo, r2);

    // Light changes colours, never depth.
    ASSERT_EQ(plain.cloud.points, lit.cloud.points);
    ASSERT_EQ(dark.cloud.points, lit.cloud.points);
    const Eigen::Vector3d a = mean_rgb(dark.colour), b = mean_rgb(lit.colour);
    // Each channel scales by the tint (the additive noise averages out).
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(b[c] / a[c], warm.colour[c], 0.03 * warm.colour[c]) << "channel " << c;
    EXPECT_GT((b[0] / b[2]) / (a[0] / a[2]), 1.6);  // 3000 K: R/B of the tint is 1.92
    // And exposure scales all of them (the plain image clips a little, hence the tolerance).
    EXPECT_NEAR(mean_rgb(dark.colour).sum() / mean_rgb(plain.colour).sum(), 0.5, 0.05);
}

TEST(Lighting, DatasetWithLightingChangesKeepsPointsAndSpreadsFragmentBrightness) {
    gmf::data::SynthOptions o = gmf::test::small_synth(2, 6, 1, 96, 72, 8, 2);
    const fs::path base = gmf::test::scratch_dir();
    gmf::data::generate_synthetic_dataset(base / "plain", o, false);
    o.lighting_change.enabled = true;
    gmf::data::generate_synthetic_dataset(base / "lit", o, false);
    const nlohmann::json j = nlohmann::json::parse(slurp(base / "lit" / "dataset.json"));
    EXPECT_TRUE(j["options"].contains("lighting_change"));
    std::vector<double> log_ratio, recorded;
    for (const auto& s : j["scenes"]) {
        const fs::path rel =
            fs::path(std::string(s["split"])) / "fragments" / std::string(s["name"]);
        const nlohmann::json rec =
            nlohmann::json::parse(slurp(base / "lit" / rel / "synth_scene.json"));
        ASSERT_EQ(rec["fragment_lighting"].size(), 6u);
        for (int f = 0; f < 6; ++f) {
            const std::string ply = "cloud_bin_" + std::to_string(f) + ".ply";
            const gmf::PointCloud a = gmf::io::read_point_cloud(base / "plain" / rel / ply);
            const gmf::PointCloud b = gmf::io::read_point_cloud(base / "lit" / rel / ply);
            ASSERT_EQ(a.points, b.points);
            double la = 0, lb = 0;
            for (std::size_t i = 0; i < a.size(); ++i) {
                la += a.colors[i].sum();
                lb += b.colors[i].sum();
            }
            log_ratio.push_back(std::log(lb / la));
            recorded.push_back(std::log(double(rec["fragment_lighting"][f]["exposure"])));
        }
    }
    // Exposure alone spreads log brightness by 0.15 and the intensity adds to it; the old
    // per-frame jitter (4%) would give ~0.04 at most.
    EXPECT_GT(sd(log_ratio), 0.1);
    // The recorded exposure explains the brightness: they move together.
    double cov = 0, ma = 0, mb = 0;
    for (std::size_t i = 0; i < log_ratio.size(); ++i) ma += log_ratio[i], mb += recorded[i];
    ma /= log_ratio.size();
    mb /= recorded.size();
    for (std::size_t i = 0; i < log_ratio.size(); ++i)
        cov += (log_ratio[i] - ma) * (recorded[i] - mb);
    cov /= log_ratio.size() - 1;
    EXPECT_GT(cov / (sd(log_ratio) * sd(recorded)), 0.5);
}
