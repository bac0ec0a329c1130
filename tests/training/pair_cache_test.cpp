// SPDX-License-Identifier: MIT
#include "gmf/training/pair_cache.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "gmf/core/error.hpp"
#include "gmf/data/datasets/descriptor_cache.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;

TEST(PairCache, MatchesLikeEvaluateAndIsReadBackFromTheCache) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train"});
    const data::FragmentDataset ds(dir / "data" / "train");
    ASSERT_EQ(ds.pairs().size(), 1u);
    PrepareOptions o;
    o.cache_dir = dir / "cache";
    o.progress = false;

    const PreparedPairs first = prepare_pairs(ds, o);
    EXPECT_EQ(first.computed, 1u);
    EXPECT_EQ(first.loaded, 0u);
    ASSERT_EQ(first.pairs.size(), 1u);
    const Correspondences& c = first.pairs[0].correspondences;
    // The recipe of `gmf evaluate`: FPFH keypoints, NN matching on all of them.
    const auto& p = ds.pairs()[0];
    const Correspondences ref = pipeline::match_keypoints(
        geometry::fpfh_keypoints(io::read_point_cloud(p.src_cloud)),
        geometry::fpfh_keypoints(io::read_point_cloud(p.tgt_cloud)), pipeline::RegisterOptions());
    ASSERT_EQ(c.size(), ref.size());
    EXPECT_GT(c.size(), 100u);
    EXPECT_EQ(c.src, ref.src);
    EXPECT_EQ(c.tgt, ref.tgt);
    EXPECT_EQ(c.src_index, ref.src_index);
    EXPECT_TRUE(first.pairs[0].T_gt.isApprox(p.T_gt));

    const PreparedPairs second = prepare_pairs(ds, o);
    EXPECT_EQ(second.computed, 0u);
    EXPECT_EQ(second.loaded, 1u);
    EXPECT_EQ(second.pairs[0].correspondences.src, c.src);
    EXPECT_EQ(second.pairs[0].correspondences.tgt, c.tgt);
    EXPECT_EQ(second.cache_folder, first.cache_folder);

    // Other FPFH settings are another cache; a rewritten cloud is matched again.
    PrepareOptions other = o;
    other.fpfh.feature_radius = 0.3;
    EXPECT_NE(prepare_pairs(ds, other).cache_folder, first.cache_folder);
    fs::last_write_time(p.src_cloud, fs::last_write_time(p.src_cloud) + std::chrono::seconds(5));
    EXPECT_EQ(prepare_pairs(ds, o).computed, 1u);
}

// Descriptors from a PointDSC-layout cache (cloud_bin_<k>_<kind>.npz) instead of FPFH: written
// here with the FPFH keypoints themselves, they must give exactly FPFH's correspondences, in
// another cache folder; a fragment without a cache file is an error naming that file.
TEST(PairCache, ReadsDescriptorsFromAPointDSCCache) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train"});
    const data::FragmentDataset ds(dir / "data" / "train");
    ASSERT_EQ(ds.pairs().size(), 1u);
    const auto& p = ds.pairs()[0];
    fs::create_directories(dir / "desc" / p.scene);
    for (const auto& [k, cloud] : {std::pair{p.j, p.src_cloud}, std::pair{p.i, p.tgt_cloud}}) {
        const geometry::Keypoints kp = geometry::fpfh_keypoints(io::read_point_cloud(cloud));
        data::DescriptorFrame f;
        f.keypoints = kp.cloud;
        f.features = kp.features;
        data::write_descriptor_file(
            dir / "desc" / p.scene / ("cloud_bin_" + std::to_string(k) + "_fcgf.npz"), f);
    }
    PrepareOptions o;
    o.cache_dir = dir / "cache";
    o.progress = false;
    const PreparedPairs fpfh = prepare_pairs(ds, o);
    o.descriptor_dir = dir / "desc";
    o.descriptor_kind = "fcgf";
    const PreparedPairs cached = prepare_pairs(ds, o);
    EXPECT_NE(cached.cache_folder, fpfh.cache_folder);
    EXPECT_EQ(cached.computed, 1u);
    ASSERT_EQ(cached.pairs.size(), 1u);
    // The keypoints went through float32 in the .npz; FPFH's are double.
    const Correspondences& a = fpfh.pairs[0].correspondences;
    const Correspondences& b = cached.pairs[0].correspondences;
    ASSERT_EQ(a.size(), b.size());
    EXPECT_GT(a.size(), 100u);
    EXPECT_EQ(a.src_index, b.src_index);
    double worst = 0;
    for (std::size_t n = 0; n < a.size(); ++n) {
        worst = std::max({worst, (a.src[n] - b.src[n]).norm(), (a.tgt[n] - b.tgt[n]).norm()});
    }
    EXPECT_LT(worst, 1e-6);

    o.descriptor_kind = "fpfh";  // no such files
    try {
        prepare_pairs(ds, o);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("_fpfh.npz"), std::string::npos) << e.what();
    }
}

TEST(PairCache, TestScenesAreKnown) {
    EXPECT_TRUE(is_3dmatch_test_scene("7-scenes-redkitchen"));
    EXPECT_TRUE(is_3dmatch_test_scene("sun3d-hotel_uc-scan3"));
    EXPECT_FALSE(is_3dmatch_test_scene("7-scenes-chess"));  // a 3DMatch training scene
    EXPECT_FALSE(is_3dmatch_test_scene("synth-0000"));
}

}  // namespace
}  // namespace gmf::training
