// SPDX-License-Identifier: MIT
// CACHE/prepared.json, the manifest `gmf prepare` writes (apps/gmf/cmd_prepare_torch.cpp) and
// `gmf experiment --data CACHE` reads: the benchmark sets it prepared, each with its layout root,
// and the FPFH settings the correspondences were made with. Only what readers use is parsed;
// the rest (per-pair records, statistics) is for people.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gmf/geometry/fpfh.hpp"

namespace gmf::data {

struct PreparedSet {
    std::string label;      // "train", "val", "test" for a synth cache; else the layout's name
    std::filesystem::path root;
    std::string benchmark;  // e.g. "3DMatch", "3DLoMatch", "KITTI"
};

struct PreparedManifest {
    std::vector<PreparedSet> sets;
    std::optional<geometry::FPFHOptions> fpfh;  // absent in manifests older than the key
};

// FormatError naming `name` and the key ("sets[2].root") when the text is not JSON or a key the
// readers need is missing or of the wrong type, or when the FPFH settings do not validate.
PreparedManifest parse_prepared_manifest(std::string_view text, const std::string& name);

// parse_prepared_manifest of DIR/prepared.json (IoError when it cannot be read).
PreparedManifest read_prepared_manifest(const std::filesystem::path& dir);

}  // namespace gmf::data
