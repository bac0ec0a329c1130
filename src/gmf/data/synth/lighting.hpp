// SPDX-License-Identifier: MIT
// The light a fragment's frames are shaded with, and how it changes between fragments. Real
// scan pairs are often taken minutes or days apart, under another lamp, with the blinds open or
// shut, and with another auto-exposure: the two views of a pair then differ in colour and
// brightness, not only by the sensor's per-frame noise. A colour-reading matcher trained on one
// fixed light learns colours that do not survive that.
#pragma once

#include <Eigen/Core>
#include <string>

#include "gmf/core/rng.hpp"
#include "gmf/data/synth/scene.hpp"

namespace gmf::data::synth {

struct Lighting {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();  // point light, world metres
    Eigen::Vector3f colour{1.0f, 1.0f, 1.0f};            // RGB tint of the direct and ambient light
    double kelvin = 0.0;     // colour temperature behind `colour`; 0 = neutral (no tint)
    double intensity = 1.0;  // multiplies the direct (Lambert) term
    double ambient = 0.45;   // share of the light that does not depend on the normal
    double exposure = 1.0;   // multiplies the whole image, on top of the per-frame jitter
};

// Today's light of a scene: white, at Scene::light, with the sensor's ambient share.
Lighting scene_lighting(const Scene& scene, double ambient);

struct LightingChangeOptions {
    bool enabled = false;  // off: every fragment of a scene shares the scene's light
    // Each fragment draws its light's colour temperature uniformly in [kelvin_min, kelvin_max]
    // (tungsten to overcast daylight); see blackbody_tint for how much of it reaches the image.
    double kelvin_min = 2700.0;
    double kelvin_max = 6500.0;
    double intensity_sigma = 0.3;  // log-normal sigma of the direct light's intensity factor
    double shift_m = 0.5;          // sigma of the light's horizontal move, metres
    double exposure_sigma = 0.15;  // log-normal sigma of the fragment's exposure

    // Throws InvalidArgument naming the field and its value.
    void validate() const;
};

// An RGB tint for a light of `kelvin` as a camera white-balanced for daylight sees it, with half
// of the shift taken out (auto white balance corrects much but not all of a warm lamp): Planck's
// law at 610, 550 and 465 nm relative to 6500 K, raised to the power 0.5, scaled to unit
// luminance (Rec. 709 weights) so that the tint changes colour, not brightness.
Eigen::Vector3f blackbody_tint(double kelvin);

// `base` changed for one fragment: its own colour temperature, intensity, position (moved
// horizontally, kept under the ceiling) and exposure, all drawn from `rng`.
Lighting vary_lighting(const Lighting& base, const LightingChangeOptions& options, Rng& rng);

}  // namespace gmf::data::synth
