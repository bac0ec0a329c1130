// SPDX-License-Identifier: MIT
#include "gmf/training/trainer.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numeric>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/training/batch.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/training/encoder_init.hpp"
#include "gmf/models/inference.hpp"
#include "gmf/training/init_weights.hpp"
#include "gmf/training/losses.hpp"
#include "gmf/training/validation.hpp"

namespace gmf::training {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTrainCheckpointFormat = "gmf-train-checkpoint";

double trainer_seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::unique_ptr<torch::optim::Optimizer> trainer_optimizer(const TrainOptions& o,
                                                           torch::nn::Module& module) {
    std::vector<torch::Tensor> params;
    for (const auto& p : module.parameters()) {
        if (p.requires_grad()) params.push_back(p);  // PointDSC's σ_d is a frozen parameter
    }
    if (o.optimizer == "sgd") {
        return std::make_unique<torch::optim::SGD>(
            params, torch::optim::SGDOptions(o.learning_rate)
                        .momentum(o.momentum)
                        .weight_decay(o.weight_decay));
    }
    return std::make_unique<torch::optim::Adam>(
        params, torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
}

bool trainer_all_finite_grads(torch::nn::Module& module) {
    for (const auto& p : module.parameters()) {
        if (p.grad().defined() && !torch::isfinite(p.grad()).all().item<bool>()) return false;
    }
    return true;
}

void trainer_reject_test_scenes(const std::vector<PairSample>& pairs, const char* what) {
    for (const auto& p : pairs) {
        if (is_3dmatch_test_scene(p.scene)) {
            throw InvalidArgument(std::string(what) + " pairs include '" + p.scene +
                                  "', a 3DMatch test scene: evaluation only, never training or "
                                  "tuning (spec §6)");
        }
    }
}

// "0.4123" or "1.2e-05": short, readable in a progress note.
std::string trainer_short(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, std::fabs(v) >= 1e-3 || v == 0 ? "%.4f" : "%.2e", v);
    return buf;
}

}  // namespace

namespace {

bool trainer_is_encoder_key(const std::string& key) {
    return image_encoder_trunk_start(key) != std::string::npos;
}

// Whether last.pt leaves the encoder out: frozen, and from a file a resume can read again.
bool trainer_omits_encoder(const TrainOptions& o) {
    return o.freeze_image_encoder && !o.image_encoder_weights.empty();
}

}  // namespace

TrainResult train(const TrainOptions& options, const EpochCallback& on_epoch) {
    options.validate();
    if (options.dataset.empty() || !fs::is_directory(options.dataset)) {
        throw IoError(options.dataset.string() + ": no such dataset folder");
    }
    // A stream makes the train pairs; the dataset need not have a train split then.
    const fs::path train_root =
        options.stream ? fs::path() : data::resolve_split(options.dataset, options.train_split);
    fs::path val_root;
    if (!options.val_split.empty()) {
        val_root = data::resolve_split(options.dataset, options.val_split);
        if (!options.stream && fs::equivalent(train_root, val_root)) {
            throw InvalidArgument(options.dataset.string() + ": the train and val splits are the "
                                  "same folder (" + train_root.string() +
                                  "); give a `gmf synth` root or disable validation");
        }
    }
    PrepareOptions prep;
    prep.fpfh = options.fpfh;
    prep.match = options.match;
    prep.cache_dir = options.cache_dir.empty() ? options.out / "cache" : options.cache_dir;
    prep.progress = options.progress;
    const auto load = [&](const fs::path& root, std::size_t max_pairs, const char* what) {
        data::FragmentDatasetOptions dopt;
        dopt.benchmark = options.benchmark;
        dopt.max_pairs = max_pairs;
        const data::FragmentDataset ds(root, dopt);
        for (const auto& scene : ds.scenes()) {
            if (is_3dmatch_test_scene(scene)) {
                throw InvalidArgument(root.string() + ": " + what + " scene '" + scene +
                                      "' is a 3DMatch test scene: evaluation only, never "
                                      "training or tuning (spec §6)");
            }
        }
        return prepare_pairs(ds, prep).pairs;
    };
    const std::vector<PairSample> train_pairs =
        options.stream ? std::vector<PairSample>()
                       : load(train_root, options.max_train_pairs, "train");
    const std::vector<PairSample> val_pairs =
        val_root.empty() ? std::vector<PairSample>() : load(val_root, options.max_val_pairs, "val");
    return train_on(options, train_pairs, val_pairs, on_epoch);
}

TrainResult train_on(const TrainOptions& options, const std::vector<PairSample>& train_pairs,
                     const std::vector<PairSample>& val_pairs, const EpochCallback& on_epoch) {
    options.validate();
    const auto t_start = std::chrono::steady_clock::now();
    if (train_pairs.empty() && !options.stream) throw InvalidArgument("train: no training pairs");
    if (!train_pairs.empty() && options.stream) {
        throw InvalidArgument("train: training pairs given to a run that trains from a stream");
    }
    trainer_reject_test_scenes(train_pairs, "training");
    trainer_reject_test_scenes(val_pairs, "validation");
    const models::BackboneConfig wanted = options.backbone;
    if (wanted.needs_images()) {
        // Before any work: a missing view would otherwise stop the run at its first batch.
        for (const auto* set : {&train_pairs, &val_pairs}) {
            for (const auto& p : *set) {
                require_views(p, options.backbone.gmf ? "--gmf on needs each fragment's reference view, "
                                               "cloud_bin_<k>.color.{png,jpg}"
                                             : "--texture-concat needs each fragment's reference "
                                               "view, cloud_bin_<k>.color.{png,jpg}");
            }
        }
    }
    const models::ScopedTorchThreads threads(options.threads);

    TrainResult result;
    result.train_pairs = train_pairs.size();
    result.val_pairs = val_pairs.size();
    result.last = options.out / "last.pt";
    result.best = options.out / "best.pt";
    fs::create_directories(options.out);
    io::remove_stale_temporaries(options.out);  // a kill -9 mid-checkpoint leaves last.pt.tmp.PID
    if (!options.resume && fs::exists(result.last)) {
        throw InvalidArgument(options.out.string() + ": already holds a run (last.pt); pass "
                              "--resume to continue it, or choose another --out");
    }

    const models::BackboneConfig config = options.backbone;
    torch::manual_seed(options.seed);
    const auto backbone = models::make_backbone(options.model, config);
    torch::nn::Module& module = backbone->module();
    const nlohmann::json options_json = options.to_json();

    if (!options.init_weights.empty() && !options.resume) {
        // Strict, except that a plain checkpoint may start the GMF form (training/init_weights.hpp):
        // a checkpoint of another backbone or width is refused by name instead of half-loading.
        const std::string src = options.init_weights.string();
        const Checkpoint ck = read_checkpoint(options.init_weights);
        if (!ck.meta.is_null() && ck.meta.contains("model") &&
            ck.meta.at("model").get<std::string>() != options.model) {
            throw InvalidArgument("--init " + src + ": trained as '" +
                                  ck.meta.at("model").get<std::string>() + "', not '" +
                                  options.model + "'");
        }
        const InitFromWeightsResult init = init_from_weights(module, ck.weights, src);
        if (init.plain_into_gmf() && options.progress) {
            std::fprintf(stderr,
                         "init: %zu tensors from %s (GMF off); the GMF parts start fresh (%zu "
                         "tensors) and its %zu Fusion-2 layers as the identity\n",
                         init.loaded, src.c_str(), init.kept_fresh, init.fusion2_identity);
        }
        if (init.widened_inputs > 0 && options.progress) {
            std::fprintf(stderr, "init: %zu input map(s) widened for the graph features, the new "
                                 "channels starting at 0\n", init.widened_inputs);
        }
    }
    // After --init, so that the encoder given on its own wins; a resumed run has them in last.pt
    // and only needs the freeze, before the optimizer, which takes the trainable parameters only.
    EncoderInitOptions encoder;
    if (!options.resume) encoder.weights = options.image_encoder_weights;
    encoder.freeze = options.freeze_image_encoder;
    init_image_encoders(module, encoder);
    const auto optimizer = trainer_optimizer(options, module);

    double best_rr = -1, best_f1 = -1;
    if (options.resume) {
        if (!fs::exists(result.last)) {
            throw IoError(result.last.string() + ": nothing to resume (no such checkpoint)");
        }
        const Checkpoint ck = read_checkpoint(result.last);
        const std::string src = result.last.string();
        if (ck.meta.is_null() || ck.meta.value("format", "") != kTrainCheckpointFormat) {
            throw FormatError(src + ": not a `gmf train` checkpoint");
        }
        options.check_resumes(ck.meta.at("options"), result.last);
        const bool has_encoder =
            std::any_of(ck.weights.begin(), ck.weights.end(),
                        [](const auto& kv) { return trainer_is_encoder_key(kv.first); });
        if (!has_encoder && trainer_omits_encoder(options) &&
            !find_image_encoders(module).empty()) {
            // last.pt left the frozen encoder out: it is the file's, as when the run began.
            EncoderInitOptions from_file;
            from_file.weights = options.image_encoder_weights;
            from_file.freeze = true;
            init_image_encoders(module, from_file);
            models::TensorDict merged;
            std::map<std::string, torch::Tensor> stored(ck.weights.begin(), ck.weights.end());
            for (const auto& [key, t] : models::state_dict(module)) {
                const auto it = stored.find(key);
                merged.emplace_back(key, it == stored.end() ? t : it->second);
            }
            models::load_state_dict(module, merged, src);
        } else {
            models::load_state_dict(module, ck.weights, src);
        }
        load_optimizer_state(*optimizer, ck.optimizer, src);
        try {
            result.start_epoch = ck.meta.at("epoch").get<int>();
            result.best_epoch = ck.meta.at("best_epoch").get<int>();
            best_rr = ck.meta.at("best_rr").get<double>();
            best_f1 = ck.meta.at("best_f1").get<double>();
            for (const auto& e : ck.meta.at("history")) {
                result.epochs.push_back(epoch_from_json(e, src));
            }
        } catch (const nlohmann::json::exception& e) {
            throw FormatError(src + ": checkpoint meta: " + e.what());
        }
    }

    const std::size_t steps =
        options.steps_per_epoch
            ? options.steps_per_epoch
            : (train_pairs.size() + options.batch_size - 1) / options.batch_size;
    const int remaining = std::max(0, options.epochs - result.start_epoch);
    Progress progress("train " + options.model,
                      static_cast<std::size_t>(remaining) * (steps + val_pairs.size()),
                      options.progress);
    ValidationOptions vo;
    vo.num_correspondences = options.val_correspondences;
    vo.seed = options.seed;
    vo.protocol.inlier_threshold_m = options.backbone.inlier_threshold;
    // One cache for train and val views: each file is decoded once per run.
    std::unique_ptr<ImageCache> images;
    if (config.needs_images() || config.needs_pixels()) {
        images = std::make_unique<ImageCache>();
        if (config.needs_images()) vo.images = images.get();
    }
    // The end points' pixels: every pair's cameras before the first step (a missing
    // camera-intrinsics.txt is an error now, not at some batch or in validation).
    const auto pair_cameras = [&](const PairSample& p) {
        require_views(p, "the pixels of the texture baselines / --gmf-pixel-pe need both views");
        return PairCameras{images->camera(p.src_image), images->camera(p.tgt_image)};
    };
    std::vector<PairCameras> train_cameras;
    if (config.needs_pixels()) {
        for (const auto& p : train_pairs) train_cameras.push_back(pair_cameras(p));
        for (const auto& p : val_pairs) pair_cameras(p);
        vo.pixels = true;  // validation reads each val pair's own cameras
    }
    // A frozen GMF encoder sees each view once (issue 16 item 1): its tokens are cached for
    // the run. The texture-features baseline samples the encoder's map, not tokens: not cached.
    std::unique_ptr<ImageTokenCache> tokens;
    if (options.backbone.gmf && options.freeze_image_encoder) {
        const auto encoders = find_image_encoders(module);
        if (encoders.size() == 1) tokens = std::make_unique<ImageTokenCache>(*encoders[0], *images);
    }
    // Scenes made on the fly: the pool of this run's first step, made ahead by a producer that
    // uses the stream's own threads (scenes leave the caches when they leave the pool).
    std::unique_ptr<SynthStream> stream;
    if (options.stream) {
        SynthStreamOptions so = options.stream_options;
        so.prepare.fpfh = options.fpfh;
        so.prepare.match = options.match;
        const std::int64_t first_step =
            static_cast<std::int64_t>(result.start_epoch) * static_cast<std::int64_t>(steps);
        stream = std::make_unique<SynthStream>(so, first_step);
        if (options.progress) {
            std::fprintf(stderr,
                         "stream: making the pool of step %lld (%d scenes) before the first step\n",
                         static_cast<long long>(first_step), so.pool_scenes);
        }
        stream->on_drop = [&images, &tokens](const fs::path& view) {
            if (tokens) tokens->forget(view);
            if (images) images->forget(view);
        };
    }
    models::Backbone& val_model = *backbone;
    // The solver is an inference option (not saved; make_backbone applied options.backbone's): it
    // changes what validation scores, not the training step, whose losses read the logits and the
    // regressed pose either way.

    for (int epoch = result.start_epoch + 1; epoch <= options.epochs; ++epoch) {
        EpochRecord rec;
        rec.epoch = epoch;
        rec.learning_rate = options.learning_rate * std::pow(options.lr_decay, epoch - 1);
        for (auto& group : optimizer->param_groups()) group.options().set_lr(rec.learning_rate);

        // One stream per epoch: an epoch's batches do not depend on how the run got there.
        Rng rng = Rng(options.seed).fork(static_cast<std::uint64_t>(epoch));
        std::vector<std::size_t> order(train_pairs.size());
        std::iota(order.begin(), order.end(), 0);
        for (std::size_t k = order.size(); k > 1; --k) std::swap(order[k - 1], order[rng.index(k)]);

        const auto t_train = std::chrono::steady_clock::now();
        module.train();
        double sum[5] = {0, 0, 0, 0, 0};
        for (std::size_t step = 0; step < steps; ++step) {
            std::vector<const PairSample*> pairs;
            if (stream) {
                const std::int64_t global = static_cast<std::int64_t>(epoch - 1) *
                                                static_cast<std::int64_t>(steps) +
                                            static_cast<std::int64_t>(step);
                const std::vector<const PairSample*> pool = stream->pool(global);
                for (std::size_t b = 0; b < options.batch_size; ++b) {
                    pairs.push_back(pool[rng.index(pool.size())]);
                }
            } else {
                for (std::size_t b = 0; b < options.batch_size; ++b) {
                    pairs.push_back(
                        &train_pairs[order[(step * options.batch_size + b) % order.size()]]);
                }
            }
            std::vector<PairCameras> cameras;
            if (!train_cameras.empty()) {
                for (std::size_t b = 0; b < options.batch_size; ++b) {
                    cameras.push_back(
                        train_cameras[order[(step * options.batch_size + b) % order.size()]]);
                }
            }
            TrainingBatch batch =
                make_batch(pairs, options.num_correspondences, options.augment,
                           options.backbone.inlier_threshold, rng, cameras.empty() ? nullptr : &cameras,
                           options.min_inlier_ratio);
            if (config.needs_images()) {
                attach_images(&batch, pairs, *images, options.image_augment, &rng, tokens.get());
            }
            if (options.losses.hard_negative > 0) {
                HardNegativeOptions hard = options.hard_negatives;
                hard.search.inlier_threshold = options.backbone.inlier_threshold;
                rec.hard_negative_sets += attach_hard_negatives(&batch, hard);
            }
            const models::BackboneOutput out = backbone->forward(batch.input);
            const torch::Tensor T = options.losses.transformation > 0
                                        ? backbone->training_transform(batch.input, out)
                                        : torch::Tensor();
            const LossTerms terms =
                compute_losses(out, T, batch.input, batch.labels, options.losses, options.model,
                               batch.T_gt, backbone->training_weight_sum(out),
                               batch.hard_negatives);
            optimizer->zero_grad();
            const double total = terms.total.item<double>();
            bool ok = std::isfinite(total);
            if (ok) {
                terms.total.backward();
                ok = trainer_all_finite_grads(module);
            }
            // A degenerate batch (e.g. SVD of a rank-deficient set) must not poison the weights;
            // the reference skips such steps too.
            if (ok) {
                optimizer->step();
                ++rec.steps;
                const double parts[5] = {total, terms.classification, terms.spectral_matching,
                                         terms.transformation, terms.regression};
                for (int i = 0; i < 5; ++i) sum[i] += parts[i];
                rec.step_losses.push_back(total);
            } else {
                optimizer->zero_grad();
                ++rec.skipped_steps;
                rec.step_losses.push_back(std::numeric_limits<double>::quiet_NaN());
            }
            progress.tick(1, "epoch " + std::to_string(epoch) + "/" +
                                 std::to_string(options.epochs) + " loss " +
                                 trainer_short(rec.steps ? sum[0] / rec.steps : total) + " lr " +
                                 trainer_short(rec.learning_rate));
        }
        if (rec.steps) {
            const auto mean = [&](int i) { return sum[i] / static_cast<double>(rec.steps); };
            rec.loss = mean(0);
            rec.classification = mean(1);
            rec.spectral_matching = mean(2);
            rec.transformation = mean(3);
            rec.regression = mean(4);
        }
        rec.train_seconds = trainer_seconds_since(t_train);

        if (!val_pairs.empty()) {
            const auto t_val = std::chrono::steady_clock::now();
            const auto pairs = validate_backbone(val_model, val_pairs, vo, &progress);
            const evaluation::Summary s = evaluation::summarize(pairs);
            rec.validated = true;
            rec.val_pairs = s.pairs;
            rec.val_invalid = s.invalid;
            rec.val_rr = s.rr;
            rec.val_scene_rr = s.scene_rr;
            rec.val_re_deg = s.re_deg;
            rec.val_te_m = s.te_m;
            rec.val_ip = s.ip;
            rec.val_ir = s.ir;
            rec.val_f1 = s.f1;
            rec.val_weight_auc = s.weight_auc;
            rec.val_hard_auc = s.hard_auc;
            rec.val_hard_auc_outvoted = s.hard_auc_outvoted;
            rec.val_outvoted = s.outvoted;
            rec.val_seconds = trainer_seconds_since(t_val);
            // A full tie goes to the later epoch: it has trained longer, and an early run whose
            // val RR and F1 are still 0 would otherwise keep epoch 1's weights forever.
            rec.best = s.rr > best_rr || (s.rr == best_rr && s.f1 >= best_f1);
            if (rec.best) {
                best_rr = s.rr;
                best_f1 = s.f1;
                result.best_epoch = epoch;
            }
        }
        result.epochs.push_back(rec);

        nlohmann::json history = nlohmann::json::array();
        for (const auto& r : result.epochs) history.push_back(epoch_json(r));
        const nlohmann::json meta = {{"format", kTrainCheckpointFormat},
                                     {"version", 1},
                                     {"model", options.model},
                                     {"config", backbone_config_json(config)},
                                     {"epoch", epoch},
                                     {"best_epoch", result.best_epoch},
                                     {"best_rr", best_rr},
                                     {"best_f1", best_f1},
                                     {"options", options_json},
                                     {"history", history}};
        // best.pt before last.pt: a crash in between leaves a last.pt of the previous epoch,
        // whose resume redoes this epoch and writes best.pt again.
        if (rec.best) write_checkpoint(result.best, module, nullptr, meta);
        // A frozen encoder that came from a file is left out of last.pt (issue 16 item 4: the
        // resumable state of a long run is committed; the encoder is the file's, ~5 MB).
        write_checkpoint(result.last, module, optimizer.get(), meta,
                         trainer_omits_encoder(options) ? trainer_is_encoder_key
                                                        : std::function<bool(const std::string&)>());
        write_run_logs(options.out, options_json, result.epochs);
        if (on_epoch) on_epoch(rec);
    }
    progress.finish();
    result.seconds = trainer_seconds_since(t_start);
    return result;
}

}  // namespace gmf::training
