// SPDX-License-Identifier: MIT
// A smooth hand-held-like camera path: the camera circles the room centre looking outwards at the
// walls and furniture, with slowly varying radius, height, pitch, roll and heading. The path
// parameter s is the loop angle in radians; its radius has period 4 pi, so a second loop revisits
// the same walls from other places (the cross-loop pairs of a 3DMatch scene).
#pragma once

#include <Eigen/Core>

#include "gmf/core/rng.hpp"
#include "gmf/data/synth/scene.hpp"

namespace gmf::data::synth {

struct CameraPathOptions {
    // The path's mean height is drawn uniformly in [height_min, height_max] metres (a person
    // holding the sensor; equal bounds fix it, as per-scene randomisation does).
    double height_min = 1.2;
    double height_max = 1.7;
};

class CameraPath {
   public:
    // Draws the path's phases and amplitudes from `rng`; the path stays within the scene's free
    // disc (Scene::centre, Scene::camera_radius).
    CameraPath(const Scene& scene, Rng& rng, const CameraPathOptions& options = {});

    double height() const { return height_; }

    // Camera-to-world pose at path parameter s (OpenCV camera axes: x right, y down, z forward).
    Eigen::Matrix4d pose(double s) const;

   private:
    Eigen::Vector2d centre_;
    double radius_;
    double height_, pitch_;
    double direction_;  // +1 counter-clockwise, -1 clockwise
    double phase_[5];
};

}  // namespace gmf::data::synth
