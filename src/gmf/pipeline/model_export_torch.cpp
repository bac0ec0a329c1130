// SPDX-License-Identifier: MIT
#include "gmf/pipeline/model_export.hpp"

#include <torch/torch.h>

#include <algorithm>

#include "gmf/core/error.hpp"
#include "gmf/training/checkpoint.hpp"

namespace gmf::pipeline {

void ExportOptions::validate() const {
    if (precision != "float16" && precision != "float32") {
        throw InvalidArgument("ExportOptions.precision = '" + precision +
                              "': must be float16 or float32");
    }
}

ExportResult export_model(const std::filesystem::path& in, const std::filesystem::path& out,
                          const ExportOptions& options) {
    options.validate();
    const training::Checkpoint ck = training::read_checkpoint(in);
    if (ck.meta.is_null()) {
        throw InvalidArgument(in.string() + ": a plain state dict; export needs a `gmf train` "
                              "checkpoint (its meta names the backbone and configuration)");
    }
    ExportResult r;
    models::TensorDict weights;
    const bool half = options.precision == "float16";
    for (const auto& [key, t] : ck.weights) {
        torch::Tensor v = t.detach().to(torch::kCPU).contiguous();
        if (half && v.is_floating_point() && v.scalar_type() != torch::kHalf) {
            const torch::Tensor d = v.to(torch::kDouble);
            const double max_abs = d.numel() ? d.abs().max().item<double>() : 0.0;
            if (!(max_abs <= 65504.0)) {
                throw InvalidArgument(in.string() + ": key '" + key + "': |value| up to " +
                                      std::to_string(max_abs) + " does not fit float16 (export "
                                      "with precision float32)");
            }
            v = v.to(torch::kHalf);
            if (d.numel()) {
                r.max_rounding_error = std::max(
                    r.max_rounding_error, (v.to(torch::kDouble) - d).abs().max().item<double>());
            }
        }
        r.parameters += static_cast<std::size_t>(v.numel());
        weights.emplace_back(key, v);
    }
    r.tensors = weights.size();
    nlohmann::json meta = ck.meta;
    if (!options.keep_history) meta.erase("history");
    meta["precision"] = options.precision;
    meta["exported_from"] = in.filename().string();
    training::write_checkpoint(out, weights, meta);
    r.bytes = std::filesystem::file_size(out);
    return r;
}

}  // namespace gmf::pipeline
