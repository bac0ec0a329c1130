// SPDX-License-Identifier: MIT
// One fragment: render the frames of a path segment, simulate the sensor, fuse in the first
// frame's camera frame.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/synth/fusion.hpp"
#include "gmf/data/synth/lighting.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/sensor.hpp"
#include "gmf/data/synth/trajectory.hpp"

namespace gmf::data::synth {

struct FragmentOptions {
    int frames = 6;
    double frame_step = 0.035;  // rad of path parameter between frames
    PinholeIntrinsics intrinsics;
    SensorOptions sensor;
    FusionOptions fusion;
    double jitter_m = 0.002;     // sigma of each non-reference frame's fusion pose error, metres
    double jitter_rad = 0.0017;  // and radians
    // The light of every frame of this fragment; unset = the scene's light with sensor.ambient
    // (scene_lighting), the same for every fragment.
    std::optional<Lighting> lighting;
};

struct Fragment {
    PointCloud cloud;   // fused, in the reference (first) camera's frame
    ColorImage colour;  // the reference frame's colour image
    DepthImage depth;   // the reference frame's sensor depth (metres, mm steps)
    Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // reference camera -> world
};

// The fragment whose first frame is at path parameter s0.
Fragment make_fragment(const Scene& scene, const CameraPath& path, double s0,
                       const FragmentOptions& options, Rng& rng);

// 3DMatch's Kinect intrinsics (585 px at 640 x 480) scaled to width x height.
PinholeIntrinsics scaled_kinect_intrinsics(int width, int height);

}  // namespace gmf::data::synth
