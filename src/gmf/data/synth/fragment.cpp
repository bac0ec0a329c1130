// SPDX-License-Identifier: MIT
#include "gmf/data/synth/fragment.hpp"

#include <Eigen/Geometry>
#include <vector>

#include "gmf/core/transform.hpp"
#include "gmf/data/synth/raster.hpp"

namespace gmf::data::synth {

namespace {

// A small random rigid motion: the error a tracker leaves between the frames it fuses.
Eigen::Matrix4d jitter(double sigma_t, double sigma_r, Rng& rng) {
    const Eigen::Vector3d w(rng.normal(), rng.normal(), rng.normal());
    const Eigen::Vector3d t(rng.normal(), rng.normal(), rng.normal());
    const double angle = sigma_r * w.norm();
    const Eigen::Matrix3d R = angle > 0
                                  ? Eigen::AngleAxisd(angle, w.normalized()).toRotationMatrix()
                                  : Eigen::Matrix3d::Identity();
    return make_transform(R, sigma_t * t);
}

}  // namespace

PinholeIntrinsics scaled_kinect_intrinsics(int width, int height) {
    PinholeIntrinsics k;
    k.width = width;
    k.height = height;
    k.fx = k.fy = 585.0 * width / 640.0;
    k.cx = width / 2.0;
    k.cy = height / 2.0;
    return k;
}

Fragment make_fragment(const Scene& scene, const CameraPath& path, double s0,
                       const FragmentOptions& options, Rng& rng) {
    Fragment fragment;
    std::vector<DepthImage> depths;
    std::vector<ColorImage> colours;
    std::vector<Eigen::Matrix4d> T_ref_frame;
    fragment.pose = path.pose(s0);
    const Eigen::Matrix4d T_ref_world = inverse_rigid(fragment.pose);
    const Lighting lighting =
        options.lighting ? *options.lighting : scene_lighting(scene, options.sensor.ambient);
    for (int f = 0; f < options.frames; ++f) {
        const Eigen::Matrix4d T_world_cam = path.pose(s0 + f * options.frame_step);
        const RenderBuffers buffers = rasterize(scene.mesh, options.intrinsics, T_world_cam);
        const double exposure = 1.0 + 0.04 * rng.normal();
        colours.push_back(shade_colour(scene, buffers, options.intrinsics, T_world_cam,
                                       options.sensor, lighting, exposure, rng));
        depths.push_back(
            simulate_depth(scene, buffers, options.intrinsics, T_world_cam, options.sensor, rng));
        Eigen::Matrix4d T = T_ref_world * T_world_cam;
        if (f > 0) T = T * jitter(options.jitter_m, options.jitter_rad, rng);
        T_ref_frame.push_back(T);
    }
    fragment.cloud = fuse_frames(depths, colours, T_ref_frame, options.intrinsics, options.fusion);
    fragment.colour = std::move(colours.front());
    fragment.depth = std::move(depths.front());
    return fragment;
}

}  // namespace gmf::data::synth
