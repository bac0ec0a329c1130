// SPDX-License-Identifier: MIT
// Turns rendered buffers into what a Kinect-class RGB-D sensor delivers: a shaded 8-bit colour
// image with pixel noise, and a depth image with axial noise growing with z^2 (Nguyen et al. 2012:
// sigma = 0.0012 + 0.0019 (z - 0.4)^2 m), disparity and millimetre quantisation, a working range,
// and the dropouts real depth has (grazing angles, depth edges, random holes).
#pragma once

#include <Eigen/Core>

#include "gmf/core/image.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/synth/lighting.hpp"
#include "gmf/data/synth/raster.hpp"
#include "gmf/data/synth/scene.hpp"

namespace gmf::data::synth {

struct SensorOptions {
    double min_depth = 0.4;        // metres: closer returns are invalid
    double max_depth = 4.0;        // metres: farther returns are invalid
    // Multiplies the axial sigma(z) model above. 2.5 is calibrated (docs/synth.md) so that FPFH
    // matching is as hard as on 3DMatch: it stands in for the errors we do not model (depth
    // distortion, calibration, TSDF artefacts).
    double noise_scale = 2.5;
    double disparity_step = 0.0;   // px of disparity at 585 px focal, 7.5 cm baseline; 0 = off
    double grazing_cos = 0.3;      // |cos(incidence)| below which returns start to drop out
    double edge_dropout = 0.6;     // probability of losing a pixel beside a depth jump
    double hole_rate = 1.5;        // mean number of random elliptic holes per frame
    double pixel_dropout = 0.005;  // probability of losing any single pixel
    double colour_noise = 0.01;    // sigma of the additive colour noise, in [0, 1] units
    double ambient = 0.45;         // share of the light that does not depend on the normal

    void validate() const;
};

// The colour image of `buffers` lit by the scene's light; `exposure` scales the whole image.
ColorImage shade_colour(const Scene& scene, const RenderBuffers& buffers,
                        const PinholeIntrinsics& intrinsics, const Eigen::Matrix4d& T_world_cam,
                        const SensorOptions& options, double exposure, Rng& rng);

// The same under `lighting` (its position, tint, intensity and ambient share replace the scene's
// light and options.ambient; `exposure` multiplies lighting.exposure). With
// scene_lighting(scene, options.ambient) it gives exactly the image of the overload above.
ColorImage shade_colour(const Scene& scene, const RenderBuffers& buffers,
                        const PinholeIntrinsics& intrinsics, const Eigen::Matrix4d& T_world_cam,
                        const SensorOptions& options, const Lighting& lighting, double exposure,
                        Rng& rng);

// The sensor's depth image of `buffers` (metres, 0 = invalid, multiples of 1 mm so that it is
// exactly what a 16-bit millimetre PNG stores).
DepthImage simulate_depth(const Scene& scene, const RenderBuffers& buffers,
                          const PinholeIntrinsics& intrinsics, const Eigen::Matrix4d& T_world_cam,
                          const SensorOptions& options, Rng& rng);

// The ideal depth of `buffers` as a DepthImage (no noise, no dropout, full float precision).
DepthImage ideal_depth(const RenderBuffers& buffers);

}  // namespace gmf::data::synth
