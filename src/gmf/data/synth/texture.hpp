// SPDX-License-Identifier: MIT
// Procedural surface textures for the synthetic scenes. GMF exists because texture separates
// geometrically identical places (paper Fig. 1: a red wall versus a white one), so every surface
// carries a pattern evaluated in metres on its own plane: the same cabinet painted twice looks
// different in the images while its points are identical.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "gmf/core/rng.hpp"
#include "gmf/data/synth/photo_library.hpp"

namespace gmf::data::synth {

enum class Pattern {
    kSolid,    // one colour with a faint low-frequency variation (paint)
    kStripes,  // two colours in parallel bands (wallpaper, fabric)
    kChecks,   // two colours on a square grid (tiles)
    kWood,     // grain lines distorted by noise between two browns (floors, furniture)
    kNoise,    // multi-octave value noise through a three-colour palette (stone, carpet)
    kPatches,  // random rectangles over noise at several scales (posters, book spines: image-like)
    kPhoto,    // a photograph laid on the plane at a random scale, offset and rotation
               // (photo_library.hpp)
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
    // kPhoto: the photograph (shared, read-only), the metres its width covers, and where its
    // corner sits on the plane (metres, in the rotated frame); `a` tints it (a print's ink and
    // paper, a varnish).
    std::shared_ptr<const Photo> photo;
    double photo_width = 1.0;
    double offset_u = 0.0;
    double offset_v = 0.0;
};

// What a surface is, so that random_material draws plausible colours and scales for it.
enum class SurfaceRole { kWall, kFloor, kCeiling, kFurniture, kDetail, kPoster };

// Albedo at (u, v) metres in the surface's texture frame.
Eigen::Vector3f albedo(const Material& m, double u, double v);

// A random material for `role`; every draw comes from `rng`.
Material random_material(SurfaceRole role, Rng& rng);

// With probability photo_share(role), replaces `m` by one of `photos` laid at a random scale,
// offset and rotation suited to the role (a print on a poster or book, a veneer on furniture, a
// mural on a wall, a rug on a floor). Its draws come from `rng` alone: scenes draw them from a
// stream of their own, so photos change what surfaces look like, never the geometry.
void apply_photo(SurfaceRole role, const PhotoLibrary& photos, Rng& rng, Material& m);

// The probability that apply_photo gives `role` a photograph.
double photo_share(SurfaceRole role);

// Value noise in [0, 1] with `octaves` octaves (each half the scale of the previous) at (x, y) in
// lattice units; deterministic in `seed`.
double value_noise(double x, double y, std::uint64_t seed, int octaves = 1);

}  // namespace gmf::data::synth
