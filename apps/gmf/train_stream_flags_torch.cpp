// SPDX-License-Identifier: MIT
#include "train_cli.hpp"

namespace gmf::app {

void add_train_stream_flags(CLI::App* cmd, training::TrainOptions& options) {
    // Scenes made while training (src/gmf/training/synth_stream.hpp); --dataset then gives only
    // the val split.
    training::SynthStreamOptions& so = options.stream_options;
    cmd->add_flag("--stream", options.stream,
                  "train on synthetic scenes generated while training (no fixed train split; "
                  "needs --steps-per-epoch)");
    cmd->add_option("--stream-seed", so.seed, "stream: seed of the scenes")->capture_default_str();
    cmd->add_option("--stream-pool", so.pool_scenes, "stream: scenes a step samples from")
        ->capture_default_str();
    cmd->add_option("--stream-steps-per-scene", so.steps_per_scene,
                    "stream: steps between one scene entering the pool and the next")
        ->capture_default_str();
    cmd->add_option("--stream-benchmark", so.benchmark,
                    "stream: pairs taken from each scene (overlap class)")
        ->check(CLI::IsMember({"3DMatch", "3DLoMatch", "all"}))
        ->capture_default_str();
    cmd->add_option("--stream-fragments", so.synth.fragments_per_scene,
                    "stream: fragments per scene")
        ->capture_default_str();
    cmd->add_flag("--stream-randomize", so.synth.randomize,
                  "stream: each scene draws its own difficulty and lighting (gmf synth "
                  "--randomize)");
    cmd->add_flag("--stream-lighting-change", so.synth.lighting_change.enabled,
                  "stream: each fragment lit differently (gmf synth --lighting-change)");
    cmd->add_option("--stream-photo-textures", so.synth.photo_textures,
                    "stream: photographs (files or folders) as surface textures (gmf synth "
                    "--photo-textures)");
    cmd->add_option("--stream-threads", so.threads, "stream: threads making scenes")
        ->capture_default_str();
    cmd->add_option("--stream-dir", so.work_dir,
                    "stream: scratch folder of the scenes in the pool (default: a temp folder)");

}

}  // namespace gmf::app
