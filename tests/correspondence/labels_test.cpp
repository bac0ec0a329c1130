// SPDX-License-Identifier: MIT
#include "gmf/correspondence/labels.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"

namespace gmf::correspondence {
namespace {

TEST(InlierLabels, ThresholdIsStrict) {
    const Eigen::Matrix4d T = make_transform(Eigen::Matrix3d::Identity(), {1, 0, 0});
    Correspondences c;
    // Residuals 0, 0.05, 0.0999, 0.1 (not an inlier: strict), 2.
    for (double r : {0.0, 0.05, 0.0999, 0.1, 2.0}) {
        c.src.push_back({0, 0, 0});
        c.tgt.push_back({1, r, 0});
    }
    const auto labels = inlier_labels(c, T, 0.1);
    EXPECT_EQ(labels, (std::vector<std::uint8_t>{1, 1, 1, 0, 0}));
    EXPECT_DOUBLE_EQ(inlier_ratio(labels), 0.6);
    EXPECT_DOUBLE_EQ(inlier_ratio({}), 0.0);
    EXPECT_THROW(inlier_labels(c, T, 0.0), InvalidArgument);
    EXPECT_THROW(inlier_labels(c, T, std::nan("")), InvalidArgument);
    c.tgt.pop_back();
    EXPECT_THROW(inlier_labels(c, T, 0.1), InvalidArgument);
}

}  // namespace
}  // namespace gmf::correspondence
