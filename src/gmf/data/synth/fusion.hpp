// SPDX-License-Identifier: MIT
// Fragment fusion as 3DMatch does it, simplified: the frames of a fragment are back-projected into
// the camera frame of its first (reference) frame, cropped to the reference's 3 m volume (the
// real fragments span x, y in [-1.5, 1.5] m and z up to 3.5 m) and voxel-averaged, which stands in
// for the TSDF's averaging of noise.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"

namespace gmf::data::synth {

struct FusionOptions {
    double voxel_size = 0.02;  // m: output spacing (3DMatch's released fragments: ~2.5 cm)
    double extent = 3.0;       // m: crop |x|, |y| <= extent / 2 and z <= extent + 0.5
    int stride = 1;            // use every stride-th pixel in x and y (speed/density trade-off)
};

// Fuses frame f (depths[f] in metres with 0 = invalid, colours[f] the same size) posed by
// T_ref_frame[f] (camera f -> reference camera). Colours are voxel averages of the pixels.
PointCloud fuse_frames(const std::vector<DepthImage>& depths,
                       const std::vector<ColorImage>& colours,
                       const std::vector<Eigen::Matrix4d>& T_ref_frame,
                       const PinholeIntrinsics& intrinsics, const FusionOptions& options);

}  // namespace gmf::data::synth
