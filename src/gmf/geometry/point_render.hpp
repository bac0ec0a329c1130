// SPDX-License-Identifier: MIT
// Renders a point cloud into a virtual pinhole camera: GMF's "texture-missing" mode (issue 4 item
// 6c, the paper's discussion), where a fragment without a captured image gets one made from its
// own geometry, so the image branch still has something consistent to look at. The colours of the
// cloud are used when it has them; otherwise Lambertian shading of its normals under a headlight,
// which shows the same structure FPFH sees (edges, planes, curvature) as intensity.
#pragma once

#include <Eigen/Core>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"

namespace gmf::geometry {

struct PointRenderOptions {
    // The virtual camera. 3DMatch's depth intrinsics by default, so a rendered view of a fragment
    // (which is expressed in its reference camera's frame, spec §6) lines up with that camera.
    PinholeIntrinsics intrinsics = {};
    // Each point covers a square of side max(1, f · spacing / z) pixels, spacing the cloud's
    // median nearest-neighbour distance (times this factor), so dense and sparse clouds both
    // render without holes and without blobs.
    double splat_scale = 1.5;
    bool use_colors = true;        // false: shade even a coloured cloud
    double ambient = 0.25;         // shading: I = ambient + (1 − ambient)·|n · view direction|
    Eigen::Vector3d background = {0.0, 0.0, 0.0};  // RGB in [0, 1] where no point lands
    void validate() const;  // throws InvalidArgument naming the field
};

struct PointRenderResult {
    ColorImage image;
    DepthImage depth;               // z of the visible point per pixel, 0 where none
    std::size_t projected = 0;      // points in front of the camera and inside the image
    double coverage = 0.0;          // fraction of pixels that received a point
    double point_spacing = 0.0;     // the median nearest-neighbour distance used for splats, m
};

// Renders `cloud` seen from the camera whose pose is T_cam_cloud (maps cloud coordinates into the
// camera frame: x right, y down, z forward). Without colours (or with use_colors false), normals
// are estimated when the cloud has none. Throws InvalidArgument for an empty cloud, non-finite
// points or bad options, and when no point lands in the image (naming how many were behind the
// camera), so a wrong pose is an error, not a black picture.
PointRenderResult render_points(const PointCloud& cloud, const Eigen::Matrix4d& T_cam_cloud,
                                const PointRenderOptions& options = {});

// A camera pose that sees the cloud: the identity when most points lie in front of the origin
// camera with most of them inside its image (a 3DMatch fragment in its reference frame), otherwise
// a camera on the cloud's thinnest principal axis looking at its centroid from far enough that
// the cloud fits the field of view.
Eigen::Matrix4d default_virtual_camera(const PointCloud& cloud, const PinholeIntrinsics& K = {});

}  // namespace gmf::geometry
