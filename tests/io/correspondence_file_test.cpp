// SPDX-License-Identifier: MIT
#include "gmf/io/correspondence_file.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/rgbd.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

TEST(CorrespondenceFile, ReadsSixColumnsWithCommentsAndCrlf) {
    const Correspondences c =
        parse_correspondences("# comment\n1 2 3 4 5 6\n\n-0.5 0 1e-3 7 8 9 # tail\r\n", "c.txt");
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.src[1], Eigen::Vector3d(-0.5, 0, 1e-3));
    EXPECT_EQ(c.tgt[0], Eigen::Vector3d(4, 5, 6));
    EXPECT_TRUE(c.src_index.empty());
}

TEST(CorrespondenceFile, RoundTripKeepsValuesAndIndicesExactly) {
    Rng rng(3);
    Correspondences c;
    for (int i = 0; i < 50; ++i) {
        c.src.emplace_back(rng.normal(), rng.normal(), rng.normal());
        c.tgt.emplace_back(rng.normal(), rng.normal(), rng.normal());
        c.src_index.push_back(i * 7);
        c.tgt_index.push_back(1000 - i);
    }
    const auto path = test::scratch_dir() / "corr.txt";
    write_correspondences(path, c);
    const Correspondences back = read_correspondences(path);
    ASSERT_EQ(back.size(), c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        EXPECT_EQ(back.src[i], c.src[i]);
        EXPECT_EQ(back.tgt[i], c.tgt[i]);
        EXPECT_EQ(back.src_index[i], c.src_index[i]);
        EXPECT_EQ(back.tgt_index[i], c.tgt_index[i]);
    }
}

// --out-corr's ten columns: a learned method's probability, a classical one's flag twice, and
// -1 for indices the set does not have.
TEST(CorrespondenceFile, ScoredCorrespondencesCarryFlagAndProbability) {
    Correspondences c;
    c.src = {{1, 2, 3}, {0.5, 0, -1}, {7, 8, 9}};
    c.tgt = {{1.25, 2, 3}, {0, 0, 0}, {7, 8, 9.5}};
    const auto dir = test::scratch_dir();
    write_scored_correspondences(dir / "a.txt", c, {1, 0, 1}, {0.875, 0.125, 0.5});
    EXPECT_EQ(read_file(dir / "a.txt"),
              "# xs ys zs xt yt zt src_index tgt_index inlier probability (gmf register --out-corr)\n"
              "1 2 3 1.25 2 3 -1 -1 1 0.875\n"
              "0.5 0 -1 0 0 0 -1 -1 0 0.125\n"
              "7 8 9 7 8 9.5 -1 -1 1 0.5\n");
    write_scored_correspondences(dir / "b.txt", c, {0, 1}, {});  // short mask: not an inlier
    const std::string b = read_file(dir / "b.txt");
    EXPECT_NE(b.find("0.5 0 -1 0 0 0 -1 -1 1 1\n"), std::string::npos) << b;
    EXPECT_NE(b.find("7 8 9 7 8 9.5 -1 -1 0 0\n"), std::string::npos) << b;
}

TEST(CorrespondenceFile, ErrorsNameFileLineAndProblem) {
    using test::throws_with;
    const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
        {"1 2 3 4 5 6\n1 2 3 4 5\n", {"bad.txt", "line 2", "5 values"}},
        {"1 2 3 4 5 6 7\n", {"line 1", "7 values"}},
        {"1 2 3 4 5 x\n", {"line 1", "not a number: 'x'"}},
        {"1 2 nan 4 5 6\n", {"line 1", "non-finite"}},
        {"1 2 3 4 5 6\n1 2 3 4 5 6 0 1\n", {"line 2", "8 values after 6-value lines"}},
        {"1 2 3 4 5 6 -1 2\n", {"line 1", "'-1' is not a non-negative integer"}},
    };
    for (const auto& [text, parts] : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_correspondences(text, "bad.txt"); }, parts))
            << text;
    }
    EXPECT_TRUE(throws_with<IoError>([] { read_correspondences("/nonexistent/corr.txt"); },
                                     {"/nonexistent/corr.txt"}));
}

TEST(CorrespondenceFile, RealMacCorrespondences) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    const Correspondences c = read_correspondences(dir / "corr_data.txt");
    ASSERT_EQ(c.size(), 5678u);
    const Eigen::Matrix4d T = read_pose(dir / "GTmat.txt");
    // SOURCES.md: 210 inliers at 10 cm (3.7%), 76 at 5 cm.
    const auto l10 = correspondence::inlier_labels(c, T, 0.10);
    const auto l5 = correspondence::inlier_labels(c, T, 0.05);
    EXPECT_EQ(std::count(l10.begin(), l10.end(), 1), 210);
    EXPECT_EQ(std::count(l5.begin(), l5.end(), 1), 76);
    EXPECT_NEAR(correspondence::inlier_ratio(l10), 0.037, 0.0005);
}

}  // namespace
}  // namespace gmf::io
