// SPDX-License-Identifier: MIT
// The camera images of a registration pair, for the estimators that look at them (GMF, spec §3).
// Geometry-only estimators ignore them; a pair without images has both empty.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "gmf/core/image.hpp"

namespace gmf {

// Where a fragment's points land in its view: pixel = K · (T_cam_cloud p) after the perspective
// division, with pixel centres at integer coordinates (the 3DMatch / OpenCV convention). 3DMatch
// fragments and `gmf synth` output are expressed in their image's camera, so T_cam_cloud is the
// identity there and K (camera-intrinsics.txt, for the image's own size) alone projects them.
struct ViewCamera {
    PinholeIntrinsics K;
    Eigen::Matrix4d T_cam_cloud = Eigen::Matrix4d::Identity();
};

struct PairViews {
    ColorImage src_image;  // the source fragment's reference view; empty when absent
    ColorImage tgt_image;  // the target fragment's
    // Where they came from (a file name), for error messages; may be empty.
    std::string src_name;
    std::string tgt_name;
    // The views' cameras when known (the texture baselines and the pixel encoding need them to
    // find each correspondence's pixel); absent when the layout has no intrinsics.
    std::optional<ViewCamera> src_camera;
    std::optional<ViewCamera> tgt_camera;

    bool has_images() const { return !src_image.empty() && !tgt_image.empty(); }
    bool has_cameras() const { return src_camera.has_value() && tgt_camera.has_value(); }
};

}  // namespace gmf
