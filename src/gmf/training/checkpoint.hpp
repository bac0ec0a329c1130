// SPDX-License-Identifier: MIT
// A training checkpoint is one file: the plain dict {state_dict key: tensor} of the model (the
// format of models/state_dict.hpp, which Python's torch.load reads) plus two entries under the
// reserved prefix "_gmf.": `_gmf.meta`, the run's JSON (model name, BackboneConfig, epoch,
// options, history) as uint8 bytes, and `_gmf.optimizer`, the optimizer's torch::save archive.
// One file, so the temp-file + rename of write_tensor_dict makes a checkpoint appear whole or not
// at all. Plain dicts without the prefix (a converted reference model) load as weights only.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "gmf/models/backbone.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::training {

inline constexpr const char* kCheckpointPrefix = "_gmf.";
// meta's SHA-256 of the weights (weights_sha256), written with every checkpoint and checked by
// read_checkpoint: a flipped byte inside a tensor would otherwise load and change the result.
inline constexpr const char* kWeightsHashKey = "weights_sha256";

struct Checkpoint {
    models::TensorDict weights;        // the model's keys only
    nlohmann::json meta;               // null for a plain state dict
    std::string optimizer;             // torch::save bytes; empty when absent
};

// SHA-256 over the weights in order: each key, dtype, shape and its bytes (hex digest).
std::string weights_sha256(const models::TensorDict& weights);

// Atomic (temp + rename); meta gets kWeightsHashKey. `optimizer` may be null (weights and meta only). Keys for which `omit`
// returns true are left out (a frozen part that can be had again from elsewhere).
void write_checkpoint(const std::filesystem::path& path, const torch::nn::Module& model,
                      const torch::optim::Optimizer* optimizer, const nlohmann::json& meta,
                      const std::function<bool(const std::string&)>& omit = {});

// A checkpoint of given weights (any floating dtype, e.g. float16 for the models shipped with gmf:
// load_state_dict converts them to the module's dtype) and meta, without optimizer. Atomic.
void write_checkpoint(const std::filesystem::path& path, const models::TensorDict& weights,
                      const nlohmann::json& meta);

// A checkpoint of write_checkpoint or a plain state dict. Throws IoError/FormatError naming the
// file (read_tensor_dict's messages, e.g. the OrderedDict conversion hint), and FormatError when the
// weights do not match the SHA-256 their meta records.
Checkpoint read_checkpoint(const std::filesystem::path& path);

// read_checkpoint on a file's bytes; `path` names it in messages.
Checkpoint parse_checkpoint(std::string_view bytes, const std::filesystem::path& path);

// Restores optimizer state saved by write_checkpoint. FormatError naming `source` on failure.
void load_optimizer_state(torch::optim::Optimizer& optimizer, const std::string& bytes,
                          const std::string& source);

// BackboneConfig <-> JSON, for the checkpoint's meta.
nlohmann::json backbone_config_json(const models::BackboneConfig& c);
models::BackboneConfig backbone_config_from_json(const nlohmann::json& j, const std::string& source);

// The backbone `model` with the weights of `path`, in eval mode: a checkpoint brings its own
// BackboneConfig (and must have been trained as `model`, else InvalidArgument naming both); a
// plain state dict is loaded strictly into make_backbone(model, fallback). `config`, when given,
// receives the configuration the backbone was built with.
std::shared_ptr<models::Backbone> load_backbone(const std::string& model,
                                                const std::filesystem::path& path,
                                                const models::BackboneConfig& fallback = {},
                                                models::BackboneConfig* config = nullptr);

}  // namespace gmf::training
