// SPDX-License-Identifier: MIT
// A trained checkpoint made fit to ship: the weights only (no optimizer state), optionally rounded
// to float16, which halves the file and changes the logits by ~1e-3 (measured in
// tests/pipeline/model_export_torch_test.cpp). The result is still a `gmf train` checkpoint: it loads
// with load_backbone / `--weights`, its floats converted back to the model's float32.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace gmf::pipeline {

struct ExportOptions {
    std::string precision = "float16";  // "float16" or "float32"
    // The per-epoch history (val metrics, losses) stays in the meta by default: it says how the
    // model was trained. false drops it.
    bool keep_history = true;
    void validate() const;  // throws InvalidArgument naming the field
};

struct ExportResult {
    std::size_t tensors = 0;          // weight tensors written
    std::size_t parameters = 0;       // their elements
    std::uintmax_t bytes = 0;         // size of the written file
    double max_rounding_error = 0.0;  // max |float16(v) − v| over every weight (0 for float32)
};

// Reads the checkpoint `in` (IoError/FormatError naming it), writes `out` atomically. A weight
// outside float16's range (|v| > 65504) is an InvalidArgument naming the key. A plain state dict
// (no meta) is refused: a shipped model must say which backbone and configuration it is.
ExportResult export_model(const std::filesystem::path& in, const std::filesystem::path& out,
                          const ExportOptions& options = {});

}  // namespace gmf::pipeline
