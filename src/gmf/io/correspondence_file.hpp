// SPDX-License-Identifier: MIT
// Putative correspondences as text, one per line: "xs ys zs xt yt zt [src_index tgt_index]", '#'
// starts a comment. Six columns is the layout MAC and other tools ship (corr_data.txt), so their
// files read as they are; we write eight so the indices into the clouds survive.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "gmf/core/correspondences.hpp"

namespace gmf::io {

Correspondences read_correspondences(const std::filesystem::path& path);
Correspondences parse_correspondences(std::string_view text, const std::string& name);
void write_correspondences(const std::filesystem::path& path, const Correspondences& c);

}  // namespace gmf::io
