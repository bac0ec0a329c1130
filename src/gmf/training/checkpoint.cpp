// SPDX-License-Identifier: MIT
#include "gmf/training/checkpoint.hpp"

#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/sha256.hpp"

namespace gmf::training {

namespace {

torch::Tensor checkpoint_bytes_tensor(const std::string& s) {
    torch::Tensor t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
    std::copy(s.begin(), s.end(), reinterpret_cast<char*>(t.data_ptr<std::uint8_t>()));
    return t;
}

std::string checkpoint_tensor_bytes(const torch::Tensor& t, const std::string& source,
                                    const std::string& key) {
    if (t.scalar_type() != torch::kUInt8 || t.dim() != 1) {
        throw FormatError(source + ": key '" + key + "' must be a 1-d uint8 tensor");
    }
    const torch::Tensor c = t.contiguous();
    const auto* p = reinterpret_cast<const char*>(c.data_ptr<std::uint8_t>());
    return std::string(p, p + c.numel());
}

// meta with the hash of the weights that go with it.
nlohmann::json with_weights_hash(const nlohmann::json& meta, const models::TensorDict& weights) {
    nlohmann::json m = meta;
    if (m.is_null()) m = nlohmann::json::object();
    m[kWeightsHashKey] = weights_sha256(weights);
    return m;
}

}  // namespace

std::string weights_sha256(const models::TensorDict& weights) {
    io::Sha256 hash;
    for (const auto& [key, tensor] : weights) {
        const torch::Tensor t = tensor.detach().cpu().contiguous();
        std::ostringstream header;
        header << key << '\0' << c10::toString(t.scalar_type()) << '\0' << t.sizes() << '\0';
        hash.update(header.str());
        hash.update(t.data_ptr(), t.nbytes());
    }
    return hash.hex_digest();
}

void write_checkpoint(const std::filesystem::path& path, const torch::nn::Module& model,
                      const torch::optim::Optimizer* optimizer, const nlohmann::json& meta,
                      const std::function<bool(const std::string&)>& omit) {
    models::TensorDict dict;
    for (auto& [key, tensor] : models::state_dict(model)) {
        if (!omit || !omit(key)) dict.emplace_back(key, tensor);
    }
    dict.emplace_back(std::string(kCheckpointPrefix) + "meta",
                      checkpoint_bytes_tensor(with_weights_hash(meta, dict).dump()));
    if (optimizer) {
        torch::serialize::OutputArchive archive;
        optimizer->save(archive);
        std::ostringstream bytes;
        archive.save_to(bytes);
        dict.emplace_back(std::string(kCheckpointPrefix) + "optimizer",
                          checkpoint_bytes_tensor(bytes.str()));
    }
    if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
    models::write_tensor_dict(path, dict);
}

void write_checkpoint(const std::filesystem::path& path, const models::TensorDict& weights,
                      const nlohmann::json& meta) {
    const std::string prefix = kCheckpointPrefix;
    models::TensorDict dict;
    for (const auto& [key, tensor] : weights) {
        if (key.rfind(prefix, 0) == 0) {
            throw InvalidArgument(path.string() + ": weight key '" + key + "' uses the reserved "
                                  "prefix '" + prefix + "'");
        }
        dict.emplace_back(key, tensor);
    }
    dict.emplace_back(prefix + "meta", checkpoint_bytes_tensor(with_weights_hash(meta, dict).dump()));
    if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
    models::write_tensor_dict(path, dict);
}

Checkpoint read_checkpoint(const std::filesystem::path& path) {
    const io::MappedFile file(path);
    return parse_checkpoint(file.bytes(), path);
}

Checkpoint parse_checkpoint(std::string_view bytes, const std::filesystem::path& path) {
    const std::string source = path.string();
    Checkpoint ck;
    const std::string prefix = kCheckpointPrefix;
    for (auto& [key, tensor] : models::parse_tensor_dict(bytes, path)) {
        if (key.rfind(prefix, 0) != 0) {
            ck.weights.emplace_back(key, tensor);
        } else if (key == prefix + "meta") {
            const std::string text = checkpoint_tensor_bytes(tensor, source, key);
            try {
                ck.meta = nlohmann::json::parse(text);
            } catch (const nlohmann::json::exception& e) {
                throw FormatError(source + ": key '" + key + "': not JSON: " + e.what());
            }
        } else if (key == prefix + "optimizer") {
            ck.optimizer = checkpoint_tensor_bytes(tensor, source, key);
        } else {
            throw FormatError(source + ": unknown reserved key '" + key + "'");
        }
    }
    // Checkpoints written before the hash existed carry none and load unchecked.
    if (ck.meta.is_object() && ck.meta.contains(kWeightsHashKey)) {
        const auto& recorded = ck.meta[kWeightsHashKey];
        const std::string actual = weights_sha256(ck.weights);
        if (!recorded.is_string() || recorded.get<std::string>() != actual) {
            throw FormatError(source + ": the weights' SHA-256 is " + actual.substr(0, 16) +
                              "..., its metadata records " +
                              (recorded.is_string() ? recorded.get<std::string>().substr(0, 16)
                                                    : recorded.dump()) +
                              "...: the file was altered or corrupted after it was written");
        }
    }
    return ck;
}

void load_optimizer_state(torch::optim::Optimizer& optimizer, const std::string& bytes,
                          const std::string& source) {
    try {
        torch::serialize::InputArchive archive;
        archive.load_from(bytes.data(), bytes.size());
        optimizer.load(archive);
    } catch (const c10::Error& e) {
        const std::string what = e.what_without_backtrace();
        throw FormatError(source + ": optimizer state does not load: " +
                          what.substr(0, what.find('\n')));
    }
}

nlohmann::json backbone_config_json(const models::BackboneConfig& c) {
    nlohmann::json j = {{"in_dim", c.in_dim},   {"num_layers", c.num_layers},
            {"num_channels", c.num_channels}, {"sigma_d", c.sigma_d},
            {"inlier_threshold", c.inlier_threshold}, {"gmf", c.gmf},
            {"gmf_fusion1", c.gmf_fusion1}, {"gmf_lcpe", c.gmf_lcpe},
            {"texture_concat", models::name_of(c.texture_concat)},
            {"gmf_lcpe_order", models::name_of(c.gmf_lcpe_order)},
            {"gmf_pixel_pe", c.gmf_pixel_pe}};
    // Only when on, so the meta of every model without it stays as it was.
    if (c.graph_features) j["graph_features"] = true;
    return j;
}

models::BackboneConfig backbone_config_from_json(const nlohmann::json& j,
                                                 const std::string& source) {
    models::BackboneConfig c;
    try {
        c.in_dim = j.at("in_dim").get<int64_t>();
        c.num_layers = j.at("num_layers").get<int64_t>();
        c.num_channels = j.at("num_channels").get<int64_t>();
        c.sigma_d = j.at("sigma_d").get<double>();
        c.inlier_threshold = j.at("inlier_threshold").get<double>();
        c.gmf = j.value("gmf", false);  // absent in checkpoints written before GMF existed
        c.gmf_fusion1 = j.value("gmf_fusion1", true);  // and before its ablations
        c.gmf_lcpe = j.value("gmf_lcpe", true);
        // and before the concatenation baselines and the beyond-the-paper variants
        const std::string texture = j.value("texture_concat", std::string("none"));
        const std::string order = j.value("gmf_lcpe_order", std::string("index"));
        const auto texture_mode = models::texture_concat_from_name(texture);
        const auto lcpe_order = models::lcpe_order_from_name(order);
        if (!texture_mode) {
            throw FormatError(source + ": meta.config.texture_concat = '" + texture +
                              "': must be none, rgb or features");
        }
        if (!lcpe_order) {
            throw FormatError(source + ": meta.config.gmf_lcpe_order = '" + order +
                              "': must be index or morton");
        }
        c.texture_concat = *texture_mode;
        c.gmf_lcpe_order = *lcpe_order;
        c.gmf_pixel_pe = j.value("gmf_pixel_pe", false);
        c.graph_features = j.value("graph_features", false);  // absent before session 16
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(source + ": meta.config: " + e.what());
    }
    c.validate();
    return c;
}

std::shared_ptr<models::Backbone> load_backbone(const std::string& model,
                                                const std::filesystem::path& path,
                                                const models::BackboneConfig& fallback,
                                                models::BackboneConfig* loaded_config) {
    // The name first: a typo should not cost a file read, and its error lists the names.
    models::make_backbone(model, fallback);
    const Checkpoint ck = read_checkpoint(path);
    models::BackboneConfig config = fallback;
    if (!ck.meta.is_null()) {
        const std::string trained = ck.meta.value("model", std::string());
        if (trained != model) {
            throw InvalidArgument(path.string() + ": a checkpoint of '" + trained +
                                  "', not of '" + model + "'");
        }
        if (!ck.meta.contains("config")) {
            throw FormatError(path.string() + ": checkpoint meta without 'config'");
        }
        config = backbone_config_from_json(ck.meta["config"], path.string());
    }
    auto backbone = models::make_backbone(model, config);
    models::load_state_dict(backbone->module(), ck.weights, path.string());
    backbone->module().eval();
    if (loaded_config) *loaded_config = config;
    return backbone;
}

}  // namespace gmf::training
