// SPDX-License-Identifier: MIT
// Per-scene difficulty. The calibrated defaults (docs/synth.md) make every scene about as hard as
// the real benchmarks on average, but every scene alike: one clutter level, one noise level, one
// overlap distribution, one light. A model trained on them learns that one setting. With
// randomisation each scene draws its own values from ranges around the defaults, so a corpus
// covers sparse and cluttered rooms, clean and noisy sensors, dim and bright light, and (through
// the fragment step) many more low-overlap pairs.
#pragma once

#include <Eigen/Core>

#include "gmf/core/rng.hpp"

namespace gmf::data::synth {

struct Range {
    double lo = 0.0, hi = 0.0;
};

struct IntRange {
    int lo = 0, hi = 0;  // inclusive
};

// Each value is drawn uniformly in its range (light_intensity log-uniformly); the comment gives
// the calibrated default the range is centred on or contains.
struct RandomizeOptions {
    Range clutter{0.4, 1.6};      // SceneOptions::clutter, 0.8
    Range noise_scale{1.5, 3.5};  // SensorOptions::noise_scale, 2.5
    Range hole_rate{0.5, 4.0};    // SensorOptions::hole_rate, 1.5
    // SynthOptions::fragment_step_deg, 30. Skewed upwards: at 30 deg the 10-30% overlap pairs
    // are a quarter of the benchmark pairs (real 3DMatch has about as many as > 30%).
    Range fragment_step_deg{24.0, 44.0};
    IntRange repeated_groups{1, 4};  // rows of identical furniture tried, default 2-3
    IntRange repeated_min{2, 4};     // copies a row needs, default 3
    IntRange repeated_extra{0, 4};   // repeated_max - repeated_min, default 3 (max 8)
    // The point light: moved from the room's centre by up to this share of the room's extent on
    // each axis (default 0), and hung this many metres below the ceiling (default 0.05).
    Range light_offset{0.0, 0.35};
    Range light_drop{0.05, 0.8};
    Range light_intensity{0.5, 2.0};  // multiplies the direct light, default 1
    Range ambient{0.25, 0.65};        // SensorOptions::ambient, 0.45
    Range camera_height{1.0, 1.9};    // the path's mean height, m; default U(1.2, 1.7)

    // Throws InvalidArgument naming the field when a range is empty or leaves its field's domain.
    void validate() const;
};

// What one scene drew.
struct SceneVariation {
    double clutter = 0.8;
    double noise_scale = 2.5;
    double hole_rate = 1.5;
    double fragment_step_deg = 30.0;
    int repeated_groups = 2;
    int repeated_min = 3;
    int repeated_max = 6;
    Eigen::Vector2d light_offset = Eigen::Vector2d::Zero();  // shares of the room's extent
    double light_drop = 0.05;
    double light_intensity = 1.0;
    double ambient = 0.45;
    double camera_height = 1.45;
};

// One scene's values, every draw from `rng` (a fork of the scene's own Rng, so that a scene's
// values do not depend on the other scenes or the thread count).
SceneVariation draw_scene_variation(const RandomizeOptions& options, Rng& rng);

}  // namespace gmf::data::synth
