// SPDX-License-Identifier: MIT
#include "gmf/io/threedmatch.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/io/rgbd.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

const GtLogEntry* find(const std::vector<GtLogEntry>& log, int i, int j) {
    for (const auto& e : log) {
        if (e.i == i && e.j == j) return &e;
    }
    return nullptr;
}

TEST(GtLog, Real3DMatchRedkitchen) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/benchmarks/3DMatch");
    GMF_REQUIRE_DATA(dir);
    const auto log = read_gt_log(dir / "gt.log");
    ASSERT_EQ(log.size(), 506u);
    EXPECT_EQ(log[0].i, 0);
    EXPECT_EQ(log[0].j, 1);
    EXPECT_EQ(log[0].n, 60);
    EXPECT_DOUBLE_EQ(log[0].T(0, 0), 9.96926560e-01);
    EXPECT_DOUBLE_EQ(log[0].T(2, 3), 1.14874890e-01);
    const GtLogEntry* e06 = find(log, 0, 6);
    ASSERT_NE(e06, nullptr);
    const Eigen::Matrix4d gt = read_pose(
        gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/gt_T_0_6.txt"));
    EXPECT_LT((e06->T - gt).cwiseAbs().maxCoeff(), 1e-6);

    const auto info = read_gt_info(dir / "gt.info");
    ASSERT_EQ(info.size(), 506u);
    EXPECT_EQ(info[0].info(0, 0), 5000.0);
    EXPECT_DOUBLE_EQ(info[0].info(0, 4), 1.08436729e+04);
    EXPECT_DOUBLE_EQ(info[0].info(5, 5), 3.56940430e+03);
    EXPECT_EQ(info[0].info, info[0].info.transpose());

    const auto ov = read_gt_overlap(dir / "gt_overlap.log");
    ASSERT_EQ(ov.size(), 1770u);  // all 60*59/2 pairs
    EXPECT_EQ(ov[0].i, 0);
    EXPECT_EQ(ov[0].j, 1);
    EXPECT_DOUBLE_EQ(ov[0].overlap, 0.8017);
    EXPECT_EQ(ov.back().i, 58);
    EXPECT_DOUBLE_EQ(ov.back().overlap, 0.7272);
}

TEST(GtLog, Real3DLoMatchPair07MatchesMacGroundTruth) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/benchmarks/3DLoMatch");
    GMF_REQUIRE_DATA(dir);
    const auto log = read_gt_log(dir / "gt.log");
    EXPECT_EQ(log.size(), 525u);
    EXPECT_EQ(read_gt_info(dir / "gt.info").size(), 525u);
    const GtLogEntry* e07 = find(log, 0, 7);
    ASSERT_NE(e07, nullptr);
    const Eigen::Matrix4d gt = read_pose(
        gmf::test::real_data("3dmatch_fragments_redkitchen/mac_demo_pair_0_7/gt_T_0_7.txt"));
    EXPECT_LT((e07->T - gt).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(GtLog, WritersRoundTripExactly) {
    const auto dir = gmf::test::scratch_dir();
    std::vector<GtLogEntry> log(3);
    std::vector<GtInfoEntry> info(2);
    std::vector<OverlapEntry> ov = {{0, 1, 0.8017}, {3, 17, 1.0 / 3.0}, {5, 9, 0.0}};
    for (int k = 0; k < 3; ++k) {
        log[k] = {k, k + 4, 60, Eigen::Matrix4d::Identity()};
        log[k].T.topRows<3>().setRandom();
    }
    for (int k = 0; k < 2; ++k) info[k] = {k, 2 * k + 1, 57, Eigen::Matrix<double, 6, 6>::Random()};
    write_gt_log(dir / "gt.log", log);
    write_gt_info(dir / "gt.info", info);
    write_gt_overlap(dir / "gt_overlap.log", ov);
    const auto log2 = read_gt_log(dir / "gt.log");
    const auto info2 = read_gt_info(dir / "gt.info");
    const auto ov2 = read_gt_overlap(dir / "gt_overlap.log");
    ASSERT_EQ(log2.size(), 3u);
    ASSERT_EQ(info2.size(), 2u);
    ASSERT_EQ(ov2.size(), 3u);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(log2[k].i, k);
        EXPECT_EQ(log2[k].j, k + 4);
        EXPECT_EQ(log2[k].n, 60);
        EXPECT_EQ(log2[k].T, log[k].T);
        EXPECT_EQ(ov2[k].overlap, ov[k].overlap);
    }
    EXPECT_EQ(info2[1].j, 3);
    EXPECT_EQ(info2[1].info, info[1].info);
    ov[1].overlap = 1.5;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_gt_overlap(dir / "o.log", ov); },
                                              {"o.log", "(3, 17)", "not in [0, 1]"})));
}

TEST(GtLog, ErrorsNameFileAndLine) {
    const std::string ok_block = "0 1 60\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
    // A 3-row matrix: the reader meets the next header where it expects row 4.
    const std::string three_rows = "0 1 60\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 2 60\n1 0 0 0\n";
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_gt_log(three_rows, "gt.log"); },
        {"gt.log", "line 5", "expected 4 numbers (row 4 of the 4x4 matrix of pair (0, 1))",
         "got 3"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_gt_log("0 1 60\n1 0 0 0\n0 1 0 0\n0 0 1 0\n", "gt.log"); },
        {"gt.log", "file ends inside the 4x4 matrix of pair (0, 1): 3 of 4 rows"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_gt_log(ok_block + "0 1\n", "gt.log"); },
                                          {"line 6", "block header 'i j n'"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_gt_log("0 x 60\n", "gt.log"); },
                                          {"line 1", "j: expected a non-negative integer"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_gt_log("0 1 60\n1 0 0 0\n0 1 nan 0\n0 0 1 0\n0 0 0 1\n", "gt.log"); },
        {"line 3", "non-finite value 'nan'"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_gt_info(ok_block, "gt.info"); },
                                          {"gt.info", "line 2", "expected 6 numbers"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_gt_overlap("0,1,0.5\n0,2\n", "ov.log"); },
                                          {"ov.log", "line 2", "got 2 values"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_gt_overlap("0 1 1.7\n", "ov.log"); },
                                          {"line 1", "in [0, 1]"})));
    EXPECT_EQ(parse_gt_overlap("0 1 0.25\r\n\r\n2,3,0.5", "ov.log").size(), 2u);
    EXPECT_TRUE(parse_gt_log("", "gt.log").empty());
    EXPECT_TRUE((throws_with<IoError>([&] { read_gt_log(gmf::test::scratch_dir() / "gt.log"); },
                                      {"gt.log", "cannot open"})));
}

}  // namespace
}  // namespace gmf::io
