// SPDX-License-Identifier: MIT
#include "gmf/training/pair_cache.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "gmf/pipeline/register_pair.hpp"
#include "test_data.hpp"
#include "training_fixtures.hpp"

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

TEST(PairCache, TestScenesAreKnown) {
    EXPECT_TRUE(is_3dmatch_test_scene("7-scenes-redkitchen"));
    EXPECT_TRUE(is_3dmatch_test_scene("sun3d-hotel_uc-scan3"));
    EXPECT_FALSE(is_3dmatch_test_scene("7-scenes-chess"));  // a 3DMatch training scene
    EXPECT_FALSE(is_3dmatch_test_scene("synth-0000"));
}

}  // namespace
}  // namespace gmf::training
