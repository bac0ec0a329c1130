// SPDX-License-Identifier: MIT
#include "gmf/correspondence/correspondence_txt.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "test_data.hpp"

namespace gmf::correspondence {
namespace {

std::string write_file(const std::string& name, const std::string& text) {
    const auto path = test::scratch_dir() / name;
    std::ofstream(path) << text;
    return path.string();
}

TEST(CorrespondenceTxt, ReadsSixColumns) {
    const auto path = write_file("c.txt", "# comment\n1 2 3 4 5 6\n\n-0.5 0 1e-3 7 8 9\r\n");
    const Correspondences c = read_correspondences_txt(path);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_TRUE(c.src[1].isApprox(Eigen::Vector3d(-0.5, 0, 1e-3)));
    EXPECT_TRUE(c.tgt[0].isApprox(Eigen::Vector3d(4, 5, 6)));
}

TEST(CorrespondenceTxt, ErrorsNameFileAndLine) {
    const auto check = [](const std::string& text, const std::string& needle) {
        const auto path = write_file("bad.txt", text);
        try {
            read_correspondences_txt(path);
            ADD_FAILURE() << "no error for: " << text;
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    check("1 2 3 4 5 6\n1 2 3 4 5\n", "line 2: 5 numbers");
    check("1 2 3 4 5 6 7\n", "line 1: more than 6");
    check("1 2 3 4 5 x\n", "line 1: expected a number");
    check("1 2 nan 4 5 6\n", "line 1: non-finite");
    EXPECT_THROW(read_correspondences_txt("/nonexistent/corr.txt"), IoError);
}

TEST(CorrespondenceTxt, RealMacCorrespondences) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    const Correspondences c = read_correspondences_txt((dir / "corr_data.txt").string());
    ASSERT_EQ(c.size(), 5678u);
    const Eigen::Matrix4d T = test::read_matrix4_txt((dir / "GTmat.txt").string());
    // SOURCES.md: 210 inliers at 10 cm (3.7%), 76 at 5 cm.
    const auto l10 = inlier_labels(c, T, 0.10), l5 = inlier_labels(c, T, 0.05);
    EXPECT_EQ(std::count(l10.begin(), l10.end(), 1), 210);
    EXPECT_EQ(std::count(l5.begin(), l5.end(), 1), 76);
    EXPECT_NEAR(inlier_ratio(l10), 0.037, 0.0005);
}

}  // namespace
}  // namespace gmf::correspondence
