// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/fragment_dataset.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "gmf/core/error.hpp"
#include "gmf/io/threedmatch.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using gmf::data::FragmentDataset;

namespace {
// A two-scene benchmark in the official layout, with files only where the reader needs them.
fs::path write_layout() {
    const fs::path root = gmf::test::scratch_dir();
    for (const char* scene : {"sceneA", "sceneB"}) {
        fs::create_directories(root / "fragments" / scene);
        fs::create_directories(root / "benchmarks" / "3DMatch" / scene);
    }
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 3) = 0.5;
    gmf::io::write_gt_log(root / "benchmarks/3DMatch/sceneA/gt.log",
                          {{0, 1, 3, T}, {0, 2, 3, T}, {1, 2, 3, Eigen::Matrix4d::Identity()}});
    gmf::io::write_gt_log(root / "benchmarks/3DMatch/sceneB/gt.log", {{4, 7, 9, T}});
    std::ofstream(root / "benchmarks/3DMatch/sceneA/pairs.csv") << "i,j,overlap,repeated\n"
                                                                   "0,1,0.55,1\n0,2,0.35,0\n";
    std::ofstream(root / "fragments/sceneA/cloud_bin_1.color.png") << "x";
    return root;
}
}  // namespace

TEST(FragmentDataset, ReadsPairsInSceneOrderWithSourceJTargetI) {
    const auto root = write_layout();
    const FragmentDataset ds(root);
    ASSERT_EQ(ds.pairs().size(), 4u);
    EXPECT_EQ(ds.scenes(), (std::vector<std::string>{"sceneA", "sceneB"}));
    const auto& p = ds.pairs()[0];
    EXPECT_EQ(p.i, 0);
    EXPECT_EQ(p.j, 1);
    EXPECT_EQ(p.src_cloud, root / "fragments/sceneA/cloud_bin_1.ply");
    EXPECT_EQ(p.tgt_cloud, root / "fragments/sceneA/cloud_bin_0.ply");
    EXPECT_EQ(p.src_image, root / "fragments/sceneA/cloud_bin_1.color.png");
    EXPECT_TRUE(p.tgt_image.empty());
    EXPECT_DOUBLE_EQ(p.T_gt(0, 3), 0.5);
    EXPECT_TRUE(p.repeated);
    EXPECT_DOUBLE_EQ(p.overlap, 0.55);
    EXPECT_FALSE(ds.pairs()[1].repeated);
    EXPECT_EQ(ds.pairs()[2].overlap, -1.0);  // not in pairs.csv
    EXPECT_EQ(ds.pairs()[3].scene, "sceneB");
    EXPECT_EQ(ds.pairs()[3].j, 7);
}

TEST(FragmentDataset, MaxPairsAndSceneFilter) {
    const auto root = write_layout();
    gmf::data::FragmentDatasetOptions o;
    o.max_pairs = 2;
    EXPECT_EQ(FragmentDataset(root, o).pairs().size(), 2u);
    o.max_pairs = 0;
    o.scenes = {"sceneB"};
    EXPECT_EQ(FragmentDataset(root, o).pairs().size(), 1u);
}

TEST(FragmentDataset, ClearErrorsForMissingPieces) {
    const auto root = write_layout();
    gmf::data::FragmentDatasetOptions o;
    o.benchmark = "3DLoMatch";
    try {
        FragmentDataset ds(root, o);
        FAIL() << "expected an error";
    } catch (const gmf::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("3DLoMatch"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("present: 3DMatch"), std::string::npos) << e.what();
    }
    EXPECT_THROW(FragmentDataset(root / "nope"), gmf::IoError);
    EXPECT_EQ(FragmentDataset::benchmarks(root), std::vector<std::string>{"3DMatch"});
}

TEST(FragmentDataset, RealRedkitchenBenchmarkFiles) {
    // The official benchmark files, laid out as the reader expects, without fragments on disk.
    const auto bench = gmf::test::real_data("3dmatch_fragments_redkitchen/benchmarks");
    GMF_REQUIRE_DATA(bench);
    const fs::path root = gmf::test::scratch_dir();
    fs::create_directories(root / "fragments/7-scenes-redkitchen");
    for (const char* b : {"3DMatch", "3DLoMatch"}) {
        fs::create_directories(root / "benchmarks" / b / "7-scenes-redkitchen");
        for (const char* f : {"gt.log", "gt_overlap.log"}) {
            fs::copy_file(bench / b / f, root / "benchmarks" / b / "7-scenes-redkitchen" / f);
        }
    }
    const FragmentDataset ds(root);
    // redkitchen has 506 3DMatch pairs and 525 3DLoMatch pairs.
    ASSERT_EQ(ds.pairs().size(), 506u);
    // gt_overlap.log is Predator's recomputed overlap, so a few 3DMatch pairs (chosen by 3DMatch's
    // own overlap) fall just under 30%; most lie above it.
    std::size_t above = 0;
    for (const auto& p : ds.pairs()) {
        ASSERT_GT(p.overlap, 0.0) << p.i << " " << p.j;
        above += p.overlap > 0.30;
    }
    EXPECT_GT(above, 480u);
    gmf::data::FragmentDatasetOptions lo;
    lo.benchmark = "3DLoMatch";
    const FragmentDataset low(root, lo);
    ASSERT_EQ(low.pairs().size(), 525u);
    for (const auto& p : low.pairs()) {
        EXPECT_GT(p.overlap, 0.10);
        EXPECT_LE(p.overlap, 0.30 + 1e-9);
    }
}
