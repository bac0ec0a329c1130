// SPDX-License-Identifier: MIT
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/data/synth/generator.hpp"

namespace gmf::app {

void add_synth(CLI::App& app) {
    struct Args {
        std::string out;
        std::vector<std::string> photo_textures;
        bool quiet = false;
        data::SynthOptions options;
    };
    auto args = std::make_shared<Args>();
    auto* cmd = app.add_subcommand(
        "synth",
        "generate the built-in multimodal synthetic benchmark (procedural rooms, RGB-D fragments, "
        "3DMatch layout; docs/synth.md)");
    auto& o = args->options;
    cmd->add_option("--out", args->out, "output folder (created; files are replaced atomically)")
        ->required();
    cmd->add_option("--scenes", o.scenes, "number of scenes, split train/val/test by scene")
        ->capture_default_str();
    cmd->add_option("--seed", o.seed, "random seed: the same seed gives the same files")
        ->capture_default_str();
    cmd->add_option("--fragments", o.fragments_per_scene, "fragments per scene")
        ->capture_default_str();
    cmd->add_option("--frames", o.frames_per_fragment, "RGB-D frames fused into each fragment")
        ->capture_default_str();
    cmd->add_option("--width", o.width, "image width in pixels")->capture_default_str();
    cmd->add_option("--height", o.height, "image height in pixels")->capture_default_str();
    cmd->add_option("--voxel", o.voxel_size, "fragment point spacing, metres")
        ->capture_default_str();
    cmd->add_option("--train-fraction", o.train_fraction, "share of scenes in train")
        ->capture_default_str();
    cmd->add_option("--val-fraction", o.val_fraction, "share of scenes in val")
        ->capture_default_str();
    cmd->add_option("--fragment-step", o.fragment_step_deg,
                    "camera-path angle between consecutive fragments, degrees (controls overlap)")
        ->capture_default_str();
    cmd->add_option("--clutter", o.scene.clutter, "furniture density multiplier")
        ->capture_default_str();
    cmd->add_option("--repeated-groups", o.scene.repeated_groups,
                    "at most this many rows of identical, differently painted furniture per scene")
        ->capture_default_str();
    cmd->add_option("--repeated-groups-min", o.scene.repeated_groups_min,
                    "at least this many such rows per scene (0 allows scenes without any)")
        ->capture_default_str();
    cmd->add_option("--depth-noise", o.sensor.noise_scale,
                    "multiplier of the Kinect axial depth-noise model")
        ->capture_default_str();
    cmd->add_option("--frame-step", o.frame_step_deg,
                    "camera-path angle between the frames fused into one fragment, degrees")
        ->capture_default_str();
    cmd->add_option("--extent", o.fragment_extent, "fragment crop volume, metres")
        ->capture_default_str();
    cmd->add_option("--pose-jitter-m", o.pose_jitter_m,
                    "fusion drift: translation sigma per fused frame, metres")
        ->capture_default_str();
    cmd->add_option("--pose-jitter-deg", o.pose_jitter_deg,
                    "fusion drift: rotation sigma per fused frame, degrees")
        ->capture_default_str();
    cmd->add_option("--disparity-step", o.sensor.disparity_step,
                    "disparity quantisation in pixels at 640 px (Kinect: 0.125; 0 = off)")
        ->capture_default_str();
    cmd->add_option("--pixel-dropout", o.sensor.pixel_dropout, "probability of losing a pixel")
        ->capture_default_str();
    cmd->add_option("--hole-rate", o.sensor.hole_rate, "mean number of depth holes per frame")
        ->capture_default_str();
    cmd->add_option("--edge-dropout", o.sensor.edge_dropout,
                    "probability of losing a pixel beside a depth jump")
        ->capture_default_str();
    cmd->add_option("--max-depth", o.sensor.max_depth, "farthest valid depth, metres")
        ->capture_default_str();
    cmd->add_option("--photo-textures", args->photo_textures,
                    "photographs as surface textures of posters, furniture, some walls and "
                    "floors: image files or folders of .png/.jpg (e.g. " +
                        std::string(data::synth::kDebianPhotoDir) +
                        ", installed by scripts/install-deps); none = procedural textures only")
        ->expected(1, -1);
    cmd->add_option("--photo-max-side", o.photo.max_side,
                    "photos are box-downscaled to at most this many pixels a side")
        ->capture_default_str();
    cmd->add_flag("--randomize", o.randomize,
                  "each scene draws its clutter, depth noise, holes, fragment step (overlap), "
                  "repeated rows, light and camera height from ranges around the defaults "
                  "(replacing --clutter, --depth-noise, --hole-rate, --fragment-step, "
                  "--repeated-groups[-min]); implies --lighting-change (drawn values in "
                  "dataset.json and synth_scene.json)");
    cmd->add_flag("--lighting-change", o.lighting_change.enabled,
                  "each fragment gets its own light colour temperature, intensity, position and "
                  "exposure, so that the two views of a pair are lit differently");
    cmd->add_option("--threads", o.threads, "worker threads over scenes (0 = OpenMP default)")
        ->capture_default_str();
    cmd->add_flag("--quiet", args->quiet, "no progress output");
    cmd->callback([args] {
        const bool progress = !args->quiet;
        args->options.photo_textures.assign(args->photo_textures.begin(),
                                            args->photo_textures.end());
        const data::SynthSummary s =
            data::generate_synthetic_dataset(args->out, args->options, progress);
        std::printf(
            "gmf synth: %d scenes, %d fragments, %d 3DMatch-like pairs, %d 3DLoMatch-like pairs "
            "(%d with repeated structure) in %.1f s -> %s\n",
            s.scenes, s.fragments, s.pairs_3dmatch, s.pairs_3dlomatch, s.repeated_pairs, s.seconds,
            args->out.c_str());
    });
}

}  // namespace gmf::app
