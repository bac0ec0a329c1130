// SPDX-License-Identifier: MIT
// `gmf train` as a library call (issue 3 item 6, spec §5): a backbone chosen by name, trained on
// the prepared pairs of a dataset's train split with Adam or SGD and an exponential learning-rate
// decay per epoch, validated every epoch on the val split, with best/last checkpoints
// (training/checkpoint.hpp), CSV + JSON logs (training/run_log.hpp), a progress bar and
// seed-determinism: the same options and thread count give the same losses, and a run resumed
// from last.pt continues exactly as the uninterrupted run. Torch-free header.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/correspondence/matching.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/models/backbone_config.hpp"
#include "gmf/training/augment.hpp"
#include "gmf/training/hard_negatives.hpp"
#include "gmf/training/loss_weights.hpp"
#include "gmf/training/pair_cache.hpp"
#include "gmf/training/run_log.hpp"
#include "gmf/training/synth_stream.hpp"

namespace gmf::training {

struct TrainOptions {
    std::string model;                  // backbone name (models::backbone_names())
    std::filesystem::path dataset;      // a `gmf synth` root, or a 3DMatch-layout root
    std::filesystem::path out;          // run folder: best.pt, last.pt, log.csv, log.json
    std::string train_split = "train";  // splits of a `gmf synth` root
    std::string val_split = "val";      // empty: no validation (best.pt is then not written)
    std::string benchmark = "3DMatch";  // pairs of this benchmark folder (overlap > 30%)
    std::size_t max_train_pairs = 0;    // 0: all
    std::size_t max_val_pairs = 0;      // 0: all
    std::filesystem::path cache_dir;    // correspondence cache; empty: <out>/cache
    geometry::FPFHOptions fpfh;         // spec §6, as `gmf evaluate`
    correspondence::MatchOptions match;

    // The network (spec §3–§4; models::BackboneConfig). With gmf on every pair needs its two
    // reference views (cloud_bin_<k>.color.png), which follow their clouds through the
    // augmentation's source/target exchange; the texture baselines and the pixel encoding also
    // their cameras (camera-intrinsics.txt beside each fragment). Its in_dim is the backbone's
    // (6). backbone.inference.regnet3d_solver is the solver validation scores 3dregnet with, hence
    // the one best.pt is picked by (`--regnet-solver svd` at test); validation sets the DGR
    // safeguard itself (ValidationOptions). The variants and the solver are written to the options
    // JSON only when not the default, so the paper's runs log as before.
    models::BackboneConfig backbone;
    // The image encoder (GMF, or texture_concat "features") started from these weights — a
    // torchvision resnet34 file or another gmf model's encoder (encoder_init.hpp) — and/or
    // frozen. Logged only when set.
    std::filesystem::path image_encoder_weights;
    bool freeze_image_encoder = false;
    // GMF image augmentation: one view of each training pair perturbed (data/image_perturbation).
    data::ImagePerturbation image_augment;

    int epochs = 10;
    std::size_t batch_size = 16;             // pairs per step (spec §5)
    std::size_t num_correspondences = 1000;  // per pair (spec §5)
    std::size_t steps_per_epoch = 0;         // 0: ceil(train pairs / batch_size)
    // > 0: each sampled set holds at least this share of ground-truth inliers where its pair has
    // them (training/batch.hpp: a curriculum for the classifiers that start at "all outliers");
    // validation keeps every pair's own ratio. Logged only when not 0, as the variants above.
    double min_inlier_ratio = 0.0;
    std::string optimizer = "adam";          // adam | sgd
    double learning_rate = 1e-4;             // Adam 1e-4, SGD 0.1 (spec §5)
    double weight_decay = 1e-6;              // Adam 1e-6, SGD 1e-4
    double momentum = 0.8;                   // SGD only
    double lr_decay = 0.99;                  // lr of epoch e = learning_rate · lr_decay^(e−1)
    LossWeights losses;  // losses.hard_negative > 0: attach_hard_negatives on every batch
    HardNegativeOptions hard_negatives;  // its search's τ is set to backbone.inlier_threshold
    AugmentOptions augment;
    std::size_t val_correspondences = 1000;  // per val pair; 0 = all
    std::uint64_t seed = 0;                  // initial weights, batches, augmentation
    int threads = 2;                         // LibTorch threads while training; 0 = as is
    bool resume = false;                     // continue from <out>/last.pt
    // Start from these weights (a `gmf train` checkpoint or a plain state dict of the same
    // backbone and configuration) instead of fresh ones; optimizer, epochs and log start anew.
    // For curricula that change the losses, e.g. DGR's classifier first, then its Procrustes term.
    std::filesystem::path init_weights;
    bool progress = true;                    // a bar on stderr
    // Train pairs from synthetic scenes made while training (training/synth_stream.hpp) instead
    // of the train split of `dataset`, which then gives only the val split. Needs
    // steps_per_epoch; `stream_options.prepare` takes fpfh and match from above. Logged (and
    // compared on resume) only when on.
    bool stream = false;
    SynthStreamOptions stream_options;

    // The spec §5 defaults of `model`: Adam for all but DGR (SGD, lr 0.1, momentum 0.8, wd
    // 1e-4), and LossWeights::for_model. DGR also trains on 10000 correspondences per pair and
    // validates on all of them (its features depend on the density; the reference uses all).
    static TrainOptions for_model(const std::string& model);
    // Optimizer defaults (lr, weight decay) for `optimizer`.
    void set_optimizer(const std::string& optimizer);
    void validate() const;  // throws InvalidArgument naming the field (unknown model included)
    // Every field (the variants only when not their default), as run logs and checkpoints keep it.
    nlohmann::json to_json() const;
    // InvalidArgument unless these options may continue the run whose to_json() is `stored` (the
    // checkpoint `last`): all must agree but out, cache_dir, epochs, resume, progress, threads.
    void check_resumes(const nlohmann::json& stored, const std::filesystem::path& last) const;
};

struct TrainResult {
    std::vector<EpochRecord> epochs;  // the whole run, resumed epochs included
    int start_epoch = 0;              // epochs already done when this call began
    int best_epoch = 0;               // 0: none (no validation)
    std::filesystem::path best, last;
    std::size_t train_pairs = 0, val_pairs = 0;
    double seconds = 0.0;             // this call
};

// Called after each epoch (the CLI prints a line); may be empty.
using EpochCallback = std::function<void(const EpochRecord&)>;

// Prepares the train and val pairs of options.dataset (cached), then train_on(). Throws
// IoError naming a missing dataset folder, InvalidArgument for bad options or a 3DMatch test
// scene in the training data (spec §6).
TrainResult train(const TrainOptions& options, const EpochCallback& on_epoch = {});

// Training on pairs prepared by the caller (tests; other data sources).
TrainResult train_on(const TrainOptions& options, const std::vector<PairSample>& train_pairs,
                     const std::vector<PairSample>& val_pairs,
                     const EpochCallback& on_epoch = {});

}  // namespace gmf::training
