// SPDX-License-Identifier: MIT
// Procedural surface textures for the synthetic scenes. GMF exists because texture separates
// geometrically identical places (paper Fig. 1: a red wall versus a white one), so every surface
// carries a pattern evaluated in metres on its own plane: the same cabinet painted twice looks
// different in the images while its points are identical.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "gmf/core/rng.hpp"

namespace gmf::data::synth {

enum class Pattern {
    kSolid,    // one colour with a faint low-frequency variation (paint)
    kStripes,  // two colours in parallel bands (wallpaper, fabric)
    kChecks,   // two colours on a square grid (tiles)
    kWood,     // grain lines distorted by noise between two browns (floors, furniture)
    kNoise,    // multi-octave value noise through a three-colour palette (stone, carpet)
    kPatches,  // random rectangles over noise at several scales (posters, book spines: image-like)
};

struct Material {
    Pattern pattern = Pattern::kSolid;
    Eigen::Vector3f a{0.8f, 0.8f, 0.8f};  // RGB albedo in [0, 1]
    Eigen::Vector3f b{0.5f, 0.5f, 0.5f};
    Eigen::Vector3f c{0.2f, 0.2f, 0.2f};
    double period = 0.2;      // metres: stripe/check period, wood grain spacing, noise scale
    double angle = 0.0;       // radians: orientation of the pattern on its plane
    double duty = 0.5;        // fraction of a stripe period painted with `a`
    float variation = 0.05f;  // amplitude of the low-frequency brightness variation
    std::uint64_t seed = 0;   // noise lattice seed
};

// What a surface is, so that random_material draws plausible colours and scales for it.
enum class SurfaceRole { kWall, kFloor, kCeiling, kFurniture, kDetail, kPoster };

// Albedo at (u, v) metres in the surface's texture frame.
Eigen::Vector3f albedo(const Material& m, double u, double v);

// A random material for `role`; every draw comes from `rng`.
Material random_material(SurfaceRole role, Rng& rng);

// Value noise in [0, 1] with `octaves` octaves (each half the scale of the previous) at (x, y) in
// lattice units; deterministic in `seed`.
double value_noise(double x, double y, std::uint64_t seed, int octaves = 1);

}  // namespace gmf::data::synth
