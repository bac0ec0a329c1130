// SPDX-License-Identifier: MIT
// `gmf synth`: the built-in multimodal dataset in the 3DMatch layout (our training set and the demo
// data, since no public dataset can be downloaded here). Each scene is a procedural room; a camera
// path through it gives fragments fused from a few RGB-D frames, each expressed in its first
// frame's camera (like 3DMatch), with that frame's colour image, depth image and pose. Pairs with
// overlap > 30% form the 3DMatch-like benchmark, 10-30% the 3DLoMatch-like one.
//
// OUT/dataset.json
// OUT/<split>/fragments/<scene>/cloud_bin_<k>.{ply,color.png,depth.png,pose.txt}
// OUT/<split>/fragments/<scene>/camera-intrinsics.txt
// OUT/<split>/benchmarks/{3DMatch,3DLoMatch}/<scene>/{gt.log,gt.info,gt_overlap.log,pairs.csv}
//   pairs.csv: i,j,overlap,repeated,alias (synth::alias_overlap)
//   alias.log: gt.log-style, the alias transform of every pair with alias > 0
// OUT/<split>/fragments/<scene>/synth_scene.json (only with photos, randomisation or lighting
//   changes): what the scene drew (SceneVariation), its light, and each fragment's lighting
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "gmf/data/synth/lighting.hpp"
#include "gmf/data/synth/photo_library.hpp"
#include "gmf/data/synth/randomize.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/sensor.hpp"

namespace gmf::data {

struct SynthOptions {
    int scenes = 12;  // split into train/val/test by scene
    int fragments_per_scene = 16;
    int frames_per_fragment = 6;  // 3DMatch fuses 50; a few suffice to fill holes and average noise
    int width = 320;  // image size; fx = fy = 585 * width / 640, principal point centred
    int height = 240;
    double voxel_size = 0.02;  // m: spacing of the written fragments
    std::uint64_t seed = 0;
    double train_fraction = 0.7;  // test gets 1 - train - val; with >= 3 scenes every split whose
    double val_fraction = 0.15;   // fraction is > 0 gets at least one scene

    // Difficulty knobs (docs/synth.md has the calibration behind the defaults).
    // Path angle between consecutive fragments' first frames. It sets the overlap distribution:
    // at 24 deg half of the 3DMatch-like pairs had > 50% overlap and RR was 86%; at 30 deg the
    // 30-50% pairs dominate and RR is 70% on 24 scenes (docs/synth.md, calibration).
    double fragment_step_deg = 30.0;
    double frame_step_deg = 2.0;      // path angle between frames of one fragment
    double fragment_extent = 3.0;     // m: crop volume of a fragment (3DMatch: 3 m)
    double pose_jitter_m = 0.002;     // m: per-frame fusion drift (translation sigma)
    double pose_jitter_deg = 0.1;     // deg: per-frame fusion drift (rotation sigma)
    double overlap_radius = 0.03;     // m: neighbour radius of the overlap ratio
    double repeated_min_area = 0.08;  // m^2: visible area that makes an instance count as seen
    // A pair is "repeated" when a copy-to-copy alias registers at least this share of what the
    // ground truth registers (synth::alias_overlap; pairs.csv column alias). At 1.0 (the alias
    // merely ties with the truth) structure-only RANSAC failed no more often on repeated
    // 3DLoMatch-like pairs than on the others; from 1.5 it fails clearly more often in both
    // overlap classes (chosen on seeds 1-2, confirmed on seed 3: docs/synth.md, calibration).
    double repeated_alias_min = 1.5;
    synth::SceneOptions scene;        // room contents: clutter, repeated rows
    synth::SensorOptions sensor;      // depth noise, dropout, range, colour noise

    // Variety (docs/synth.md "A more varied corpus"). Each is off by default, and off leaves the
    // output bit for bit as it was before it existed (tests/data/synth/pinned_output_test.cpp).
    // Photographs for surface textures: image files, or folders whose .png/.jpg/.jpeg files are
    // all used; decoded once per run and shared by every scene (synth::PhotoLibrary).
    std::vector<std::filesystem::path> photo_textures;
    synth::PhotoLibraryOptions photo;
    // Each scene draws clutter, depth noise, holes, fragment step, repeated rows, light and
    // camera height from `randomization` (its own Rng fork); implies lighting_change.
    bool randomize = false;
    synth::RandomizeOptions randomization;
    // Each fragment gets its own light colour, intensity, position and exposure, so that the two
    // views of a pair are lit differently.
    synth::LightingChangeOptions lighting_change;

    int threads = 0;  // OpenMP threads over scenes; 0 = OpenMP's default

    // Throws InvalidArgument naming the field and its value.
    void validate() const;
};

struct SynthSummary {
    int scenes = 0;
    int fragments = 0;
    int pairs_3dmatch = 0;    // overlap > 0.3
    int pairs_3dlomatch = 0;  // 0.1 < overlap <= 0.3
    int repeated_pairs = 0;   // pairs of either benchmark flagged "repeated"
    double seconds = 0.0;
};

// Writes the dataset under `out` (created if missing; existing files are replaced atomically).
// Deterministic in options.seed: scene k draws from Rng(seed).fork(k) whatever the thread count.
// A progress bar over fragments goes to stderr when `progress` is set.
SynthSummary generate_synthetic_dataset(const std::filesystem::path& out,
                                        const SynthOptions& options, bool progress = true);

}  // namespace gmf::data
