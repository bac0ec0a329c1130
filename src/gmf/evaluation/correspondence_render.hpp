// SPDX-License-Identifier: MIT
// Pictures of a pair's correspondences for the reports: (a) the two photos side by side with a line
// from each correspondence's source pixel to its target pixel, (b) a z-buffered render of both
// clouds from a virtual camera with the correspondence lines. Inliers are green and outliers red
// (the labels are whatever the caller passes: ground truth or a method's prediction). Lines are
// crisp (no anti-aliasing) and drawn on top, inliers last, so they stay visible and countable.
// Write the image with io::write_png (atomic).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"

namespace gmf::evaluation {

using Rgb = std::array<std::uint8_t, 3>;

// Where a cloud's points appear in a photo. 3DMatch fragments are expressed in their reference
// camera's frame, so T_cam_cloud is the identity there.
struct CameraView {
    PinholeIntrinsics K;  // must be for the photo's size
    Eigen::Matrix4d T_cam_cloud = Eigen::Matrix4d::Identity();
};

struct LineStyle {
    std::size_t max_lines = 0;  // 0 = all; else a deterministic random subset of the drawable ones
    std::uint64_t seed = 0;     // picks that subset
    int line_width = 1;         // [px], in [1, 9]
    int endpoint_radius = 2;    // [px] disc at both ends, in [0, 20]
    bool draw_inliers = true;
    bool draw_outliers = true;
    Rgb inlier_color = {0, 220, 0};
    Rgb outlier_color = {230, 0, 0};
    // max_lines split evenly between inliers and outliers (a class with fewer lends the rest to
    // the other), so that a pair at a 3 % inlier ratio still shows its inliers. The render's
    // inliers_drawn / outliers_drawn say what was drawn, for the caption.
    bool balance_classes = false;
    // One colour per correspondence (e.g. weight_color of a method's inlier probability) in place
    // of inlier_color / outlier_color; the subset and the drawing order still follow the flags, so
    // two renders with the same seed and flags draw the same lines. Empty = the class colours.
    std::vector<Rgb> line_colors;
    void validate() const;
};

// A colour for a weight in [0, 1] on a perceptually even, colour-blind-safe map (matplotlib's
// viridis: dark purple at 0, teal at 0.5, yellow at 1); values outside are clamped, NaN is grey.
Rgb weight_color(double w);

struct Render2DOptions {
    LineStyle lines;
    int gap = 8;        // [px] between the two photos, in [0, 1000]
    double dim = 0.35;  // darken the photos by this fraction, in [0, 1], so the lines stand out
    Rgb background = {40, 40, 40};
    void validate() const;
};

struct Render3DOptions {
    LineStyle lines;
    int width = 960;  // [px], in [16, 8192]
    int height = 720;
    bool perspective = true;
    double fov_deg = 45.0;  // of the image's smaller side, in (1, 170); perspective only
    // Direction the virtual camera looks along and its up vector, in the target cloud's frame. The
    // defaults suit camera-frame clouds (3DMatch: z forward, y down): from behind the sensor and a
    // little above it.
    Eigen::Vector3d view_direction = Eigen::Vector3d(0.25, 0.45, 1.0);
    Eigen::Vector3d up = Eigen::Vector3d(0.0, -1.0, 0.0);
    // Shift the transformed source by this many scene widths along the view's x axis, so that the
    // lines of a correct registration (zero length) become visible. 0 = overlaid.
    double separation = 0.0;
    double margin = 0.04;             // fraction of the image left empty on each side, in [0, 0.4)
    std::size_t max_points = 300000;  // per cloud; above it an even stride keeps this many
    int point_radius = 1;             // splat half-size [px], in [0, 10]
    Rgb source_color = {235, 150, 30};
    Rgb target_color = {40, 110, 220};
    Rgb background = {255, 255, 255};
    void validate() const;
};

// The virtual camera of a 3-D render, so that callers (and tests) can find a point's pixel.
struct VirtualCamera {
    Eigen::Matrix4d T_cam_world = Eigen::Matrix4d::Identity();  // world = the target's frame
    bool perspective = true;
    double focal = 1.0;  // [px]; orthographic: [px per m]
    double cx = 0.0, cy = 0.0;
    int width = 0, height = 0;
    // Pixel of world point p (pixel centres at integers) and its depth; false when behind the
    // camera (perspective) or outside the image.
    bool project(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
                 double* depth = nullptr) const;
};

struct DrawnLine {
    std::size_t index = 0;                           // into the correspondences
    Eigen::Vector2d from = Eigen::Vector2d::Zero();  // source end, pixel in the output image
    Eigen::Vector2d to = Eigen::Vector2d::Zero();    // target end
    bool inlier = false;
};

struct CorrespondenceRender {
    ColorImage image;
    std::vector<DrawnLine> lines;  // in drawing order
    std::size_t inliers_drawn = 0;
    std::size_t outliers_drawn = 0;
    std::size_t behind_camera = 0;  // an end at z <= 0 in its camera (2-D only)
    std::size_t outside_image = 0;  // an end outside its photo / the render
    std::size_t not_sampled = 0;    // drawable, left out by max_lines
    std::size_t hidden_class = 0;   // left out by draw_inliers / draw_outliers = false
    int target_offset_x = 0;        // 2-D: column where the target photo starts
    VirtualCamera camera;           // 3-D only
};

// Photos side by side (source left, target right, top-aligned, any sizes). Correspondence k joins
// K_src (T_cam_cloud p_k) to K_tgt (T_cam_cloud q_k) + the target's offset. inliers has one 0/1
// entry per correspondence. InvalidArgument for an empty photo, intrinsics for another size,
// mismatched lengths or bad options.
CorrespondenceRender render_correspondences_2d(
    const ColorImage& source_image, const CameraView& source_view, const ColorImage& target_image,
    const CameraView& target_view, const Correspondences& c,
    const std::vector<std::uint8_t>& inliers, const Render2DOptions& options = {});

// Source cloud mapped by T_tgt_src (and the correspondence source ends with it), target cloud as
// is, seen by a virtual camera that frames the clouds and the lines. Non-finite points are skipped.
CorrespondenceRender render_correspondences_3d(const PointCloud& source, const PointCloud& target,
                                               const Eigen::Matrix4d& T_tgt_src,
                                               const Correspondences& c,
                                               const std::vector<std::uint8_t>& inliers,
                                               const Render3DOptions& options = {});

}  // namespace gmf::evaluation
