// SPDX-License-Identifier: MIT
// Per-scene randomisation: the draws cover their ranges around the calibrated defaults, and a
// randomised dataset records what each scene drew and was generated with it (camera height and
// fragment step read back from the written poses), the same bytes whatever the thread count.
#include "gmf/data/synth/randomize.hpp"

#include <gtest/gtest.h>

#include "file_bytes.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/data/synth/photo_library.hpp"
#include "gmf/io/rgbd.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace fs = std::filesystem;
namespace synth = gmf::data::synth;

using gmf::test::slurp;
using gmf::test::tree;

namespace {

struct Spread {
    double min = 1e300, max = -1e300, mean = 0;
    int n = 0;
    void add(double v) {
        min = std::min(min, v);
        max = std::max(max, v);
        mean += (v - mean) / ++n;
    }
};

// Within the range, reaching both ends (to 3% of its width), centred (to 5%).
void expect_covers(const char* name, const Spread& s, double lo, double hi) {
    const double w = hi - lo;
    EXPECT_GE(s.min, lo) << name;
    EXPECT_LE(s.max, hi) << name;
    EXPECT_LT(s.min, lo + 0.03 * w) << name;
    EXPECT_GT(s.max, hi - 0.03 * w) << name;
    EXPECT_NEAR(s.mean, 0.5 * (lo + hi), 0.05 * w) << name;
}

}  // namespace

TEST(Randomize, DrawsCoverTheirRangesAroundTheCalibratedDefaults) {
    const synth::RandomizeOptions o;
    Spread clutter, noise, holes, step, ambient, height, offset, drop, log_intensity;
    std::set<int> groups, mins, maxs;
    int wider = 0;
    const int n = 2000;
    for (int k = 0; k < n; ++k) {
        gmf::Rng rng = gmf::Rng(4).fork(k).fork(3);
        const synth::SceneVariation v = synth::draw_scene_variation(o, rng);
        clutter.add(v.clutter);
        noise.add(v.noise_scale);
        holes.add(v.hole_rate);
        step.add(v.fragment_step_deg);
        ambient.add(v.ambient);
        height.add(v.camera_height);
        offset.add(v.light_offset.x());
        drop.add(v.light_drop);
        log_intensity.add(std::log(v.light_intensity));
        groups.insert(v.repeated_groups);
        mins.insert(v.repeated_min);
        maxs.insert(v.repeated_max);
        ASSERT_GE(v.repeated_max, v.repeated_min);
        ASSERT_LE(v.repeated_max, 8);
        wider += v.fragment_step_deg > 30.0;
    }
    expect_covers("clutter", clutter, 0.4, 1.6);
    expect_covers("noise_scale", noise, 1.5, 3.5);
    expect_covers("hole_rate", holes, 0.5, 4.0);
    expect_covers("fragment_step_deg", step, 24.0, 44.0);
    expect_covers("ambient", ambient, 0.25, 0.65);
    expect_covers("camera_height", height, 1.0, 1.9);
    expect_covers("light_offset", offset, -0.35, 0.35);
    expect_covers("light_drop", drop, 0.05, 0.8);
    expect_covers("log light_intensity", log_intensity, std::log(0.5), std::log(2.0));
    EXPECT_EQ(groups, (std::set<int>{1, 2, 3, 4}));
    EXPECT_EQ(mins, (std::set<int>{2, 3, 4}));
    EXPECT_EQ(*maxs.rbegin(), 8);
    // The calibrated defaults lie inside the ranges; the fragment step leans wider (lower
    // overlap) than its default of 30 degrees in 70% of the scenes.
    const gmf::data::SynthOptions d;
    EXPECT_TRUE(d.scene.clutter > 0.4 && d.scene.clutter < 1.6);
    EXPECT_TRUE(d.sensor.noise_scale > 1.5 && d.sensor.noise_scale < 3.5);
    EXPECT_TRUE(d.sensor.hole_rate > 0.5 && d.sensor.hole_rate < 4.0);
    EXPECT_TRUE(d.sensor.ambient > 0.25 && d.sensor.ambient < 0.65);
    EXPECT_NEAR(double(wider) / n, 0.7, 0.04);
}

TEST(Randomize, InvalidRangesNameTheField) {
    synth::RandomizeOptions o;
    o.clutter = {0.0, 1.0};  // clutter must stay > 0
    try {
        o.validate();
        ADD_FAILURE() << "no error";
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_EQ(std::string(e.what()).rfind("RandomizeOptions.clutter = [0, 1]", 0), 0u)
            << e.what();
    }
    o = {};
    o.fragment_step_deg = {40, 30};
    EXPECT_THROW(o.validate(), gmf::InvalidArgument);
    o = {};
    o.repeated_min = {2, 6};
    o.repeated_extra = {0, 4};  // 6 + 4 > 8
    EXPECT_THROW(o.validate(), gmf::InvalidArgument);
    gmf::data::SynthOptions s;
    s.randomize = true;
    s.randomization.camera_height = {1.0, 3.0};
    EXPECT_THROW(s.validate(), gmf::InvalidArgument);
}

TEST(RandomizedDataset, RecordsWhatEachSceneDrewAndIsGeneratedWithIt) {
    gmf::data::SynthOptions o = gmf::test::small_synth(4, 4, 1, 96, 72, 12, 2);
    o.randomize = true;
    const fs::path base = gmf::test::scratch_dir();
    gmf::data::generate_synthetic_dataset(base / "a", o, false);
    o.threads = 1;
    gmf::data::generate_synthetic_dataset(base / "b", o, false);
    const auto a = tree(base / "a"), b = tree(base / "b");
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [name, bytes] : a) EXPECT_TRUE(bytes == b.at(name)) << name;

    const nlohmann::json j = nlohmann::json::parse(a.at("dataset.json"));
    EXPECT_TRUE(j["options"].contains("randomize"));
    EXPECT_TRUE(j["options"].contains("lighting_change"));  // implied by randomize
    std::set<double> clutters;
    for (const auto& s : j["scenes"]) {
        const fs::path rel =
            fs::path(std::string(s["split"])) / "fragments" / std::string(s["name"]);
        const nlohmann::json rec = nlohmann::json::parse(a.at((rel / "synth_scene.json").string()));
        const nlohmann::json& v = s["variation"];
        EXPECT_EQ(rec["variation"], v);
        clutters.insert(double(v["clutter"]));
        const double h = v["camera_height"], step = double(v["fragment_step_deg"]) * M_PI / 180;
        EXPECT_DOUBLE_EQ(double(rec["camera_height"]), h);
        EXPECT_NEAR(double(rec["light"]["position"][2]),
                    double(rec["ceiling"]) - double(v["light_drop"]), 1e-12);
        EXPECT_NEAR(double(rec["light"]["intensity"]), double(v["light_intensity"]), 1e-12);
        EXPECT_NEAR(double(rec["light"]["ambient"]), double(v["ambient"]), 1e-12);
        ASSERT_EQ(rec["fragment_lighting"].size(), 4u);
        const Eigen::Vector2d c(rec["path_centre"][0], rec["path_centre"][1]);
        std::vector<double> angle;
        for (int f = 0; f < 4; ++f) {
            const Eigen::Matrix4d pose = gmf::io::read_pose(
                base / "a" / rel / ("cloud_bin_" + std::to_string(f) + ".pose.txt"));
            // The path bobs 15 cm about its height.
            EXPECT_NEAR(pose(2, 3), h, 0.15 + 1e-9) << rel << " " << f;
            angle.push_back(std::atan2(pose(1, 3) - c.y(), pose(0, 3) - c.x()));
        }
        // The camera circles the path centre: consecutive fragments are the drawn step apart
        // (either direction).
        for (int f = 0; f + 1 < 4; ++f) {
            const double d = std::remainder(angle[f + 1] - angle[f], 2 * M_PI);
            EXPECT_NEAR(std::abs(d), step, 1e-6) << rel << " " << f;
        }
    }
    EXPECT_EQ(clutters.size(), 4u);  // every scene its own
}

TEST(SynthCli, PhotoTexturesRandomizeAndLightingChangeReachTheDataset) {
    const fs::path out = gmf::test::scratch_dir() / "cli";
    ASSERT_TRUE(fs::is_directory(synth::kDebianPhotoDir))
        << synth::kDebianPhotoDir << " is missing: run scripts/install-deps (mate-backgrounds)";
    const gmf::test::CliRun run = gmf::test::run_gmf(
        "synth", "--out " + out.string() +
                     " --scenes 3 --fragments 2 --frames 1 --width 64 --height 48 --threads 2"
                     " --randomize --photo-textures " +
                     synth::kDebianPhotoDir + " --photo-max-side 200 --quiet");
    ASSERT_EQ(run.code, 0) << run.out;
    const nlohmann::json j = nlohmann::json::parse(slurp(out / "dataset.json"));
    EXPECT_EQ(j["options"]["photo_textures"]["files"].size(), 12u);
    EXPECT_EQ(j["options"]["photo_textures"]["max_side"], 200);
    for (const auto& f : j["options"]["photo_textures"]["files"])
        EXPECT_LE(int(f["used_width"]), 200);
    EXPECT_TRUE(j["options"].contains("randomize"));
    EXPECT_EQ(j["scenes"].size(), 3u);
    for (const auto& s : j["scenes"]) {
        EXPECT_TRUE(s.contains("variation"));
        EXPECT_GT(int(s["photo_materials"]), 0);
    }
    const gmf::test::CliRun bad =
        gmf::test::run_gmf("synth", "--out " + (out.string() + "-bad") +
                                        " --photo-textures /nonexistent/photos --quiet");
    EXPECT_EQ(bad.code, 2) << bad.out;
    EXPECT_NE(bad.out.find("/nonexistent/photos"), std::string::npos) << bad.out;
    EXPECT_FALSE(fs::exists(out.string() + "-bad"));
}
