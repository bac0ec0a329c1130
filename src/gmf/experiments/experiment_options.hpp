// SPDX-License-Identifier: MIT
// What every study of `gmf experiment` takes (docs/experiments.md): the data, where its models are
// (or the budget to train the missing ones), and the settings shared by all of its rows.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "gmf/models/backbone_config.hpp"
#include "gmf/pipeline/keypoint_cache.hpp"

namespace gmf::experiments {

// The budget of `--train`: a model a study needs and `models` lacks is trained into
// OUT/models/<name>/ with these settings (sized for 2 CPU cores), continued when an earlier run
// was interrupted.
struct TrainBudget {
    bool enabled = false;
    std::filesystem::path data;  // a `gmf synth` root (train + val splits); empty = the study's data
    int epochs = 4;
    std::size_t steps_per_epoch = 25, batch_size = 4, correspondences = 500;
    int64_t layers = 0, channels = 0;  // 0: the backbone's defaults (12, 128)
    int64_t dgr_channels = 32;         // DGR's ResUNet width: 32 keeps it trainable on a CPU
    double min_inlier_ratio = 0.0;     // TrainOptions::min_inlier_ratio (the curriculum)
    double learning_rate = 0.0;        // 0: the backbone's default (TrainOptions::for_model)
    // The image encoder of the variants that have one (TrainOptions::image_encoder_weights).
    std::filesystem::path image_encoder;
    bool freeze_image_encoder = false;
};

struct ExperimentOptions {
    // A `gmf prepare` cache (prepared.json), a `gmf synth` root (its `split`) or a fragment-layout
    // folder.
    std::filesystem::path data;
    // <name>.pt or run folders <name>/best.pt: <model> (Wo), <model>+gmf (W), the variants of
    // docs/experiments.md. `gmf experiment` passes the shipped models' folder when --models is not
    // given.
    std::filesystem::path models;
    std::filesystem::path out;  // reports, and OUT/models/ for what `train` trains
    std::string split = "test";
    std::string benchmark = "all";  // 3DMatch, 3DLoMatch, KITTI or all of the data's
    std::vector<std::string> backbones = {"pointdsc", "pointcn", "3dregnet", "dgr"};
    std::string study_backbone = "pointdsc";  // losses, ablation
    std::size_t max_pairs = 0;                // per benchmark; 0 = all
    // Every row's putative correspondences sampled to this many (RegisterOptions), e.g. to a
    // density-dependent model's training density (DGR); 0 = all.
    std::size_t max_correspondences = 0;
    int ransac_iterations = 50000;  // the RANSAC baseline's
    int threads = 0;                // LibTorch threads; 0 = all cores
    bool progress = true;
    // Texture-missing mode: pairs without images are scored too, with views rendered from their
    // clouds (pipeline::EvaluateOptions::render_missing_views). false = they are skipped.
    bool render_missing_views = false;
    TrainBudget train;
    std::uint64_t seed = 0;  // of training and of timing's sampling
    // 3dregnet's solver at test (InferenceOptions::regnet3d_solver) and in its validation.
    models::RegNet3DSolver regnet_solver = models::RegNet3DSolver::kRegression;
    std::vector<int64_t> timing_sizes = {1000, 5000};  // timing: correspondence counts
    int timing_repetitions = 5;                        // timing: runs per component (median)
    // One FPFH computation per fragment for every row of the study.
    std::shared_ptr<pipeline::KeypointCache> keypoints = std::make_shared<pipeline::KeypointCache>();

    void validate() const;  // InvalidArgument naming the field
};

}  // namespace gmf::experiments
